"""One node of a distributed run: ``python -m dcagen.dist.node ...`` (started by an executer).

A node loads the spec, builds the run's :class:`~dcagen.runtime.Runtime` with a
:class:`~dcagen.dist.zenoh_transport.ZenohTransport` that binds only its own
instances (``--instances``), announces them with liveliness tokens and serves them
until the runner says the run is over, its parent supervisor disappears, or its
parent process (the executer) dies. On the way out it stops every controller of its
own that still runs (their ``stop()`` hooks bring the hardware to a safe state).

Exit codes: 0 shut down by the runner, 2 bad arguments or spec, 3 orphaned (the
parent supervisor or the executer is gone), 4 the Zenoh router cannot be reached.
"""

from __future__ import annotations

import argparse
import ctypes
import importlib.util
import json
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import zenoh

from dcagen.dist.deploy import NAME_RE, PATH_RE, DeployConfig, DeployError, load_deploy
from dcagen.dist.zenoh_transport import ZenohTransport
from dcagen.runtime import Deployment, Runtime, WallClock
from dcagen.runtime.messages import Stop as StopMsg

log = logging.getLogger("dca.dist.node")

EXIT_SHUTDOWN = 0
EXIT_BAD_INPUT = 2
EXIT_ORPHANED = 3
EXIT_UNREACHABLE = 4


def die_with_parent(parent_pid: int) -> None:
    """Make the kernel kill this process when its parent dies (Linux ``PR_SET_PDEATHSIG``)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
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


def controller_table(module: str, dep: Deployment) -> dict[str, type]:
    from dcagen.runtime.launch import controller_classes, load_module

    return dict(controller_classes(load_module(module), [c.name for c in dep.controller_types]))


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m dcagen.dist.node")
    p.add_argument("--deploy", required=True)
    p.add_argument("--host", required=True)
    p.add_argument("--run", required=True, help="run id (a key chunk)")
    p.add_argument("--node", required=True)
    p.add_argument("--spec", required=True)
    p.add_argument("--controllers", required=True)
    p.add_argument("--root", default=None)
    p.add_argument("--instances", required=True, help="comma-separated instance paths")
    p.add_argument("--epoch", type=float, default=None)
    p.add_argument("--parent-pid", type=int, default=0)
    p.add_argument(
        "--parent-grace", type=float, default=30.0,
        help="exit when a parent supervisor has not appeared after this many seconds",
    )  # fmt: skip
    return p.parse_args(argv)


def node_main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    args = parse_args(argv)
    die_with_parent(args.parent_pid)
    instances = [p for p in args.instances.split(",") if p]
    bad = [x for x in (args.host, args.run, args.node) if not NAME_RE.match(x)]
    bad += [p for p in instances if not PATH_RE.match(p)]
    if bad:
        sys.stderr.write(f"node: refusing malformed names: {bad}\n")
        return EXIT_BAD_INPUT
    try:
        cfg: DeployConfig = load_deploy(args.deploy)
        if args.host not in cfg.hosts:
            raise DeployError(f"{args.deploy}: no host {args.host!r}")
        dep = build_deployment(args.spec, args.root)
        classes = controller_table(args.controllers, dep)
    except (DeployError, ValueError, LookupError) as e:
        sys.stderr.write(f"node {args.node}: {e}\n")
        return EXIT_BAD_INPUT
    unknown = [p for p in instances if p not in dep.by_path]
    if unknown:
        sys.stderr.write(f"node {args.node}: no such instances in the spec: {unknown}\n")
        return EXIT_BAD_INPUT
    try:
        session = open_checked(cfg.client_config(args.host), f"node {args.node} on {args.host}")
    except ConnectionError as e:
        sys.stderr.write(f"{e}\n")
        return EXIT_UNREACHABLE
    clock = WallClock(keep_alive=True)
    transport = ZenohTransport(
        session,
        f"{cfg.system}/{args.run}",
        args.node,
        clock,
        local=instances,
        parents={i.path: i.parent for i in dep.instances},
        groups=[i.path for i in dep.groups()],
        epoch=args.epoch,
    )
    rt = Runtime(dep, classes, clock=clock, transport=transport)
    signal.signal(signal.SIGTERM, lambda *_: clock.halt())
    born = time.monotonic()

    def watchdog() -> None:
        transport.check_parents(since=born, grace=args.parent_grace)
        clock.call_later(0.5, watchdog)

    clock.call_later(0.5, watchdog)
    code = EXIT_SHUTDOWN
    try:
        clock.run(stop=lambda: transport.shutdown_requested or bool(transport.orphaned))
        if transport.orphaned and not transport.shutdown_requested:
            code = EXIT_ORPHANED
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
            "orphaned": transport.orphaned,
        }
        sys.stderr.write("dca-node-stats " + json.dumps(stats) + "\n")
        sys.stderr.flush()

        # Leaving the network can block while a link to a partitioned host times out: bound it.
        def leave() -> None:
            transport.close()
            session.close()

        closer = threading.Thread(target=leave, daemon=True)
        closer.start()
        closer.join(timeout=2.0)
    return code


if __name__ == "__main__":
    rc = node_main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)  # do not wait for Zenoh's threads at interpreter exit
