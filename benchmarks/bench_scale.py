"""Time to verdict (all checks) and peak memory as specs grow: the compositional engine, the
flat engine and SPIN in the same run (a script, not a test).

    .venv/bin/python -m benchmarks.bench_scale [--max-states 1000000] [--flat-tidy 8]
        [--flat-fleet 2] [--flat-robots 8] [--spin-timeout 600] [--spin-memory 8192] [--no-spin] [--quick]

Specs, generated here:

* **tidy-up** N: ``timeout # (find1 : place1 , … , findN : placeN)``
  (``benchmarks.bench_explore``), N = 2…12, 100, 1,000;
* **fleet** K: ``robot1 , … , robotK``, each the safe door-opening system
  (``examples/door/door_opening_safe.dca``), K = 1, 2, 5, 10, 100;
* **robots** K×N: ``robot1 , … , robotK``, each running tidy-up's branches
  ``find1 : place1 , … , findN : placeN`` with an arm of its own (nested: the engine
  follows each robot down to its branches), K×N = 2×2 … 100×100 (10,000 branches);
* **one arm** K×N: the same robots sharing one arm (every two placing actions conflict:
  50 million pairs at 100×100, counted rather than listed);
* **sequence** N: ``init ; (find1 : place1 , … , findN : placeN) ; cleanup`` (a ``;`` at
  the root, decided part by part), N = 2, 4, 8, 100, 1,000;
* **watchdog** N: ``init ; (timeout # (find1 : place1 , … , findN : placeN)) ; cleanup``
  (a ``#`` as a part of the root's ``;``: a watchdog around a concurrent phase),
  N = 2, 4, 8, 100, 1,000.

* **watchdogs** K×N: the robots, each with a watchdog of its own around its branches,
  ``timeout # (find1 : place1 , … , findN : placeN)`` (a ``#`` inside a nest group: the
  engine opens the robots up where one robot alone is too large), K×N = 2×2 … 10×100;
* **phases** K×N: the robots, each running its branches as the middle phase of
  ``init ; (find1 : place1 , … , findN : placeN) ; cleanup`` (a ``;`` inside a nest group:
  opened up phase by phase where one robot alone is too large), K×N = 2×2 … 10×100.

``--only tidy-up,watchdog`` runs those families alone.

Each of our runs is a fresh interpreter (``--one``): *s* is load + all checks, *MiB* that
run's peak resident memory (``ru_maxrss``). ``--engine compositional`` runs every size;
the flat engine runs up to ``--flat-tidy`` / ``--flat-fleet`` (beyond, its product does not
fit), and *same* compares every verdict ``(check, status, subject)`` of the two engines
where the flat one finishes. **SPIN**: the Promela export, ``spin -a`` + ``gcc -O2``
(*compile*, counted apart), then ``pan`` (*verify*: a full search, every invalid end
state counted; its *states* and its verdict, ``deadlock`` when it found an invalid end
state); a family stops running SPIN after its first run that does not finish within
``--spin-timeout`` or ``--spin-memory``.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.bench_explore import tidy_up_spec

ROOT = Path(__file__).resolve().parents[1]
DOOR = ROOT / "examples" / "door"


def fleet_spec(k: int) -> str:
    """The safe door system's declarations with a ``main`` that runs ``k`` robots."""
    text = (DOOR / "door_opening_safe.dca").read_text(encoding="utf-8")
    head = text[: text.index("process main()")]
    insts = " ".join(f'robot{i} instof DoorOpenSystem("c1", "c2", "c3");' for i in range(1, k + 1))
    term = " , ".join(f"robot{i}" for i in range(1, k + 1))
    return (
        head
        + f"process main() {{\n instantiated_processes {{ {insts} }}\n"
        + f" internal_event_actions {{ {term} }}\n}}\n"
    )


