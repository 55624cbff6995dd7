"""``dca-gen`` (``dca gen``) and ``dca run``.

``dca-gen SPEC -o DIR`` checks the spec (front end, then every verifier check) and
writes the generated package (:mod:`dcagen.generate`). It refuses:

* a spec with errors — exit 2, with the diagnostics;
* a spec with failing checks — exit 1, with each failing verdict and its witness,
  unless every failing finding is accepted by name: ``--accept CHECK:SUBJECT``
  (``--accept non-termination:main``). An ``--accept`` that matches nothing is a
  warning (it may be stale).

``--check-only`` writes nothing: exit 0 when ``DIR`` still holds exactly what the spec
generates, 1 (listing the differences) otherwise.

``dca run SPEC --controllers MODULE`` runs the spec in this process on the embedded
runtime. ``MODULE`` (a module name importable from the current directory, or a
``.py`` file) provides the controller classes: its ``CONTROLLERS`` dict (type name ->
class) if it has one, else a module attribute named like each controller type. The
event trace is printed live (``--quiet`` to silence it) and written as JSON lines
with ``--trace FILE``. ``--monitor`` checks every event against the verified LTS and
stops the run at the first one it does not allow. ``--clock sim`` (default) runs in
simulated time up to ``--until`` seconds (default 600); ``--clock wall`` in real time
(no limit unless ``--until``; Ctrl-C stops it cleanly).

Exit codes of ``dca run``: 0 the root ended done, 1 it failed (or an ``init()``
failed), 2 bad input (spec errors, a missing module or controller class), 3 the run
did not end (time limit, nothing left to happen, interrupted), 4 the monitor stopped it.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

from dcagen.build import deployment_of
from dcagen.generate import GenerationError, SpecInfo, Verdict, check_package, render_package, write_package
from dcagen.monitor import LtsMonitor, Violation
from dcagen.runtime import (
    DeploymentError,
    JsonlWriter,
    RunStatus,
    Runtime,
    SimClock,
    TraceEvent,
    WallClock,
    format_event,
)
from dcagen.runtime.clock import Clock
from dcagen.runtime.launch import LaunchError, controller_classes, load_module
from semantics.diagnostics import render
from semantics.frontend import FrontendResult, load_file

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_NOT_ENDED = 3
EXIT_MONITOR = 4


# ====================================================================== shared
def _load(spec: str, err: TextIO) -> FrontendResult | None:
    res = load_file(spec)
    for d in res.diagnostics:
        err.write(render(d, res.source) + "\n")
    if not res.ok or res.model is None:
        n = len(res.errors)
        err.write(f"{spec}: {n} error{'s' if n != 1 else ''}: nothing generated or run\n")
        return None
    return res


def _guard(body: Callable[[], int]) -> int:
    try:
        return body()
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return EXIT_NOT_ENDED
    except BrokenPipeError:
        return EXIT_OK
    except SystemExit:
        raise
    except BaseException as e:  # the catch-all is the point: no traceback for users
        if os.environ.get("DCA_DEBUG"):
            traceback.print_exc()
        sys.stderr.write(
            f"internal error: {type(e).__name__}: {e}\n"
            "this is a bug in the DCA toolkit; please report it (DCA_DEBUG=1 shows the traceback)\n"
        )
        return EXIT_INTERNAL


# ====================================================================== gen
def add_gen_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="the .dca spec")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="directory of the generated package")
    p.add_argument(
        "--accept",
        action="append",
        default=[],
        metavar="CHECK:SUBJECT",
        help="accept one failing finding by its check and subject (repeatable)",
    )
    p.add_argument(
        "--check-only", action="store_true", help="verify DIR still matches the spec; write nothing"
    )
    p.add_argument("--max-states", type=int, default=1_000_000, help="state limit of the exploration")


def _parse_accept(items: Sequence[str], err: TextIO) -> set[tuple[str, str]] | None:
    from dcaverify.verdict import CheckName

    out: set[tuple[str, str]] = set()
    for item in items:
        check, sep, subject = item.partition(":")
        if not sep or not subject.strip():
            err.write(f"--accept {item!r}: write it as CHECK:SUBJECT, e.g. --accept non-termination:main\n")
            return None
        try:
            CheckName.parse(check)
        except ValueError as e:
            err.write(f"--accept {item!r}: {e}\n")
            return None
        out.add((check.strip(), subject.strip()))
    return out


def run_gen(args: argparse.Namespace) -> int:
    """``dca gen`` / ``dca-gen`` with parsed arguments."""
    from dcaverify.report import render_result
    from dcaverify.verify import run_checks

    out, err = sys.stdout, sys.stderr
    accepted = _parse_accept(args.accept, err)
    if accepted is None:
        return EXIT_BAD_INPUT
    res = _load(args.spec, err)
    if res is None:
        return EXIT_BAD_INPUT
    model = res.model
    assert model is not None
    report = run_checks(model, max_states=args.max_states)
    verdicts: list[Verdict] = []
    refused = []
    used: set[tuple[str, str]] = set()
    for root, results in report.results.items():
        for r in results:
            key = (r.check.value, r.subject)
            ok = key in accepted
            if ok and r.failed:
                used.add(key)
            verdicts.append(Verdict(root, r.check.value, r.status.value, r.subject, ok and r.failed))
            if r.failed and not ok:
                refused.append(r)
    for check, subject in sorted(accepted - used):
        err.write(f"warning: --accept {check}:{subject} matches no finding (is it stale?)\n")
    if refused:
        for i, r in enumerate(refused, 1):
            err.write(render_result(r, model, i) + "\n")
        err.write(
            f"{args.spec}: {len(refused)} failing check{'s' if len(refused) != 1 else ''}: "
            "nothing generated. Fix the spec, or accept a finding you mean to keep with\n"
            + "".join(f"  --accept {shlex.quote(r.check.value + ':' + r.subject)}\n" for r in refused)
        )
        return EXIT_FAILED
    text = res.source(args.spec) or Path(args.spec).read_text(encoding="utf-8")
    spec = SpecInfo.of(args.spec, text, res.sources)
    try:
        files = render_package(model, spec, verdicts)
    except GenerationError as e:
        err.write(f"{args.spec}: cannot generate: {e}\n")
        return EXIT_BAD_INPUT
    if args.check_only:
        problems = check_package(files, args.out)
        if problems:
            for p in problems:
                err.write(p + "\n")
            err.write(f"{args.out}: stale: regenerate with dca-gen {args.spec} -o {args.out}\n")
            return EXIT_FAILED
        out.write(f"{args.out}: up to date with {args.spec} (sha256 {spec.sha256[:12]})\n")
        return EXIT_OK
    paths = write_package(files, args.out)
    n_sup = sum(1 for f in files if f.path.startswith("supervisors/") and not f.path.endswith("__init__.py"))
    out.write(
        f"{args.out}: wrote {len(paths)} files ({n_sup} supervisor module{'s' if n_sup != 1 else ''}, "
        f"skeletons.py, manifest.json) from {args.spec}\n"
    )
    return EXIT_OK


def gen_main(argv: Sequence[str] | None = None) -> int:
    """``dca-gen`` with ``argv`` (default: ``sys.argv[1:]``); returns the exit code."""
    parser = argparse.ArgumentParser(
        prog="dca-gen", description="generate supervisors from a verified DCA spec"
    )
    add_gen_arguments(parser)
    args = parser.parse_args(argv)
    return _guard(lambda: run_gen(args))


def main() -> None:
    """Console script ``dca-gen``."""
    sys.exit(gen_main())


# ====================================================================== run
def add_run_arguments(p: argparse.ArgumentParser) -> None:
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
    p.add_argument("--max-states", type=int, default=1_000_000, help="state limit for --monitor's LTS")
    p.add_argument(
        "--deploy",
        metavar="FILE",
        default=None,
        help="run distributed over the hosts of this deploy.toml, on Zenoh (see docs/distributed.md)",
    )


ControllerLookupError = LaunchError


def run_run(args: argparse.Namespace) -> int:
    """``dca run`` with parsed arguments."""
    out, err = sys.stdout, sys.stderr
    if getattr(args, "deploy", None):
        if args.monitor:
            err.write("--monitor is not available for distributed runs (--deploy) yet; run without it\n")
            return EXIT_BAD_INPUT
        from dcagen.dist.run import run_deployed

        return run_deployed(
            args.spec,
            args.deploy,
            args.controllers,
            root=args.root,
            until=args.until,
            trace=args.trace,
            quiet=args.quiet,
        )
    res = _load(args.spec, err)
    if res is None:
        return EXIT_BAD_INPUT
    model = res.model
    assert model is not None
    try:
        dep = deployment_of(model, args.root)
        mod = load_module(args.controllers)
        classes = controller_classes(mod, [c.name for c in dep.controller_types])
    except (ValueError, ControllerLookupError) as e:
        err.write(f"{e}\n")
        return EXIT_BAD_INPUT
    clock: Clock = SimClock() if args.clock == "sim" else WallClock(keep_alive=True)
    until = args.until if args.until is not None else (600.0 if args.clock == "sim" else None)
    sinks: list[Callable[[TraceEvent], None]] = []
    if not args.quiet:

        def live(ev: TraceEvent) -> None:
            out.write(format_event(ev) + "\n")
            out.flush()

        sinks.append(live)
    trace_file = open(args.trace, "w", encoding="utf-8") if args.trace else None
    try:
        if trace_file is not None:
            sinks.append(JsonlWriter(trace_file))
        monitor: LtsMonitor | None = None
        if args.monitor:
            from semantics.explore import explore

            lts = explore(model, dep.root, max_states=args.max_states)
            if not lts.complete:
                err.write(f"--monitor: the LTS has more than {args.max_states} states; raise --max-states\n")
                return EXIT_BAD_INPUT
            monitor = LtsMonitor(lts)
            sinks.insert(0, monitor)
        try:
            rt = Runtime(dep, classes, clock=clock, sinks=sinks)
        except DeploymentError as e:
            err.write(f"{e}\n")
            return EXIT_BAD_INPUT
        if monitor is not None:
            mon = monitor

            def halt(v: Violation) -> None:
                rt.halt(f"monitor: {v.event.label} is not allowed by the LTS")

            mon._on_violation = halt
        try:
            result = rt.run(until=until, shutdown=False)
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
        return EXIT_NOT_ENDED
    if monitor is not None and monitor.violation is not None:
        err.write(monitor.violation.report() + "\n")
        return EXIT_MONITOR
    if result.status is RunStatus.DONE:
        err.write(f"{dep.root}: done\n")
        return EXIT_OK
    if result.status in (RunStatus.FAILED, RunStatus.INIT_FAILED):
        why = f": {result.reason}" if result.reason else ""
        err.write(f"{dep.root}: {result.status.value}{why}\n")
        return EXIT_FAILED
    err.write(f"{dep.root}: did not end ({result.status.value}: {result.reason})\n")
    return EXIT_NOT_ENDED


def run_main(argv: Sequence[str] | None = None) -> int:
    """``dca run`` with ``argv``; returns the exit code."""
    parser = argparse.ArgumentParser(prog="dca run", description="run a DCA spec on the embedded runtime")
    add_run_arguments(parser)
    args = parser.parse_args(argv)
    return _guard(lambda: run_run(args))
