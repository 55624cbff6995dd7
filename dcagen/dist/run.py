"""``dca run SPEC --deploy deploy.toml``: one run spread over the deployment's hosts.

:func:`run_distributed` is the runner. It hosts the root's supervisor (and the
runtime, the root's parent) in its own process on ``runner_host``, asks a
:class:`Launcher` to start the other instances as node processes on their hosts
(:class:`ExecuterLauncher`: signed requests to each host's executer;
:class:`LocalLauncher`: subprocesses of this process, with the hosts' routers in this
process, for loopback tests), and then runs the two phases of the start-up across
the hosts: it waits until every instance's liveliness token is up (every node has
created, wired and bound its part), sends ``Init`` down the tree (each controller's
``init()``, confirmed up the tree), and only then ``Start``. Data flows from
controller node to controller node; supervisors see only control messages.

Each node resolves its controllers' parameters from its host's configuration repository
before it announces anything; a node that cannot says why on ``P/problem/<host>/<node>``,
and the runner ends the start-up with :class:`NodeConfigurationError` (``dca run`` exit 2,
as for an embedded run). The runner's own runtime resolves only the root's.

When the root ends (or ``until`` passes, or a start-up step fails) the runner stops
what still runs, tells every node to exit, and the launcher makes sure that every
process it started is gone (waiting, then ``SIGKILL``): no orphans.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, TextIO

import zenoh

from dcagen.dist.deploy import DeployConfig, DeployError, load_deploy
from dcagen.dist.lockstep import LockstepClock, TimeError, make_clock
from dcagen.dist.node import build_deployment, controller_table, host_config, open_checked, watch_problems
from dcagen.dist.policy import INSECURE_HELP
from dcagen.dist.zenoh_transport import ZenohTransport
from dcagen.runtime import Deployment, RunResult, RunStatus, Runtime, TraceEvent, format_event


class NodeConfigurationError(DeployError):
    """A node's controller parameters cannot be provided by its host's configuration
    repository: nothing was started (the message holds each node's located problems)."""


@dataclass(frozen=True)
class NodePlan:
    """One node process: its id, its deployment host, the instances it binds."""

    node: str
    host: str
    instances: tuple[str, ...]


def plan_nodes(dep: Deployment, cfg: DeployConfig) -> tuple[NodePlan, ...]:
    """The node processes of a run (the root stays with the runner).

    ``placement = "instance"``: one process per instance (a crash fails exactly that
    instance); ``"host"``: one process per host for all its instances."""
    plans: list[NodePlan] = []
    by_host: dict[str, list[str]] = {}
    for inst in dep.instances:
        if inst.path == dep.root:
            continue
        host = cfg.host_of(inst.host)
        if cfg.placement == "instance":
            plans.append(NodePlan(inst.path, host, (inst.path,)))
        else:
            by_host.setdefault(host, []).append(inst.path)
    for host, paths in by_host.items():
        plans.append(NodePlan(f"host-{host}", host, tuple(paths)))
    return tuple(plans)


@dataclass(frozen=True)
class NodeCommand:
    """What a launcher needs to start one node (an argv list: nothing goes through a shell)."""

    plan: NodePlan
    run_id: str
    deploy: str
    spec: str
    controllers: str  #: a module name, imported from :attr:`module_dir`
    module_dir: str
    root: str
    epoch: float
    insecure: bool = False  #: the deployment was loaded with ``--insecure`` (plaintext links)

    def node_argv(self) -> list[str]:
        """The node's own command line. The toolkit comes from the installed distribution
        of ``sys.executable``; ``-P`` keeps the working directory out of ``sys.path``, and
        the node puts only :attr:`module_dir` there, to import :attr:`controllers`."""
        return [
            sys.executable,
            "-P",
            "-m",
            "dcagen.dist.node",
            "--deploy", self.deploy,
            "--host", self.plan.host,
            "--run", self.run_id,
            "--node", self.plan.node,
            "--spec", self.spec,
            "--controllers", self.controllers,
            "--module-dir", self.module_dir,
            "--root", self.root,
            "--instances", ",".join(self.plan.instances),
            "--epoch", repr(self.epoch),
            *(["--insecure"] if self.insecure else []),
        ]  # fmt: skip

    def argv(self, parent_pid: int, grace: float = 2.0) -> list[str]:
        """The command line that starts the node under its guard (:mod:`dcagen.dist.guard`:
        ``SIGTERM`` when ``parent_pid`` dies, ``SIGKILL`` ``grace`` seconds later, every
        process the node's controllers started reaped)."""
        return [sys.executable, "-P", "-m", "dcagen.dist.guard", "--grace", repr(grace),
                "--parent-pid", str(parent_pid), "--", *self.node_argv()]  # fmt: skip


def controllers_module(controllers: str) -> tuple[str, str]:
    """``(module, directory)`` of what ``--controllers`` names for the runner: a ``.py``
    file is the module of its stem in its directory; a module name is looked up as the
    runner imports it (the current directory first)."""
    import importlib.util

    if controllers.endswith(".py") or os.sep in controllers:
        p = Path(controllers).resolve()
        return p.stem, str(p.parent)
    top = controllers.split(".")[0]
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    found = importlib.util.find_spec(top)
    if found is None or found.origin is None:
        raise DeployError(f"--controllers {controllers}: no module {top!r} here")
    origin = Path(found.origin)
    where = origin.parent.parent if origin.name == "__init__.py" else origin.parent
    return controllers, str(where)


class Launcher(Protocol):
    """Starts node processes on their hosts and makes sure they are gone afterwards."""

    def prepare(self, cfg: DeployConfig) -> None: ...

    def start(self, commands: Sequence[NodeCommand]) -> None: ...

    def failures(self) -> list[str]:
        """Nodes that already exited, with what they said (for start-up errors)."""
        ...

    def finish(self, timeout: float) -> None: ...


#: the grace period of the guards a :class:`LocalLauncher` starts (SIGTERM -> SIGKILL)
GUARD_GRACE_S = 2.0


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class LocalLauncher:
    """Every host's router in this process, every node a subprocess of it (loopback tests)."""

    def __init__(self) -> None:
        self.routers: dict[str, zenoh.Session] = {}
        self.procs: dict[str, tuple[subprocess.Popen[bytes], Path]] = {}
        self._tmp = tempfile.TemporaryDirectory(prefix="dca-nodes-")

    def prepare(self, cfg: DeployConfig) -> None:
        for host in cfg.hosts:
            if host not in self.routers:
                self.routers[host] = cfg.open_router(host)

    def start(self, commands: Sequence[NodeCommand]) -> None:
        for c in commands:
            errf = Path(self._tmp.name) / f"{c.plan.node}.err"
            with open(errf, "wb") as err:
                p = subprocess.Popen(
                    c.argv(os.getpid(), GUARD_GRACE_S), cwd=self._tmp.name, stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL, stderr=err, start_new_session=True,
                )  # fmt: skip
            self.procs[c.plan.node] = (p, errf)

    def failures(self) -> list[str]:
        out = []
        for node, (p, errf) in self.procs.items():
            if p.poll() is not None:
                out.append(f"node {node} exited with {p.returncode}: {errf.read_text().strip()[-500:]}")
        return out

    def pids(self) -> list[int]:
        return [p.pid for p, _ in self.procs.values()]

    def finish(self, timeout: float) -> None:
        """Wait up to ``timeout`` for the nodes to end; then ``SIGTERM`` each guard that is
        left (its node stops its controllers), and ``SIGKILL`` the process group of what is
        still there after the guard's grace period. Returns once every group is empty."""
        deadline = time.monotonic() + timeout
        for p, _ in self.procs.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
        left = [p for p, _ in self.procs.values() if p.poll() is None]
        for p in left:
            p.terminate()
        deadline = time.monotonic() + GUARD_GRACE_S + 1.0
        for p in left:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
        for p in left:
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        deadline = time.monotonic() + 2.0
        for p, _ in self.procs.values():  # the group (guard, node, what it started) is gone
            while time.monotonic() < deadline and _group_alive(p.pid):
                time.sleep(0.02)

    def close(self) -> None:
        for s in self.routers.values():
            s.close()
        self.routers.clear()
        self._tmp.cleanup()


@dataclass(frozen=True)
class DistResult:
    """How a distributed run ended, with the merged trace of every node."""

    result: RunResult
    trace: tuple[TraceEvent, ...]
    run_id: str
    epoch: float = 0.0  #: wall-clock time (``time.time()``) that trace times count from
    control_messages: int = 0
    notes: tuple[str, ...] = field(default=())

    @property
    def labels(self) -> list[str]:
        return [e.label for e in self.trace]


def run_distributed(
    spec: str,
    deploy: str,
    controllers: str,
    *,
    launcher: Launcher,
    root: str | None = None,
    until: float | None = None,
    startup_timeout: float = 30.0,
    on_started: Callable[[ZenohTransport], None] | None = None,
    trace_grace: float = 0.3,
    insecure: bool = False,
) -> DistResult:
    """Run ``spec`` over the hosts of ``deploy`` (see the module docs).

    ``until`` is in seconds from the run signal (phase two). ``on_started(transport)`` is
    called once the run signal was given (tests inject faults). ``insecure`` accepts a
    deployment without TLS (see :data:`dcagen.dist.deploy.INSECURE_COST`)."""
    cfg = load_deploy(deploy, insecure=insecure)
    dep = build_deployment(spec, root)
    classes = controller_table(controllers, dep)
    plans = plan_nodes(dep, cfg)
    for inst in dep.instances:  # every host must be mapped before anything starts
        cfg.host_of(inst.host)
    run_id = "r" + secrets.token_hex(4)
    epoch = time.time()
    launcher.prepare(cfg)
    session = open_checked(cfg.client_config(cfg.runner_host), f"runner on {cfg.runner_host}")
    try:
        clock = make_clock(cfg.time, session, cfg.system, f"{cfg.runner_host}/{run_id}/runner")
    except TimeError:
        session.close()
        raise
    transport = ZenohTransport(
        session,
        f"{cfg.system}/{run_id}",
        "runner",
        clock,
        local={"", dep.root},
        placement=cfg.placement_of(dep, cfg.runner_host),
        groups=[i.path for i in dep.groups()],
        collect=True,
        epoch=epoch,
        inline_events=any(i.path == dep.root for i in dep.groups()),  # it binds no controller
    )
    notes: list[str] = []
    problems: dict[str, str] = {}
    watch = watch_problems(session, cfg.system, run_id, {p.node: p.host for p in plans}, problems)
    try:
        store = host_config(cfg, cfg.runner_host, dep, classes, [dep.root])
        rt = Runtime(dep, classes, clock=clock, transport=transport, config=store, config_for={dep.root})
        dpath, spath = str(Path(deploy).resolve()), str(Path(spec).resolve())
        module, module_dir = controllers_module(controllers)
        commands = [
            NodeCommand(p, run_id, dpath, spath, module, module_dir, dep.root, epoch, cfg.insecure)
            for p in plans
        ]
        launcher.start(commands)
        want = [p for plan in plans for p in plan.instances]
        deadline = time.monotonic() + startup_timeout
        missing = transport.wait_alive(want, 0.0)
        while missing and not problems and time.monotonic() < deadline:
            missing = transport.wait_alive(want, min(0.1, max(0.0, deadline - time.monotonic())))
        if problems:
            raise NodeConfigurationError("\n".join(problems[n] for n in sorted(problems)))
        if missing:
            why = launcher.failures()
            result = RunResult(
                RunStatus.INIT_FAILED,
                reason=f"these instances never came up within {startup_timeout:g} s: "
                + ", ".join(sorted(missing))
                + (" — " + " | ".join(why) if why else ""),
            )
        else:
            if on_started is not None:
                hook = on_started
                clock.post(lambda: hook(transport))
            # ``until`` counts from the run signal, not from the start of the processes.
            if isinstance(clock, LockstepClock):
                clock.release()  # simulated time runs from the run signal on
            result = rt.run(until=None if until is None else clock.now() + until)
            if isinstance(clock, LockstepClock) and clock.failure:
                result = RunResult(RunStatus.HALTED, reason=clock.failure)
        time.sleep(trace_grace)  # the last trace samples of other nodes are in flight
    finally:
        watch.undeclare()
        transport.request_shutdown()
        launcher.finish(timeout=5.0)
        transport.close()
        if isinstance(clock, LockstepClock):
            clock.close()
        session.close()
    trace = tuple(transport.merged_trace())
    return DistResult(
        RunResult(result.status, result.value, result.reason, trace),
        trace,
        run_id,
        epoch,
        transport.messages,
        tuple(notes),
    )


def run_distributed_cli(
    spec: str, deploy: str, controllers: str, *, root: str | None, until: float | None,
    live: Callable[[TraceEvent], None] | None = None,
    on_started: Callable[[ZenohTransport], None] | None = None, insecure: bool = False,
) -> DistResult:  # fmt: skip
    """What ``dca run SPEC --deploy FILE`` calls: the executers of the deployment start the nodes."""
    from dcagen.dist.executer import ExecuterLauncher

    cfg = load_deploy(deploy, insecure=insecure)
    launcher = ExecuterLauncher(cfg)
    try:
        res = run_distributed(
            spec, deploy, controllers, launcher=launcher, root=root, until=until, on_started=on_started,
            insecure=insecure,
        )  # fmt: skip
    finally:
        launcher.close()
    if live is not None:
        for ev in res.trace:
            live(ev)
    return res


__all__ = [
    "DeployError",
    "DistResult",
    "Launcher",
    "LocalLauncher",
    "NodeCommand",
    "NodeConfigurationError",
    "NodePlan",
    "controllers_module",
    "plan_nodes",
    "run_deployed",
    "run_distributed",
    "run_distributed_cli",
]


def run_deployed(
    spec: str,
    deploy: str,
    controllers: str,
    *,
    root: str | None = None,
    until: float | None = None,
    trace: str | None = None,
    quiet: bool = False,
    out: TextIO | None = None,
    err: TextIO | None = None,
    insecure: bool = False,
) -> int:
    """``dca run SPEC --deploy FILE``, for the CLI: prints the merged trace (unless
    ``quiet``), writes it as JSON lines to ``trace``, and returns ``dca run``'s exit code:
    0 the root ended done, 1 it failed (or the start-up failed), 2 bad input (deployment
    file, spec, controllers, an executer that refuses or is not there), 5 it did not end."""
    from dcagen.dist.executer import ExecuterError

    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    try:
        res = run_distributed_cli(spec, deploy, controllers, root=root, until=until, insecure=insecure)
    except (DeployError, ExecuterError, ConnectionError, LookupError, ValueError, TimeError) as e:
        err.write(f"dca run --deploy {deploy}: {e}\n")
        return 2
    if not quiet:
        for ev in res.trace:
            out.write(format_event(ev) + "\n")
    if trace:
        with open(trace, "w", encoding="utf-8") as fh:
            for ev in res.trace:
                fh.write(ev.to_json() + "\n")
    r = res.result
    why = f": {r.reason}" if r.reason else ""
    err.write(f"{res.trace[0].instance if res.trace else 'root'}: {r.status.value}{why}\n")
    return r.exit_code


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m dcagen.dist.run SPEC --deploy FILE --controllers MODULE [--json OUT]``:
    a distributed run through the deployment's executers; prints the trace, exit code as
    ``dca run`` (0 done, 1 fail, 5 did not end)."""
    import argparse
    import json

    p = argparse.ArgumentParser(prog="python -m dcagen.dist.run")
    p.add_argument("spec")
    p.add_argument("--deploy", required=True)
    p.add_argument("--controllers", required=True)
    p.add_argument("--root", default=None)
    p.add_argument("--until", type=float, default=None)
    p.add_argument("--json", default=None, help="write the result (status, trace, run id) as JSON here")
    p.add_argument("--started-file", default=None, help="touch this file once the run signal is given")
    p.add_argument("--insecure", action="store_true", help=INSECURE_HELP)
    args = p.parse_args(argv)
    started: Callable[[ZenohTransport], None] | None = None
    if args.started_file:
        marker = Path(args.started_file)

        def started(_t: ZenohTransport) -> None:
            marker.write_text(repr(time.time()))

    from dcagen.dist.requester import ExecuterError

    try:
        res = run_distributed_cli(
            args.spec, args.deploy, args.controllers, root=args.root, until=args.until, on_started=started,
            insecure=args.insecure,
        )  # fmt: skip
    except (DeployError, ExecuterError, ConnectionError, LookupError, ValueError, TimeError) as e:
        sys.stderr.write(f"python -m dcagen.dist.run --deploy {args.deploy}: {e}\n")
        return 2
    for ev in res.trace:
        print(f"{ev.time:10.4f}  {ev.label}" + (f"  reason={ev.reason!r}" if ev.reason else ""))
    if args.json:
        out = {
            "status": res.result.status.value,
            "reason": res.result.reason,
            "run_id": res.run_id,
            "epoch": res.epoch,
            "trace": [json.loads(e.to_json()) for e in res.trace],
        }
        Path(args.json).write_text(json.dumps(out))
    return res.result.exit_code


if __name__ == "__main__":
    sys.exit(main())