def robots_spec(k: int, n: int, one_arm: bool = False, watchdog: bool = False, phases: bool = False) -> str:
    """``k`` robots, each running the ``n`` branches ``find_i : place_i`` of tidy-up with an
    arm of its own (robot j's placing actions use ``armj``: they conflict within a robot),
    or with ``one_arm`` one arm shared by all (every two placing actions conflict); with
    ``watchdog`` each robot runs ``timeout # (branches)``, with ``phases``
    ``init ; (branches) ; cleanup``."""
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place(); " for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    if watchdog:
        insts += "timeout instof Find(); "
        branches = f"timeout # ({branches})"
    decls = "controller Find() { terminates; may fail; }\n"
    if phases:
        insts += "init instof Step(); cleanup instof Step(); "
        branches = f"init ; ({branches}) ; cleanup"
        decls += "controller Step() { terminates; }\n"
    for j in range(1, k + 1):
        mine = insts.replace("Place()", f"Place{j}()")
        decls += (
            f"controller Place{j}() {{ terminates; uses arm{'' if one_arm else j}; }}\n"
            f"process Robot{j}() {{\n instantiated_processes {{ {mine} }}\n"
            f" internal_event_actions {{ {branches} }}\n}}\n"
        )
    robots = " ".join(f"robot{j} instof Robot{j}();" for j in range(1, k + 1))
    team = " , ".join(f"robot{j}" for j in range(1, k + 1))
    return decls + (
        f"process main() {{\n instantiated_processes {{ {robots} }}\n"
        f" internal_event_actions {{ {team} }}\n}}\n"
    )


def sequence_spec(n: int) -> str:
    """``init ; (find1 : place1 , … , findN : placeN) ; cleanup`` (a `;` at the root)."""
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place();" for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    return (
        "controller Find() { terminates; may fail; }\ncontroller Place() { terminates; uses arm; }\n"
        "controller Step() { terminates; }\n"
        "process main() {\n instantiated_processes { init instof Step(); cleanup instof Step();"
        f" {insts} }}\n"
        f" internal_event_actions {{ init ; ({branches}) ; cleanup }}\n}}\n"
    )


def watchdog_spec(n: int) -> str:
    """``init ; (timeout # (find1 : place1 , … , findN : placeN)) ; cleanup``."""
    return (
        sequence_spec(n)
        .replace("init ; (", "init ; (timeout # (")
        .replace(") ; cleanup", ")) ; cleanup")
        .replace("cleanup instof Step();", "cleanup instof Step(); timeout instof Step();")
    )


def one(path: str, engine: str, max_states: int) -> dict[str, object]:
    """Check one spec file in this interpreter; the figures as a JSON-able dict."""
    from dcacli.spec import load_spec
    from dcaverify.verify import Engine, run_checks

    t0 = time.perf_counter()
    res = load_spec(path)
    assert res.model is not None, [d.message for d in res.diagnostics]
    rep = run_checks(res.model, engine=Engine(engine), max_states=max_states)
    dt = time.perf_counter() - t0
    verdicts = sorted({(r.check.value, r.status.value, r.subject) for r in rep.all_results})
    info = rep.engines[res.model.roots[0]]
    return {
        "seconds": round(dt, 2),
        "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024,
        "complete": rep.complete,
        "verdicts": verdicts,
        "decided_by": sorted(set(info.decided_by.values())),
        "states": sum(int(s.get("states", 0)) for s in rep.lts_sizes.values()),
        "failed": sorted({r.check.value for r in rep.all_results if r.failed}),
    }


def run(path: Path, engine: str, max_states: int, timeout: float) -> dict[str, object] | None:
    cmd = [sys.executable, "-m", "benchmarks.bench_scale", "--one", str(path), engine, str(max_states)]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT, check=True)
    except (subprocess.TimeoutExpired, subprocess.CalledProcessError):
        return None
    got: dict[str, object] = json.loads(out.stdout.splitlines()[-1])
    return got


