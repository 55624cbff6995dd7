"""One node of a distributed run: ``python -m dcagen.dist.node ...`` (started by an executer).

A node loads the spec, builds the run's :class:`~dcagen.runtime.Runtime` with a
:class:`~dcagen.dist.zenoh_transport.ZenohTransport` that binds only its own
instances (``--instances``), announces them with liveliness tokens and serves them
until the runner says the run is over, its parent supervisor disappears, or it gets
``SIGTERM`` (from its guard, :mod:`dcagen.dist.guard`; also when the guard dies). On the
way out it stops every controller of its own that still runs (their ``stop()`` hooks
bring the hardware to a safe state); from ``SIGTERM`` on, the kernel ends it after
``--stop-grace`` seconds whatever it is doing (``SIGALRM``).

It loads no key of the run: the deployment file gives it the hosts, the system and the
lease. The controllers module is imported from ``--module-dir`` (the directory its executer
allowed), the only directory it adds to ``sys.path``.

**Parameters.** Its controllers read their host's configuration repository (the deployment
file's ``[config]``; else found as an embedded run finds one, :mod:`dcagen.config.locate`),
resolved for this node's own instances only (so a secret is decrypted only on the node
whose controller declares it) before anything is bound or announced. When one cannot be
provided, the node puts the located problems on ``P/problem/<host>/<node>`` (the runner
reports them and ends the start-up, as ``dca run`` does for an embedded run) and exits 6.
Every label, report and reply it sends has each secret's text replaced by ``***``
(:class:`RedactingTransport`): a secret handed to one of its controllers leaves the node
only in what that controller itself sends on its ports.

Exit codes: 0 shut down by the runner, 2 bad arguments or spec, 3 orphaned (the
parent supervisor or the executer is gone), 4 the Zenoh router cannot be reached, 5
lock-step time stopped (``[time] source = "lockstep"``: no master, or a member is stuck;
see :mod:`dcagen.dist.lockstep`), 6 a controller parameter cannot be provided.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import faulthandler
import importlib.util
import json
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import zenoh

from dcagen.config import ConfigError, ConfigStore
from dcagen.config.locate import open_for_run
from dcagen.config.params import declared
from dcagen.dist.deploy import NAME_RE, PATH_RE, DeployConfig, DeployError, load_deploy
from dcagen.dist.lockstep import LockstepClock, TimeError, make_clock
from dcagen.dist.zenoh_transport import ZenohTransport
from dcagen.runtime import ConfigurationError, Deployment, Runtime
from dcagen.runtime.clock import WallClock
from dcagen.runtime.description import parameter_problems
from dcagen.runtime.messages import Reply, Report, Request
from dcagen.runtime.messages import Stop as StopMsg
from dcagen.runtime.transport import Endpoint

log = logging.getLogger("dca.dist.node")

EXIT_SHUTDOWN = 0
EXIT_BAD_INPUT = 2
EXIT_ORPHANED = 3
EXIT_UNREACHABLE = 4
EXIT_NO_TIME = 5
EXIT_CONFIG = 6
#: the most characters of a problem report the runner takes
PROBLEM_LIMIT = 8000


def _unchanged(text: str) -> str:
    return text


def _cleaned(msg: Any, redact: Callable[[str], str]) -> Any:
    """``msg`` with ``redact`` applied to the strings it carries (``value``, ``reason``):
    ``msg`` itself when that changes none of them (every event and reply of a node goes
    through here: a copy of the message each time would be a few µs of each hop)."""
    fields = {
        f: r
        for f in ("value", "reason")
        if isinstance(v := getattr(msg, f, None), str) and (r := redact(v)) != v
    }
    return dataclasses.replace(msg, **fields) if fields else msg


def _cleaned_report(msg: Report, redact: Callable[[str], str]) -> Report:
    """:func:`_cleaned` of a report (every event and group report of a node): its two
    strings looked at directly, on the event hop's path."""
    value, reason = msg.value, msg.reason
    if not (isinstance(value, str) and isinstance(reason, str)):
        return _cleaned(msg, redact)  # type: ignore[no-any-return]  # not a report the wire carries
    v, r = redact(value), redact(reason)
    if v == value and r == reason:
        return msg
    return dataclasses.replace(msg, value=v, reason=r)


class _RedactedEndpoint:
    """One of the node's endpoints, whose replies leave with every secret's text redacted."""

    def __init__(self, inner: Endpoint, transport: RedactingTransport) -> None:
        self.inner = inner
        self.transport = transport
        # What reaches the endpoint is not redacted: its own on_report, without a call
        # through this wrapper on every event.
        self.on_report: Callable[[Report], None] = inner.on_report

    def handle(self, msg: Request) -> Reply:
        return _cleaned(self.inner.handle(msg), self.transport.redact)  # type: ignore[no-any-return]


