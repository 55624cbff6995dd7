"""``dca config get|set|list|import|export|history|check|key-init``: the configuration repository.

The repository (:mod:`dcagen.config`) is one SQLite file: ``--db FILE``, else
``$DCA_CONFIG_DB``, else ``dca-config.sqlite`` in the current directory. Secrets are
encrypted with the key in ``--key-file`` (else ``$DCA_CONFIG_KEY``, else
``~/.config/dca/config.key``; ``dca config key-init`` makes one, mode 0600).

* ``dca config set KEY VALUE [--type T]`` — the value in the key's type (a new key: the
  type given, else inferred: number, ``true``/``false``, JSON array/object, else text);
  ``--type secret`` with no VALUE reads the secret from standard input (not the shell history).
* ``dca config get KEY`` — the value (a secret shows ``<secret>``; ``--reveal`` decrypts it).
* ``dca config list [PREFIX]`` — ``key: type = value`` for every key below PREFIX.
* ``dca config history [PREFIX]`` — every change: when, who, from which replica.
* ``dca config import FILE`` / ``export [FILE]`` — TOML or JSON (by the name or ``--format``).
* ``dca config check SPEC --controllers MODULE`` — the parameters the controller classes
  declare (their ``PARAMETERS``) that nothing provides, without running anything.

Exit codes: 0 done, 1 ``check`` found parameters nothing provides, 2 bad input (an unknown
key, a value of the wrong type, a missing or damaged database file — reported, never
overwritten — a key file with loose permissions).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.registry import Subcommand
from dcagen.config import ConfigError, ConfigStore, ValueType, create_key_file, default_key_path
from dcagen.config.files import dump, format_of, load_into
from dcagen.config.locate import default_db_path, open_named
from dcagen.config.values import parse_text

if TYPE_CHECKING:
    import zenoh

    from dcagen.config.params import ParameterProblem
    from dcagen.config.signing import Signing
    from dcagen.dist.tls import TlsFiles
    from semantics.model import Model

__all__ = ["COMMAND", "DEPLOYED_CONFIG", "add_run_options", "parameter_problems_of"]

#: why ``dca run --deploy`` takes no ``--config-db``/``--config-key``
DEPLOYED_CONFIG = (
    "--config-db/--config-key are for embedded runs: with --deploy each host's repository is named "
    'in the deployment file (`[config] db = "config/{host}.sqlite"`, see docs/config.md)'
)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """``--config-db`` and ``--config-key`` of ``dca run``: where the controllers' parameters come from."""
    p.add_argument(
        "--config-db", default=None, metavar="FILE",
        help="the configuration repository the controllers' PARAMETERS come from "
        "(default: $DCA_CONFIG_DB, else dca-config.sqlite if it exists, else only defaults)",
    )  # fmt: skip
    p.add_argument(
        "--config-key", default=None, metavar="FILE",
        help="the key file of its secrets (default: $DCA_CONFIG_KEY or ~/.config/dca/config.key)",
    )  # fmt: skip


def add_store_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--db",
        default=None,
        metavar="FILE",
        help="the database (default: $DCA_CONFIG_DB or dca-config.sqlite)",
    )
    p.add_argument(
        "--key-file", default=None, metavar="FILE",
        help="the key secrets are encrypted with (default: $DCA_CONFIG_KEY or ~/.config/dca/config.key)",
    )  # fmt: skip


