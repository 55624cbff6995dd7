"""Time to verdict of the verifier, side by side with SPIN on the Promela export (a script, not a test).

    .venv/bin/python -m benchmarks.bench_verify [--min-n 2] [--max-n 12] [--max-states 1000000]
                                                [--spin-timeout 300] [--spin-memory 8192] [--no-spin]
                                                [--engine auto|native|python]

Specs: the door-opening system (``examples/door_opening.dca``) and the tidy-up task of
the paper with N objects, ``timeout # (find1 : place1, ..., findN : placeN)`` (``find_i``
may fail, ``place_i`` and ``timeout`` terminate), generated here.

**Ours**: :func:`semantics.explore.explore` (breadth-first, all reachable configurations;
*engine* says which of its engines ran: ``native``, the C engine of ``semantics/native/``,
or ``python``, its pure-Python fallback; ``--engine`` chooses, as ``DCA_EXPLORER`` does)
then the deadlock and non-termination checks, each spec in a fresh interpreter; *time to
verdict* is their sum, *states/s* is LTS states (chain states included) per second of
exploration, *stable/s* stable configurations per second of exploration (the figure that
compares with SPIN's stored states per second: *÷ SPIN* is their ratio, same run), and
*B/stable* the growth of resident memory during exploration per stable configuration. **SPIN**: the export of
:func:`dcaverify.promela.export`, ``spin -a`` + ``gcc -O2`` (*compile*, counted apart), then
``pan`` (*verify*: a full search, ``-c0``, every invalid end state counted). SPIN stores
one state per stable configuration (plus the initial one and one per deadlock), so its
states are compared with our *stable* configurations: the ``=`` column says whether
``stored == 1 + stable + deadlocks``.

Both sides run under limits so that N = 12 cannot run away: ``--max-states`` for ours,
``--spin-timeout`` and ``--spin-memory`` for pan; a run that hits one says ``limit``,
and the larger N are then skipped for that side.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from benchmarks.bench_explore import model_of, rss_bytes, spec_model, tidy_up_spec
from dcaverify.checks.deadlock import check_deadlock, deadlock_states
from dcaverify.checks.nontermination import check_nontermination
from dcaverify.promela import export
from dcaverify.spin import SpinError, SpinResult, run_spin, spin_version
from dcaverify.verdict import Status
from semantics.explore import ENGINE_VARIABLE, engine_for, explore
from semantics.model import Model
from semantics.terms import build_layout

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Ours:
    states: int
    transitions: int
    stable: int
    deadlocks: int
    explore_s: float
    checks_s: float
    complete: bool
    verdict: str
    rss: int = 0
    engine: str = "python"


def run_ours(model: Model, max_states: int) -> Ours:
    engine = engine_for(build_layout(model, model.roots[0]))
    before = rss_bytes()
    t0 = time.perf_counter()
    lts = explore(model, max_states=max_states)
    t1 = time.perf_counter()
    rss = rss_bytes() - before
    dl = check_deadlock(model, lts)
    nt = check_nontermination(model, lts)
    t2 = time.perf_counter()
    dead = len(deadlock_states(model, lts))
    fails = [r.check.value for r in dl + nt if r.status is Status.FAIL]
    warns = [r.check.value for r in dl + nt if r.status is Status.WARN]
    verdict = ("fail: " + ", ".join(sorted(set(fails)))) if fails else ("warn" if warns else "pass")
    return Ours(
        states=lts.n_states,
        transitions=len(lts.transitions),
        stable=sum(1 for s in lts.states if s.stable),
        deadlocks=dead,
        explore_s=t1 - t0,
        checks_s=t2 - t1,
        complete=lts.complete,
        verdict=verdict,
        rss=rss,
        engine=engine,
    )


def ours_in_child(spec: str, max_states: int, engine: str = "auto") -> Ours:
    """:func:`run_ours` on ``spec`` (see :func:`benchmarks.bench_explore.spec_model`) in a fresh
    interpreter, so that its memory figure is its own, with ``DCA_EXPLORER=engine``."""
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.bench_verify", "--child", spec, str(max_states)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, ENGINE_VARIABLE: engine},
    )
    return Ours(**json.loads(out.stdout.strip().splitlines()[-1]))


def run_theirs(model: Model, timeout_s: float, memory_mb: int, workdir: Path) -> SpinResult:
    text = export(model).text
    return run_spin(
        text,
        workdir=workdir,
        max_errors=0,
        timeout_s=timeout_s,
        memory_mb=memory_mb,
        optimize=True,
        want_trail=False,
    )


def _f(x: float) -> str:
    return f"{x:.3f}" if x < 10 else f"{x:.1f}"


def row(name: str, ours: Ours | str, spin: SpinResult | str) -> str:
    if isinstance(ours, Ours):
        total = ours.explore_s + ours.checks_s
        lim = "" if ours.complete else " (limit)"
        o = (
            f"{ours.states:,}{lim} | {ours.stable:,} | {_f(ours.explore_s)} | {_f(ours.checks_s)} | "
            f"{_f(total)} | {ours.states / max(ours.explore_s, 1e-9):,.0f} | "
            f"{ours.stable / max(ours.explore_s, 1e-9):,.0f} | {ours.rss / max(ours.stable, 1):,.0f} | "
            f"{ours.verdict} | {ours.engine}"
        )
    else:
        o = " | ".join([ours] + [""] * 9)
    if isinstance(spin, SpinResult):
        lim = "" if spin.complete else f" (limit: {spin.stopped})"
        s = (
            f"{spin.states_stored:,}{lim} | {_f(spin.compile_s)} | {_f(spin.verify_s)} | "
            f"{spin.states_stored / max(spin.verify_s, 1e-9):,.0f} | "
            f"{'deadlock' if spin.invalid_end_state else 'no deadlock'}"
        )
        if isinstance(ours, Ours) and ours.complete and spin.complete:
            agree = spin.states_stored == 1 + ours.stable + ours.deadlocks
            s += f" | {'yes' if agree else 'NO'}"
        else:
            s += " | –"
        if isinstance(ours, Ours) and spin.states_stored and spin.verify_s > 0:
            ratio = (ours.stable / max(ours.explore_s, 1e-9)) / (spin.states_stored / spin.verify_s)
            s += f" | {ratio:.2f}"
        else:
            s += " | –"
    else:
        s = " | ".join([spin] + [""] * 6)
    return f"| {name} | {o} | {s} |"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--min-n", type=int, default=2)
    ap.add_argument("--max-n", type=int, default=12)
    ap.add_argument("--max-states", type=int, default=1_000_000, help="state limit of our explorer")
    ap.add_argument("--spin-timeout", type=float, default=300.0, help="seconds per SPIN run (all phases)")
    ap.add_argument("--spin-memory", type=int, default=8192, help="pan's memory bound in MB")
    ap.add_argument("--no-spin", action="store_true", help="only our verifier")
    ap.add_argument("--workdir", default=None, help="where SPIN compiles (default: a temporary directory)")
    ap.add_argument(
        "--engine",
        choices=("auto", "native", "python"),
        default="auto",
        help="our explorer's engine (DCA_EXPLORER): auto takes the native one where it is built",
    )
    ap.add_argument("--child", nargs=2, metavar=("SPEC", "MAX_STATES"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(dataclasses.asdict(run_ours(spec_model(args.child[0]), int(args.child[1])))))
        return

    use_spin = not args.no_spin
    version = "not run"
    if use_spin:
        try:
            version = spin_version()
        except SpinError as e:
            print(f"SPIN skipped: {e}")
            use_spin = False
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    print(
        f"Machine: {os.cpu_count()} cores (`nproc`), {cpu}; "
        f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC; "
        f"Python {platform.python_version()}; {version}.\n"
    )
    print(
        "| spec | our states | stable | explore s | checks s | time to verdict s | states/s | stable/s "
        "| B/stable | our verdict | engine | SPIN states | SPIN compile s | SPIN verify s | SPIN states/s "
        "| SPIN verdict | = | ÷ SPIN |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|---:|---:|---:|---:|---|---|---:|")

    with tempfile.TemporaryDirectory(prefix="dca-bench-spin-") as tmp:
        workdir = Path(args.workdir or tmp)
        ours_on, spin_on = True, use_spin
        cases: list[tuple[str, str, Model]] = []
        doors = [
            ("door opening (paper's terms)", ROOT / "examples" / "door_opening.dca"),
            ("door opening (runnable)", ROOT / "examples" / "door" / "door_opening_runnable.dca"),
            ("door opening (safe)", ROOT / "examples" / "door" / "door_opening_safe.dca"),
        ]
        cases += [(name, f"file:{path}", model_of(None, path)) for name, path in doors if path.exists()]
        sizes = range(args.min_n, args.max_n + 1)
        cases += [(f"tidy-up N={n}", f"tidy:{n}", model_of(tidy_up_spec(n))) for n in sizes]
        for name, spec, model in cases:
            ours: Ours | str = "skipped (limit)"
            if ours_on:
                ours = ours_in_child(spec, args.max_states, args.engine)
                if not ours.complete and name.startswith("tidy"):
                    ours_on = False
            spin: SpinResult | str = "skipped (limit)" if use_spin else "not run"
            if spin_on:
                try:
                    spin = run_theirs(model, args.spin_timeout, args.spin_memory, workdir)
                    if not spin.complete and name.startswith("tidy"):
                        spin_on = False
                except SpinError as e:
                    spin = f"error: {str(e).splitlines()[0]}"
                    spin_on = False
            print(row(name, ours, spin), flush=True)
    print(
        "\nOur states include the states inside reaction chains; SPIN stores one state per stable "
        "configuration (its atomic reaction is one transition). `=`: SPIN's stored states equal "
        "1 + our stable configurations + our deadlocked states. `÷ SPIN`: our stable configurations "
        "per second over SPIN's stored states per second."
    )


if __name__ == "__main__":
    main()