class RedactingTransport(ZenohTransport):
    """A node's transport: its labels, reports and replies leave with every secret's text
    replaced (:meth:`redact_with`, given the node's :meth:`Runtime.redact` once it is built;
    until then, or given ``_unchanged``, its events and reports go as they are)."""

    redact: Callable[[str], str] = staticmethod(_unchanged)

    def redact_with(self, redact: Callable[[str], str]) -> None:
        self.redact = redact
        self.tracing.redact = redact

    def bind(self, address: str, endpoint: Endpoint) -> None:
        super().bind(address, _RedactedEndpoint(endpoint, self))

    def report(self, target: str, msg: Report) -> None:
        redact = self.redact
        super().report(target, msg if redact is _unchanged else _cleaned_report(msg, redact))

    def event(self, target: str, msg: Report) -> None:
        # A node given no secret (redact_with(_unchanged)) looks at nothing on the hop's path.
        redact = self.redact
        super().event(target, msg if redact is _unchanged else _cleaned_report(msg, redact))


def problem_key(system: str, run: str, host: str, node: str) -> str:
    """Where node ``node`` on ``host`` says why it cannot start (put by that host only)."""
    return f"dca/{system}/{run}/problem/{host}/{node}"


def watch_problems(
    session: zenoh.Session, system: str, run: str, hosts_of: dict[str, str], into: dict[str, str]
) -> zenoh.Subscriber[None]:
    """The runner's watch on why nodes cannot start: ``into[node]`` gets the first problem
    node ``node`` reports, if it comes from the host ``hosts_of`` says runs it (the routers
    let a host put only under its own name). Undeclare the subscriber when the start-up is over."""

    def on_problem(sample: zenoh.Sample) -> None:
        host, node = str(sample.key_expr).split("/")[-2:]
        try:
            body = json.loads(sample.payload.to_bytes()[: 2 * PROBLEM_LIMIT])
            text = str(body["problem"])[:PROBLEM_LIMIT]
        except (ValueError, KeyError, TypeError):
            return
        if hosts_of.get(node) == host:
            into.setdefault(node, f"node {node} on {host}: {text}")

    return session.declare_subscriber(problem_key(system, run, "*", "*"), on_problem)


def host_config(
    cfg: DeployConfig, host: str, dep: Deployment, classes: dict[str, type], instances: Sequence[str]
) -> ConfigStore | None:
    """``host``'s configuration repository, once every declared parameter of ``instances``
    resolves from it: raises :class:`ConfigError` (the file) or :class:`ConfigurationError`
    (the parameters, every one listed), before anything of the node is bound or announced.
    ``None`` when none of them declares a parameter (a supervisor's node opens no file)."""
    mine = [i for i in dep.controllers() if i.path in instances and i.type_name in classes]
    if not any(declared(classes[i.type_name]) for i in mine):
        return None
    h = cfg.hosts[host]
    store = open_for_run(h.config_db or None, h.config_key or None)
    problems = parameter_problems(dep, classes, store, only=set(instances))
    if problems:
        if store is not None:
            store.close()
        raise ConfigurationError(problems)
    return store