def configure(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="config_action", metavar="ACTION", required=True)
    get = sub.add_parser("get", help="print a key's value")
    get.add_argument("key")
    get.add_argument("--reveal", action="store_true", help="decrypt a secret (needs the key file)")
    st = sub.add_parser("set", help="set a key (one transaction, recorded in the history)")
    st.add_argument("key")
    st.add_argument("value", nargs="?", default=None, help="the value (a secret: omit it to read stdin)")
    st.add_argument("--type", default=None, choices=[t.value for t in ValueType], help="the value's type")
    st.add_argument("--retype", action="store_true", help="allow --type to change an existing key's type")
    st.add_argument("--who", default=None, help="who makes the change (default: user@machine)")
    ls = sub.add_parser("list", help="list the keys below a prefix with their types and values")
    ls.add_argument("prefix", nargs="?", default="")
    hist = sub.add_parser("history", help="every change of the keys below a prefix")
    hist.add_argument("prefix", nargs="?", default="")
    hist.add_argument("--last", type=int, default=None, metavar="N", help="only the last N changes")
    imp = sub.add_parser("import", help="set the keys of a TOML or JSON file (one transaction)")
    imp.add_argument("file")
    imp.add_argument("--format", choices=("toml", "json"), default=None)
    imp.add_argument("--who", default=None)
    imp.add_argument("--retype", action="store_true", help="let the file change existing keys' types")
    exp = sub.add_parser("export", help="write the keys as TOML or JSON (secrets stay encrypted)")
    exp.add_argument("file", nargs="?", default=None, help="the file (default: standard output, TOML)")
    exp.add_argument("--format", choices=("toml", "json"), default=None)
    exp.add_argument("--prefix", default="")
    chk = sub.add_parser("check", help="the controllers' declared parameters that nothing provides")
    chk.add_argument("spec")
    chk.add_argument("--controllers", required=True, metavar="MODULE")
    chk.add_argument("--root", default=None)
    key = sub.add_parser("key-init", help="make the key file secrets are encrypted with (0600)")
    rep = sub.add_parser("replicate", help="keep this robot's replica in step with its peers (Zenoh)")
    rep.add_argument("--name", default=None, help="this replica's name (unique in the team, e.g. robot1)")
    rep.add_argument(
        "--deploy", default=None, metavar="FILE",
        help="replicate on the routers of this deploy.toml, as --host (TLS, access control, every record "
        "signed with the host's key; the name, system, database and key file come from the file)",
    )  # fmt: skip
    rep.add_argument("--host", default=None, help="with --deploy: this robot's host in the file")
    rep.add_argument("--insecure", action="store_true", help="with --deploy: a deployment without [tls]")
    rep.add_argument("--system", default="dca", help="the team: replicas of one system share keys")
    rep.add_argument(
        "--listen", action="append", default=[], metavar="ENDPOINT", help="e.g. tcp/10.0.0.1:7450"
    )
    rep.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", help="a peer's endpoint")
    rep.add_argument("--zenoh-config", default=None, metavar="FILE", help="a Zenoh configuration (TLS, ...)")
    rep.add_argument("--sync-period", type=float, default=1.0, help="seconds between catch-up queries")
    rep.add_argument("--for", dest="for_s", type=float, default=None, help="stop after this many seconds")
    for q in (get, st, ls, hist, imp, exp, chk, key, rep):
        add_store_options(q)


def _set(args: argparse.Namespace, store: ConfigStore) -> str:
    current = store.lookup(args.key)
    vtype = ValueType.named(args.type) if args.type else (current.type if current else None)
    text = args.value
    if text is None:
        if vtype is not ValueType.SECRET:
            raise ConfigError(f"{args.key}: give a VALUE (only a secret is read from standard input)")
        text = sys.stdin.readline().rstrip("\n")
    vtype, value = parse_text(args.key, text, vtype)
    with store.transaction(args.who) as txn:
        rec = txn.set(args.key, value, vtype=vtype, retype=args.retype)
    return f"{rec.key}: {rec.type.value} = {rec.shown()}"


def parameter_problems_of(
    model: Model, controllers: str, store: ConfigStore | None, root: str | None = None
) -> list[ParameterProblem]:
    """The declared parameters (the ``PARAMETERS`` of the classes in module ``controllers``)
    of ``model``'s controllers below ``root`` that ``store`` (``None``: only the defaults)
    cannot provide: what ``dca config check`` and ``dca-check --controllers`` report.
    Raises :class:`ConfigError` when the root or the module or a class cannot be found."""
    from dcagen.build import deployment_of
    from dcagen.runtime.description import parameter_problems
    from dcagen.runtime.launch import LaunchError, controller_classes, load_module

    try:
        dep = deployment_of(model, root)
        classes = controller_classes(load_module(controllers), [c.name for c in dep.controller_types])
    except (ValueError, LaunchError) as e:
        raise ConfigError(str(e)) from None
    return parameter_problems(dep, classes, store)


