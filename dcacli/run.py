"""``dca run SPEC --controllers MODULE``: run a verified spec in this process on the embedded runtime.

The spec passes the same gate as ``dca gen`` (:mod:`dcacli.gate`: the same ``--accept
CHECK:SUBJECT``, the same messages, the same exit codes). ``MODULE`` (a module name
importable from the current directory, or a ``.py`` file) provides the controller
classes: its ``CONTROLLERS`` dict (type name -> class) if it has one, else a module
attribute named like each controller type. The event trace is printed live
(``--quiet`` to silence it) and written as JSON lines with ``--trace FILE``.
``--monitor`` checks every event against the verified LTS and stops the run at the
first one it does not allow: it follows the stored LTS (:class:`dcagen.monitor.LtsMonitor`)
where the gate explored it, and steps the semantics event by event
(:class:`dcagen.monitor_step.StepMonitor`) where the compositional engine decided the
spec without its flat LTS (``--engine``, default ``auto``, as ``dca check``). A distributed
run (``--deploy``) cannot be monitored: see :data:`NO_DISTRIBUTED_MONITOR`.
``--clock sim`` (default) runs in simulated time up to
``--until`` seconds (default 600); ``--clock wall`` in real time (no limit unless
``--until``; Ctrl-C stops it cleanly). ``--deploy FILE`` runs it distributed
(:mod:`dcagen.dist.run`); there ``SPEC`` may also be a package ``dca gen`` wrote, whose
spec passed the gate when it was generated.

An exception raised by a controller class (its constructor, its ``init()``) is the
user's error: it is reported with its place in the user's file, exit 2.

Exit codes: 0 the root ended done, 1 it failed, 2 bad input (spec errors, a missing
module or controller class, a controller that raised while starting), 4 the monitor
stopped it, 5 the run did not end, 6 inconclusive verification, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from dcacli.config import DEPLOYED_CONFIG, add_run_options
from dcacli.exitcodes import ExitCode
from dcacli.gate import add_gate_arguments, admit
from dcacli.guard import Outcome
from dcacli.options import add_engine
from dcacli.registry import Subcommand
from dcagen.build import deployment_of
from dcagen.config.locate import open_for_run
from dcagen.monitor import LtsMonitor, Violation
from dcagen.monitor_step import StepMonitor
from dcagen.runtime import (
    DeploymentError,
    JsonlWriter,
    RunResult,
    RunStatus,
    Runtime,
    SimClock,
    TraceEvent,
    WallClock,
    format_event,
)
from dcagen.runtime.clock import Clock
from dcagen.runtime.launch import LaunchError, controller_classes, load_module
from dcaverify.verify import Engine

__all__ = ["COMMAND", "NO_DISTRIBUTED_MONITOR", "run_run"]

#: Why ``--monitor`` refuses ``--deploy``. The runner gets the other hosts' labels only as
#: stamped records that it merges after the run (:meth:`dcagen.dist.tracing.TracePlane.
#: merged_trace`); the merged Lamport order keeps each reaction chain in the embedded
#: order, but the chains of events that happen at once on different hosts may interleave,
#: and a monitor of the semantics takes one reaction at a time.
NO_DISTRIBUTED_MONITOR = (
    "--monitor is not available for distributed runs (--deploy): the runner receives the "
    "other hosts' events only after the run, merged in Lamport order, where the reactions of "
    "events that happen at once on different hosts may interleave, so a monitor could neither "
    "stop the run at a violation nor tell an interleaving from one; run without --monitor, "
    "or run the spec in one process (without --deploy) to monitor it"
)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="the .dca spec")
    p.add_argument(
        "--controllers",
        required=True,
        metavar="MODULE",
        help="module (or .py file) with the controller classes: CONTROLLERS dict or one attribute per type",
    )
    p.add_argument("--root", default=None, help="which root to run (default: the first, `main`)")
    p.add_argument("--trace", metavar="FILE", default=None, help="write the event trace as JSON lines")
    p.add_argument("--monitor", action="store_true", help="check every event online against the verified LTS")
    p.add_argument("--clock", choices=("sim", "wall"), default="sim", help="simulated (default) or wall time")
    p.add_argument(
        "--until", type=float, default=None, help="stop after this many seconds (sim default: 600)"
    )
    p.add_argument("--quiet", action="store_true", help="do not print the trace live")
    add_gate_arguments(p)
    add_engine(p)
    add_run_options(p)
    p.add_argument(
        "--deploy",
        metavar="FILE",
        default=None,
        help="run distributed over the hosts of this deploy.toml, on Zenoh (see docs/distributed.md)",
    )
    p.add_argument(
        "--insecure",
        action="store_true",
        help="with --deploy: accept plaintext tcp/ endpoints: no encryption, no authentication of hosts, "
        "no access control — anyone who can reach a router can read and forge every message",
    )


def _run_deployed(args: argparse.Namespace, outcome: Outcome) -> int:
    from dcagen.dist.run import run_deployed

    code = run_deployed(
        args.spec,
        args.deploy,
        args.controllers,
        root=args.root,
        until=args.until,
        trace=args.trace,
        quiet=args.quiet,
        insecure=args.insecure,
    )
    return outcome.settle(ExitCode(code))


def _ended(root: str, result: RunResult) -> tuple[ExitCode, str]:
    """The exit code and the last line for a run that returned ``result``."""
    code = ExitCode(result.exit_code)
    if result.status is RunStatus.DONE:
        return code, f"{root}: done"
    if result.status in (RunStatus.FAILED, RunStatus.INIT_FAILED):
        why = f": {result.reason}" if result.reason else ""
        return code, f"{root}: {result.status.value}{why}"
    return code, f"{root}: did not end ({result.status.value}: {result.reason})"


def run_run(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca run`` with parsed arguments."""
    out, err = sys.stdout, sys.stderr
    if args.deploy and args.monitor:
        err.write(NO_DISTRIBUTED_MONITOR + "\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if args.deploy and (args.config_db or args.config_key):
        err.write(DEPLOYED_CONFIG + "\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if args.deploy and not Path(args.deploy).is_file():
        err.write(f"dca run --deploy {args.deploy}: no such file (see docs/distributed.md)\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if args.deploy and Path(args.spec).is_dir():
        # A package dca-gen wrote: its spec passed the gate when it was generated.
        return _run_deployed(args, outcome)
    ok = admit(args.spec, args.accept, args.max_states, err, Engine(getattr(args, "engine", "auto")))
    if isinstance(ok, ExitCode):
        return outcome.settle(ok)
    if args.deploy:
        return _run_deployed(args, outcome)
    try:
        dep = deployment_of(ok.model, args.root)
        classes = controller_classes(load_module(args.controllers), [c.name for c in dep.controller_types])
        config = open_for_run(args.config_db, args.config_key)
    except (ValueError, LaunchError) as e:
        err.write(f"{e}\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    clock: Clock = SimClock() if args.clock == "sim" else WallClock(keep_alive=True)
    until = args.until if args.until is not None else (600.0 if args.clock == "sim" else None)
    sinks: list[Callable[[TraceEvent], None]] = []
    if not args.quiet:

        def live(ev: TraceEvent) -> None:
            out.write(format_event(ev) + "\n")
            out.flush()

        sinks.append(live)
    monitor: LtsMonitor | StepMonitor | None = None
    if args.monitor:
        # The gate verified the root completely: the monitor follows its LTS where the gate
        # explored it, else the semantics itself (the compositional engine decided it).
        lts = ok.report.ltss.get(dep.root)
        monitor = LtsMonitor(lts) if lts is not None else StepMonitor(ok.model, dep.root)
        sinks.insert(0, monitor)
    trace_file = open(args.trace, "w", encoding="utf-8") if args.trace else None
    try:
        if trace_file is not None:
            sinks.append(JsonlWriter(trace_file))
        try:
            rt = Runtime(dep, classes, clock=clock, sinks=sinks, config=config)
        except DeploymentError as e:
            err.write(f"{e}\n")
            return outcome.settle(ExitCode.SPEC_ERRORS)
        if monitor is not None:

            def halt(v: Violation) -> None:
                rt.halt(f"monitor: {v.event.label} is not allowed by the LTS")

            monitor.on_violation = halt
        try:
            result: RunResult | None = rt.run(until=until, shutdown=False)
        except KeyboardInterrupt:
            result = None
        if monitor is not None:
            monitor.active = False
        rt.shutdown()
    finally:
        if trace_file is not None:
            trace_file.close()
    if result is None:
        err.write("interrupted: every running controller was stopped\n")
        return outcome.settle(ExitCode.INTERRUPTED)
    if monitor is not None and monitor.violation is not None:
        err.write(monitor.violation.report() + "\n")
        return outcome.settle(ExitCode.MONITOR_STOPPED)
    code, line = _ended(dep.root, result)
    err.write(line + "\n")
    return outcome.settle(code)


COMMAND = Subcommand(
    "run",
    "run a spec on the embedded runtime with your controllers",
    configure,
    run_run,
    (
        ExitCode.OK,
        ExitCode.CHECK_FAILED,
        ExitCode.SPEC_ERRORS,
        ExitCode.INTERNAL,
        ExitCode.MONITOR_STOPPED,
        ExitCode.NOT_ENDED,
        ExitCode.INCONCLUSIVE,
        ExitCode.INTERRUPTED,
    ),
)