def die_with_parent(parent_pid: int) -> None:
    """Have the kernel send ``SIGTERM`` when the parent (the guard) dies (Linux
    ``PR_SET_PDEATHSIG``): the node then stops its controllers and leaves."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass  # not Linux: the liveliness watch still ends orphans
    if parent_pid and os.getppid() != parent_pid:
        os._exit(EXIT_ORPHANED)  # the parent died before prctl took effect


def open_checked(config: zenoh.Config, what: str, timeout: float = 5.0) -> zenoh.Session:
    """Open a client session and check that it reached a router.

    With a wrong Zenoh password ``zenoh.open`` does not fail: the session simply never
    connects. So connectivity is checked here, explicitly, within ``timeout``."""
    hint = (
        "the router is down, the endpoint is wrong, or the Zenoh user/password is refused "
        "(a wrong password does not always make zenoh.open fail: in peer mode the session "
        "just never connects, so this is checked explicitly)"
    )
    try:
        session = zenoh.open(config)
    except zenoh.ZError as e:
        raise ConnectionError(f"{what}: cannot connect ({e}): {hint}") from None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if list(session.info.routers_zid()) or list(session.info.peers_zid()):
            return session
        time.sleep(0.02)
    session.close()
    raise ConnectionError(f"{what}: no Zenoh router or peer answered within {timeout:g} s: {hint}")


def is_package(path: str) -> bool:
    """Whether ``path`` is a package written by ``dca-gen`` (it holds ``manifest.json``)."""
    p = Path(path)
    return p.is_dir() and (p / "__init__.py").is_file() and (p / "manifest.json").is_file()


def load_package_deployment(path: str, root: str | None) -> Deployment:
    """``DEPLOYMENTS[root]`` (default ``DEPLOYMENT``) of a generated package directory."""
    p = Path(path).resolve()
    name = f"_dca_pkg_{abs(hash(str(p)))}"
    spec = importlib.util.spec_from_file_location(
        name, p / "__init__.py", submodule_search_locations=[str(p)]
    )
    if spec is None or spec.loader is None:
        raise DeployError(f"{path}: cannot load it as a generated package")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    deps = getattr(mod, "DEPLOYMENTS", None)
    if not isinstance(deps, dict) or not deps:
        raise DeployError(f"{path}: no DEPLOYMENTS in the package; regenerate it with dca-gen")
    if root is None:
        dep = getattr(mod, "DEPLOYMENT", None)
    elif root in deps:
        dep = deps[root]
    else:
        raise DeployError(f"{path}: no root {root!r} in the package (roots: {', '.join(deps)})")
    if not isinstance(dep, Deployment):
        raise DeployError(f"{path}: DEPLOYMENT is no Deployment; regenerate it with dca-gen")
    return dep


def build_deployment(spec: str, root: str | None) -> Deployment:
    """The deployment of a ``.dca`` spec or of a package ``dca-gen`` wrote (the node and the
    runner build the same one from the same file)."""
    if is_package(spec):
        return load_package_deployment(spec, root)
    from dcagen.build import deployment_of
    from semantics.frontend import load_file

    res = load_file(spec)
    if not res.ok or res.model is None:
        raise DeployError(f"{spec}: the spec has errors; run `dca check {spec}`")
    return deployment_of(res.model, root)


def controller_table(module: str, dep: Deployment, module_dir: str | None = None) -> dict[str, type]:
    """The controller classes of ``module``: imported from ``module_dir`` alone when given
    (a node), else as :func:`~dcagen.runtime.launch.load_module` finds it (the runner)."""
    from dcagen.runtime.launch import controller_classes, load_module

    names = [c.name for c in dep.controller_types]
    if module_dir is None:
        return dict(controller_classes(load_module(module), names))
    import importlib

    sys.path.insert(0, module_dir)
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        raise LookupError(f"--controllers {module}: cannot import it from {module_dir} ({e})") from None
    return dict(controller_classes(mod, names))


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m dcagen.dist.node")
    p.add_argument("--deploy", required=True)
    p.add_argument("--host", required=True)
    p.add_argument("--run", required=True, help="run id (a key chunk)")
    p.add_argument("--node", required=True)
    p.add_argument("--spec", required=True)
    p.add_argument("--controllers", required=True, help="a module name")
    p.add_argument("--module-dir", required=True, help="the one directory the module is imported from")
    p.add_argument("--root", default=None)
    p.add_argument("--instances", required=True, help="comma-separated instance paths")
    p.add_argument("--epoch", type=float, default=None)
    p.add_argument("--parent-pid", type=int, default=0)
    p.add_argument("--insecure", action="store_true", help="the deployment has no TLS (plaintext links)")
    p.add_argument("--stop-grace", type=float, default=2.0, help="seconds from SIGTERM to the end")
    p.add_argument(
        "--parent-grace", type=float, default=30.0,
        help="exit when a parent supervisor has not appeared after this many seconds",
    )  # fmt: skip
    return p.parse_args(argv)


def node_main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    # A SIGTERM during start-up (before the node's own handler is installed below) writes
    # where every thread was to the node's log, then ends the node as before: a node that
    # never came up says why.
    faulthandler.register(signal.SIGTERM, chain=True)
    args = parse_args(argv)
    die_with_parent(args.parent_pid)
    instances = [p for p in args.instances.split(",") if p]
    bad = [x for x in (args.host, args.run, args.node) if not NAME_RE.match(x)]
    bad += [p for p in instances if not PATH_RE.match(p)]
    if bad:
        sys.stderr.write(f"node: refusing malformed names: {bad}\n")
        return EXIT_BAD_INPUT
    try:
        cfg: DeployConfig = load_deploy(args.deploy, insecure=args.insecure)
        if args.host not in cfg.hosts:
            raise DeployError(f"{args.deploy}: no host {args.host!r}")
        dep = build_deployment(args.spec, args.root)
        classes = controller_table(args.controllers, dep, args.module_dir)
    except (DeployError, ValueError, LookupError) as e:
        sys.stderr.write(f"node {args.node}: {e}\n")
        return EXIT_BAD_INPUT
    unknown = [p for p in instances if p not in dep.by_path]
    if unknown:
        sys.stderr.write(f"node {args.node}: no such instances in the spec: {unknown}\n")
        return EXIT_BAD_INPUT
    problem = ""
    store: ConfigStore | None = None
    try:
        store = host_config(cfg, args.host, dep, classes, instances)
    except (ConfigError, ConfigurationError) as e:
        db = cfg.hosts[args.host].config_db
        where = db or "found as for an embedded run"
        problem = f"{e}\n(the configuration repository of {args.host}: {where})"
    try:
        session = open_checked(cfg.client_config(args.host), f"node {args.node} on {args.host}")
    except ConnectionError as e:
        sys.stderr.write(f"{e}\n")
        return EXIT_UNREACHABLE
    if problem:
        return _refuse_start(session, cfg, args, problem)
    try:
        clock = make_clock(cfg.time, session, cfg.system, f"{args.host}/{args.run}/{args.node}")
    except TimeError as e:
        sys.stderr.write(f"node {args.node}: {e}\n")
        session.close()
        return EXIT_NO_TIME
    groups = {i.path for i in dep.groups()}
    transport = RedactingTransport(
        session,
        f"{cfg.system}/{args.run}",
        args.node,
        clock,
        local=instances,
        placement=cfg.placement_of(dep, args.host),
        groups=groups,
        epoch=args.epoch,
        # A node of supervisors only (every node, with the default placement) lets them
        # react to events on Zenoh's threads: one thread wake-up less per event hop.
        inline_events=all(p in groups for p in instances),
    )
    rt = Runtime(dep, classes, clock=clock, transport=transport, config=store, config_for=instances)
    # No secret's text leaves this node but on a port; a node handed none skips the look.
    transport.redact_with(rt.redact if rt.has_secrets else _unchanged)

    def on_term(*_: object) -> None:
        # The stop() hooks get the grace period; then SIGALRM's default action ends the
        # process in the kernel, even if a hook never returns.
        if signal.getitimer(signal.ITIMER_REAL)[0] == 0.0:
            signal.signal(signal.SIGALRM, signal.SIG_DFL)
            signal.setitimer(signal.ITIMER_REAL, max(args.stop_grace, 0.05))
        clock.halt()

    signal.signal(signal.SIGTERM, on_term)
    born = time.monotonic()
    watching = threading.Event()

    def watchdog() -> None:
        # On the wall clock, posted to the node's clock (lock-step time may stand still).
        while not watching.wait(0.5):
            clock.post(lambda: transport.check_parents(since=born, grace=args.parent_grace))

    threading.Thread(target=watchdog, daemon=True, name="parent-watchdog").start()
    code = EXIT_SHUTDOWN
    try:
        clock.run(stop=lambda: transport.shutdown_requested or bool(transport.orphaned))
        if transport.orphaned and not transport.shutdown_requested:
            code = EXIT_ORPHANED
        if isinstance(clock, LockstepClock) and clock.failure and not transport.shutdown_requested:
            sys.stderr.write(f"node {args.node}: {clock.failure}\n")
            code = EXIT_NO_TIME
    finally:
        # Whatever still runs here is stopped before the process goes (post-order is the
        # supervisors' job while they live; this is the last line of defence).
        for path, proc in rt.controllers.items():
            if path in transport.local and proc.running:
                proc.handle(StopMsg(path))
        stats = {
            "node": args.node,
            "supervisors": sorted(p for p in instances if p in rt.supervisors),
            "controllers": sorted(p for p in instances if p in rt.controllers),
            "data_sent": transport.data_sent,
            "data_received": transport.data_received,
            "pulls_served": transport.pulls_served,
            "control_messages": transport.messages,
            "inline_events": transport.inline_events,
            "ran_at_once": clock.ran_at_once if isinstance(clock, WallClock) else 0,
            "orphaned": transport.orphaned,
        }
        sys.stderr.write("dca-node-stats " + json.dumps(stats) + "\n")
        sys.stderr.flush()

        # Leaving the network can block while a link to a partitioned host times out: bound it.
        def leave() -> None:
            transport.close()
            if isinstance(clock, LockstepClock):
                clock.close()
            session.close()

        watching.set()
        closer = threading.Thread(target=leave, daemon=True)
        closer.start()
        closer.join(timeout=2.0)
    return code


def _refuse_start(session: zenoh.Session, cfg: DeployConfig, args: argparse.Namespace, problem: str) -> int:
    """Tell the runner why this node cannot start (its log gets it too), and leave."""
    sys.stderr.write(f"node {args.node} on {args.host}: {problem}\n")
    body = json.dumps({"host": args.host, "node": args.node, "problem": problem[:PROBLEM_LIMIT]})
    try:
        session.put(problem_key(cfg.system, args.run, args.host, args.node), body.encode())
        time.sleep(0.2)  # the put leaves before the session closes
    finally:
        session.close()
    return EXIT_CONFIG


if __name__ == "__main__":
    rc = node_main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)  # do not wait for Zenoh's threads at interpreter exit
