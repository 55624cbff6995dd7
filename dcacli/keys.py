"""``dca keys init|issue|list``: the identities of distributed runs (:mod:`dcagen.dist.keys`).

* ``dca keys init [--dir DIR]`` makes the project CA (``ca.crt``, ``ca.key`` 0600).
* ``dca keys issue HOST... [--dir DIR] [--address ADDR]...`` makes one certificate per host
  (``HOST.crt``, ``HOST.key`` 0600; CN = the host's name in the deployment file).
  ``--deploy deploy.toml`` issues one for every host of that file (or the ``HOST``\\ s named),
  in its ``[tls] dir``, with the addresses of each host's endpoints as subject alternative
  names, and makes the executers' signing keys of its ``[executers]`` table that are missing.
* ``dca keys list [--dir DIR | --deploy FILE]`` shows each certificate, its names, when it
  expires and whether it can be used (issued by the CA, key file 0600, ...); exit 2 if one
  cannot.

``DIR`` defaults to the ``[tls] dir`` of ``--deploy``, else ``~/.config/dca/keys`` (never a
temporary directory). Copy to each host only ``ca.crt`` and that host's two files; the CA's
key stays where certificates are issued.

Exit codes: 0 done, 2 bad input (a file that exists, a loose permission, a deployment file
with errors, no CA yet).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.registry import Subcommand

__all__ = ["COMMAND"]


def configure(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="keys_action", metavar="ACTION", required=True)
    init = sub.add_parser("init", help="make the project CA (ca.crt, ca.key)")
    init.add_argument("--dir", default=None, help="the key directory (default: ~/.config/dca/keys)")
    init.add_argument("--name", default="dca project CA", help="the CA's common name")
    init.add_argument("--days", type=int, default=3650, help="how long the CA is valid (default 3650)")
    init.add_argument("--force", action="store_true", help="replace an existing CA (every certificate dies)")
    issue = sub.add_parser("issue", help="make a certificate and key per host, signed by the CA")
    issue.add_argument("hosts", nargs="*", metavar="HOST", help="host names (default with --deploy: all)")
    issue.add_argument("--dir", default=None, help="the key directory (default: --deploy's [tls] dir)")
    issue.add_argument("--deploy", default=None, metavar="FILE", help="issue for the hosts of this file")
    issue.add_argument(
        "--address", action="append", default=[], metavar="ADDR",
        help="an address (IP or DNS name) the host's router is reached at; repeat for more",
    )  # fmt: skip
    issue.add_argument("--days", type=int, default=825, help="how long each certificate is valid")
    issue.add_argument("--force", action="store_true", help="replace existing certificates")
    ls = sub.add_parser("list", help="show the certificates of a key directory and their problems")
    ls.add_argument("--dir", default=None, help="the key directory")
    ls.add_argument("--deploy", default=None, metavar="FILE", help="the key directory of this file")


def _addresses(endpoints: tuple[str, ...]) -> list[str]:
    """The addresses of ``proto/ADDRESS:PORT`` endpoints (wildcard addresses left out)."""
    out = []
    for e in endpoints:
        addr = e.split("/", 1)[1].rsplit(":", 1)[0].strip("[]")
        if addr not in ("0.0.0.0", "::") and addr not in out:
            out.append(addr)
    return out


def _dir_of(args: argparse.Namespace) -> Path:
    from dcagen.dist import keys
    from dcagen.dist.deploy import load_deploy

    if args.dir:
        return Path(args.dir).expanduser()
    if getattr(args, "deploy", None):
        cfg = load_deploy(args.deploy)
        return Path(cfg.tls_dir)
    return keys.default_dir()


def _issue(args: argparse.Namespace, out: list[str]) -> None:
    from dcagen.dist import keys
    from dcagen.dist.deploy import DeployError, load_deploy

    d = _dir_of(args)
    if args.deploy is None:
        if not args.hosts:
            raise DeployError("dca keys issue: name the hosts, or give --deploy FILE")
        for h in args.hosts:
            crt = keys.issue(d, h, addresses=args.address, days=args.days, force=args.force)
            out.append(f"{crt}: {h}")
        return
    cfg = load_deploy(args.deploy)
    unknown = [h for h in args.hosts if h not in cfg.hosts]
    if unknown:
        raise DeployError(f"{args.deploy}: no host {unknown[0]!r} (hosts: {', '.join(cfg.hosts)})")
    for h in args.hosts or list(cfg.hosts):
        files = cfg.tls_files(h)
        if files.cert.exists() and not args.force:
            out.append(f"{files.cert}: {h} (kept; --force makes a new one)")
            continue
        if files.cert.parent != d or files.key != d / f"{h}.key":
            raise DeployError(f'{args.deploy}: [hosts."{h}"] names its own cert/key files: use --dir')
        spec = cfg.hosts[h]
        addrs = [*_addresses((*spec.listen, *((spec.local,) if spec.local else ()))), *args.address]
        crt = keys.issue(d, h, addresses=addrs, days=args.days, force=args.force)
        out.append(f"{crt}: {h} ({', '.join(addrs) or 'no address'})")
    out.extend(_executer_keys(args.deploy, list(cfg.hosts)))


def _executer_keys(deploy: str, hosts: list[str]) -> list[str]:
    """The executers' signing keys of the file's ``[executers]`` table that do not exist yet."""
    import tomllib

    from dcagen.dist import auth

    with open(deploy, "rb") as fh:
        if "executers" not in tomllib.load(fh):
            return []
    dk = auth.deploy_keys(deploy)
    made = []
    for private in [dk.request_key, *(dk.executer_key(h) for h in hosts)]:
        if not private.exists():
            auth.write_keypair(private)
            made.append(f"{private}: executer signing key")
    return made


def _list(args: argparse.Namespace, out: list[str]) -> bool:
    """Lists the certificates; whether every one can be used."""
    from dcagen.dist import keys

    rows = keys.list_dir(_dir_of(args))
    if not rows:
        out.append("no certificates (make the CA with `dca keys init`)")
    for r in rows:
        kind = "CA" if r.is_ca else "host"
        names = ",".join(r.names) or "-"
        status = r.problem or ("ok" if r.key_file or not r.is_ca else "ok (no CA key here)")
        out.append(f"{Path(r.file).name:24} {kind:4} CN={r.common_name:20} names={names:28} "
                   f"until {r.not_after:%Y-%m-%d}  {status}")  # fmt: skip
    return all(not r.problem for r in rows)


def run_keys(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca keys ACTION`` with parsed arguments."""
    from dcagen.dist import keys

    out: list[str] = []
    ok = True
    try:
        if args.keys_action == "init":
            crt = keys.init_ca(_dir_of(args), name=args.name, days=args.days, force=args.force)
            out.append(f"{crt}: the project CA (its key: {crt.with_suffix('.key')}, keep it off the hosts)")
        elif args.keys_action == "issue":
            _issue(args, out)
        else:
            ok = _list(args, out)
    except (ValueError, OSError) as e:  # KeyFileError, DeployError: the message says what to do
        for line in out:
            sys.stdout.write(line + "\n")
        sys.stderr.write(f"dca keys {args.keys_action}: {e}\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    for line in out:
        sys.stdout.write(line + "\n")
    return outcome.settle(ExitCode.OK if ok else ExitCode.SPEC_ERRORS)


COMMAND = Subcommand(
    "keys",
    "make the CA and host certificates of distributed runs (mutual TLS, access control)",
    configure,
    run_keys,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