def _check(args: argparse.Namespace, store: ConfigStore | None, out: list[str]) -> ExitCode:
    from dcacli.spec import load_spec
    from semantics.diagnostics import render

    fe = load_spec(args.spec)
    if not fe.ok or fe.model is None:
        for d in fe.errors:
            out.append(render(d, fe.source))
        return ExitCode.SPEC_ERRORS
    problems = parameter_problems_of(fe.model, args.controllers, store, args.root)
    where = store.path if store is not None else "no database"
    if not problems:
        out.append(f"every declared parameter is provided ({where})")
        return ExitCode.OK
    out.extend(f"{p}" for p in problems)
    out.append(f"{len(problems)} parameter(s) nothing provides ({where}); `dca run` would refuse to start")
    return ExitCode.CHECK_FAILED


def run_config(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca config`` with parsed arguments."""
    out: list[str] = []
    action = args.config_action
    try:
        if action == "key-init":
            path = Path(args.key_file).expanduser() if args.key_file else default_key_path()
            made = create_key_file(path)
            out.append(f"{made}: new key (mode 0600); copy it only to the robots that need the secrets")
            code = ExitCode.OK
        elif action == "replicate":
            code = _replicate(args)
        elif action == "check":
            path = Path(args.db) if args.db else default_db_path()
            store = open_named(args.db, args.key_file) if path.exists() else None
            code = _check(args, store, out)
        else:
            code = _store_action(args, out)
    except ConfigError as e:
        outcome.settle(ExitCode.SPEC_ERRORS)
        sys.stderr.write(f"dca config {action}: {e}\n")
        return ExitCode.SPEC_ERRORS
    outcome.settle(code)
    stream = sys.stdout if code is ExitCode.OK else sys.stderr
    if out:
        stream.write("\n".join(out) + "\n")
    return code


def _store_action(args: argparse.Namespace, out: list[str]) -> ExitCode:
    action = args.config_action
    with open_named(args.db, args.key_file, create=action in ("set", "import")) as store:
        if action in ("set", "import") and store.replicated:
            _attach_log(store)
        if action == "get":
            entry = store.get(args.key)
            out.append(str(store.reveal(entry)) if args.reveal else entry.shown())
        elif action == "set":
            out.append(_set(args, store))
        elif action == "list":
            out.extend(f"{e.key}: {e.type.value} = {e.shown()}" for e in store.entries(args.prefix))
        elif action == "history":
            out.extend(
                f"{r.at}  {r.who} (on {r.host})  {r.key}: {r.type.value} = {r.shown()}"
                for r in store.history(args.prefix, args.last)
            )
        elif action == "import":
            fmt = format_of(args.file, args.format)
            try:
                text = Path(args.file).read_text(encoding="utf-8")
            except OSError as e:
                raise ConfigError(f"{args.file}: cannot read it ({e.strerror})") from None
            n = load_into(store, text, fmt, args.file, args.who, retype=args.retype)
            out.append(f"{args.file}: {n} key(s) set in {store.path}")
        elif action == "export":
            fmt = format_of(args.file, args.format) if args.file else (args.format or "toml")
            text = dump(store, fmt, args.prefix)
            if args.file:
                Path(args.file).write_text(text, encoding="utf-8")
            else:
                sys.stdout.write(text)
        else:
            raise AssertionError(action)
    return ExitCode.OK


def _attach_log(store: ConfigStore) -> None:
    """A replicated database's writes go into its replica log too (the replicating process
    sends them on)."""
    try:
        from dcagen.config.replica import ReplicaLog
        from dcagen.config.signing import recalled
    except ImportError as e:
        raise ConfigError(
            f"{store.path} is replicated, and writing to it needs pycrdt ({e}): pip install 'dca[dist]'"
        ) from None
    try:
        signing = recalled(store)
    except ValueError as e:  # KeyFileError: names the file and the fix
        raise ConfigError(
            f"{store.path}: its replica signs every write, and the key cannot be used: {e}"
        ) from None
    ReplicaLog(store, signing)


def _replicate(args: argparse.Namespace) -> ExitCode:
    """``dca config replicate``: hold this robot's replica in step with its peers until
    interrupted (or ``--for`` seconds)."""
    import json
    import time

    try:
        import zenoh

        from dcagen.config.replica_zenoh import ZenohReplica
    except ImportError as e:
        raise ConfigError(
            f"replication needs pycrdt and eclipse-zenoh ({e}): pip install 'dca[dist]'"
        ) from None
    team: list[str] | None = None
    files: TlsFiles | None = None
    if args.deploy:
        conf, team, files = _deployed(args)
    elif not args.name:
        raise ConfigError("give --name NAME (or --deploy FILE --host HOST)")
    elif args.zenoh_config:
        try:
            conf = zenoh.Config.from_file(args.zenoh_config)
        except Exception as e:  # zenoh's own parse error, shown as it is
            raise ConfigError(f"{args.zenoh_config}: not a Zenoh configuration ({e})") from None
    else:
        if not args.listen and not args.connect:
            raise ConfigError("give --listen and/or --connect endpoints (or --zenoh-config FILE)")
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("listen/endpoints", json.dumps(args.listen))
        conf.insert_json5("connect/endpoints", json.dumps(args.connect))
        conf.insert_json5("scouting/multicast/enabled", "false")
        # Robots come back in range at any time: retry a lost peer every second at most.
        conf.insert_json5("connect/retry", '{"period_init_ms": 250, "period_max_ms": 1000}')
    with open_named(args.db, args.key_file, create=True) as store:
        store.claim_name(args.name)
        signing = _signing(store, files, team)
        session = _open(conf, args)
        replica = ZenohReplica(
            store, session, name=args.name, system=args.system, sync_period=args.sync_period, team=team,
            signing=signing,
        )  # fmt: skip
        sys.stderr.write(f"{store.path}: replica {args.name} of dca/{args.system}/config is in step\n")
        sys.stderr.flush()
        try:
            end = time.monotonic() + args.for_s if args.for_s else None
            while end is None or time.monotonic() < end:
                time.sleep(0.1)
        except KeyboardInterrupt:
            pass
        finally:
            replica.close()
            session.close()
    return ExitCode.OK


def _deployed(args: argparse.Namespace) -> tuple[zenoh.Config, list[str], TlsFiles | None]:
    """The Zenoh config of ``--host``'s processes in ``--deploy`` (a client of that host's
    router, with its certificate), the team, and the host's TLS files (``None`` without
    ``[tls]``); fills in name, system, database, key file."""
    from dcagen.dist.deploy import DeployError, load_deploy

    try:
        cfg = load_deploy(args.deploy, insecure=args.insecure)
        if args.host not in cfg.hosts:
            raise DeployError(f"{args.deploy}: give --host, one of {', '.join(sorted(cfg.hosts))}")
        if args.name and args.name != args.host:
            raise DeployError(f"{args.deploy}: a deployed replica is named after its host ({args.host})")
        h = cfg.hosts[args.host]
        args.name, args.system = args.host, cfg.system
        args.db = args.db or h.config_db or None
        args.key_file = args.key_file or h.config_key or None
        files = cfg.tls_files(args.host) if cfg.secured else None
        return cfg.client_config(args.host), list(cfg.hosts), files
    except DeployError as e:
        raise ConfigError(str(e)) from None


def _signing(store: ConfigStore, files: TlsFiles | None, team: list[str] | None) -> Signing | None:
    """A deployed replica signs what it writes with its host's key and checks what it takes
    in against the project CA (``dcagen/config/signing.py``); the database records the files,
    so that ``dca config set`` signs too. Without ``[tls]`` (``--insecure``): unsigned."""
    if files is None:
        return None
    from dcagen.config.signing import remember

    try:
        return remember(store, ca=files.ca, cert=files.cert, key=files.key, team=team)
    except ValueError as e:  # KeyFileError: names the file and the fix
        raise ConfigError(str(e)) from None


def _open(conf: zenoh.Config, args: argparse.Namespace) -> zenoh.Session:
    import zenoh

    if not args.deploy:
        return zenoh.open(conf)
    from dcagen.dist.node import open_checked

    try:
        return open_checked(conf, f"replica {args.name} on {args.host}", timeout=10.0)
    except ConnectionError as e:
        raise ConfigError(str(e)) from None


COMMAND = Subcommand(
    "config",
    "the configuration repository: parameters and secrets of controllers",
    configure,
    run_config,
    (ExitCode.OK, ExitCode.CHECK_FAILED, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