def spin_row(path: Path, timeout: float, memory_mb: int, workdir: Path) -> tuple[str, bool]:
    """SPIN's cells (states, compile s, verify s, MiB, verdict) and whether it finished."""
    from dcacli.spec import load_spec
    from dcaverify.promela import export
    from dcaverify.spin import SpinError, run_spin

    res = load_spec(str(path))
    assert res.model is not None
    try:
        got = run_spin(
            export(res.model).text,
            workdir=workdir,
            max_errors=0,
            timeout_s=timeout,
            memory_mb=memory_mb,
            optimize=True,
            want_trail=False,
        )
    except SpinError as e:
        why = [line for line in str(e).splitlines() if line.strip()]
        return f"error: {' '.join(why)[-120:]} | | | | ", False
    lim = "" if got.complete else f" (limit: {got.stopped})"
    verdict = "deadlock" if got.invalid_end_state else "no deadlock"
    return (
        f"{got.states_stored:,}{lim} | {got.compile_s:.1f} | {got.verify_s:.1f} | "
        f"{got.memory_mb:,.0f} | {verdict}",
        got.complete,
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--one", nargs=3, metavar=("SPEC", "ENGINE", "MAX_STATES"), help=argparse.SUPPRESS)
    ap.add_argument("--max-states", type=int, default=1_000_000)
    ap.add_argument("--flat-tidy", type=int, default=8, help="run the flat engine up to tidy-up N")
    ap.add_argument("--flat-fleet", type=int, default=2, help="run the flat engine up to fleet K")
    ap.add_argument("--flat-robots", type=int, default=8, help="run the flat engine up to robots K*N")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per run of ours")
    ap.add_argument("--spin-timeout", type=float, default=600.0, help="seconds per SPIN run")
    ap.add_argument("--spin-memory", type=int, default=8192, help="pan's memory bound in MB")
    ap.add_argument("--no-spin", action="store_true")
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--only", default="", help="comma-separated families to run (default: all)")
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one[0], args.one[1], int(args.one[2]))))
        return 0
    sizes = [2, 3, 4, 6, 8] if args.quick else [*range(2, 13), 100, 1000]
    fleet = [1, 2, 5] if args.quick else [1, 2, 5, 10, 100]
    cases = [("tidy-up", n, tidy_up_spec(n), n <= args.flat_tidy) for n in sizes]
    cases += [("fleet", k, fleet_spec(k), k <= args.flat_fleet) for k in fleet]
    grid = (
        [(2, 2), (2, 4), (5, 5)] if args.quick else [(2, 2), (2, 4), (3, 4), (10, 10), (10, 100), (100, 100)]
    )
    seq = [2, 4, 8] if args.quick else [2, 4, 8, 100, 1000]
    cases += [("sequence", n, sequence_spec(n), n <= args.flat_tidy) for n in seq]
    cases += [("watchdog", n, watchdog_spec(n), n <= args.flat_tidy) for n in seq]
    cases += [("robots", f"{k}x{n}", robots_spec(k, n), k * n <= args.flat_robots) for k, n in grid]
    cases += [("one arm", f"{k}x{n}", robots_spec(k, n, True), k * n <= args.flat_robots) for k, n in grid]
    dogs = [(2, 2), (2, 4)] if args.quick else [(2, 2), (2, 4), (3, 4), (2, 20), (10, 10), (10, 100)]
    for k, n in dogs:
        cases.append(("watchdogs", f"{k}x{n}", robots_spec(k, n, watchdog=True), k * n <= args.flat_robots))
    for k, n in dogs:
        cases.append(("phases", f"{k}x{n}", robots_spec(k, n, phases=True), k * n <= args.flat_robots))
    if args.only:
        wanted = set(args.only.split(","))
        cases = [c for c in cases if c[0] in wanted]
    print(
        "| spec | n | compositional s | MiB | decided by | failed checks | flat s | MiB | flat states "
        "| same | SPIN states | SPIN compile s | SPIN verify s | SPIN MiB | SPIN verdict |"
    )
    print("|---|---:|---:|---:|---|---|---:|---:|---:|---|---:|---:|---:|---:|---|")
    spin_on = {
        name: not args.no_spin
        for name in ("tidy-up", "fleet", "sequence", "watchdog", "robots", "one arm", "watchdogs", "phases")
    }
    with tempfile.TemporaryDirectory() as tmp:
        for f in DOOR.glob("*.dca"):
            shutil.copy(f, tmp)
        work = Path(tmp) / "spin"
        work.mkdir()
        for name, n, text, with_flat in cases:
            size = n if isinstance(n, str) else f"{n:,}"
            path = Path(tmp) / f"{name.replace(' ', '_')}_{n}.dca"
            path.write_text(text, encoding="utf-8")
            comp = run(path, "compositional", args.max_states, args.timeout)
            flat = run(path, "flat", args.max_states, args.timeout) if with_flat else None
            same = (
                ""
                if comp is None or flat is None or not flat["complete"]
                else ("yes" if comp["verdicts"] == flat["verdicts"] else "NO")
            )
            c = (
                ("limit", "", "", "")
                if comp is None
                else (
                    comp["seconds"],
                    comp["rss_mib"],
                    "+".join(map(str, comp["decided_by"])),  # type: ignore[call-overload]
                    ", ".join(map(str, comp["failed"])),  # type: ignore[call-overload]
                )
            )
            fl = (
                ("—", "", "")
                if flat is None
                else (
                    flat["seconds"],
                    flat["rss_mib"],
                    f"{flat['states']:,}" + ("" if flat["complete"] else " (limit)"),
                )
            )
            spin = "not run | | | |"
            if spin_on[name]:
                spin, done = spin_row(path, args.spin_timeout, args.spin_memory, work)
                spin_on[name] = done
            print(
                f"| {name} | {size} | {c[0]} | {c[1]} | {c[2]} | {c[3]} | {fl[0]} | {fl[1]} | {fl[2]} "
                f"| {same} | {spin} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
