"""Benchmark: the door task on randomized scenarios, run from the spec with failure paths.

Every episode runs ``examples/door/door_opening_robust.dca`` (bounded retry of the
approach and grasp, grasp/latch/jam monitors, the force limit, a safe stop) on a scenario
of ``examples.door.scenarios`` (``models.scene.sample_scene(seed, family=...)``, the
sensor models on, seeded with the scenario). Each ends as one of three outcomes
(``examples.door.task.Outcome``): **opened** (the door at >= 70 deg within 60 s, peak
wrist force under the limit), **ended safely** (the root ended through the spec's failure
path, the robot at rest, the force under the limit) or **unsafe** (the force over the
limit, the time limit without an end, an exception). Printed as markdown:

1. the scenarios: opened / ended safely / unsafe, the per-cause counts of the failures,
   time to open and peak force (median, max), the real-time factor, the control-loop
   timing (per-tick controller time and the QP solve, median and p99);
2. with ``--compliance N``: N doors that jam mid-swing
   (``examples.door.scenarios.jammed_door_scenarios``: the standard door of each seed, stuck
   at 20-55 deg), with the compliant controller on and off: outcome, peak force and
   door angle per seed;
3. with ``--faults``: the injected faults (jammed latch, a door stuck at 0.5 rad — also
   with the compliant controller off, where it is what bounds the force —, a gripper that
   lets go of the lever once / always, the handle out of view): how each episode ended
   and the failure path it took.

    .venv/bin/python -m benchmarks.bench_door --scenarios 100 --compliance 10 --faults

Episodes run in ``--jobs`` processes (default: the machine's cores); each episode's
timings are its own (one core each), from the start of the spec's root to the episode's
end: the scene's build, the spec's load and the camera's opening (its OpenGL context,
``examples.door.world.World.open_camera``) are set-up, not timed.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from examples.door.scenarios import EpisodeSummary, Scenario, jammed_door_scenarios, run_scenario, scenarios
from examples.door.task import Faults, Outcome
from models.scene import sample_scene


def _run(sc: Scenario) -> EpisodeSummary:
    return run_scenario(sc)


def _run_fault(item: tuple[str, Scenario]) -> tuple[str, EpisodeSummary]:
    return item[0], run_scenario(item[1])


def _ms(xs: np.ndarray, q: float) -> str:
    return f"{np.percentile(xs, q) * 1e3:.3f}" if xs.size else "-"


def _med_max(xs: Sequence[float], fmt: str = "{:.1f}") -> str:
    if not xs:
        return "-"
    return f"{fmt.format(float(np.median(xs)))} / {fmt.format(max(xs))}"


def _path(r: EpisodeSummary) -> str:
    """The failure path the spec took: every failing controller, in order."""
    short = [inst.removeprefix("main.dooropensyst.") for _, inst, _ in r.failures]
    return " → ".join(short) if short else "-"


def scenario_table(rows: list[EpisodeSummary], title: str) -> None:
    n = len(rows)
    by = Counter(r.outcome for r in rows)
    print(f"## {title}\n")
    print("| metric | value |\n|---|---:|")
    for o in Outcome:
        print(f"| {o.value} | {by.get(o, 0)} / {n} |")
    failed = [r for r in rows if r.outcome is not Outcome.OPENED]
    safe = sum(1 for r in failed if r.outcome is Outcome.ENDED_SAFELY)
    print(f"| failures that ended safely | {safe} / {len(failed)} |")
    retried = sum(1 for r in rows if r.outcome is Outcome.OPENED and r.attempts > 1)
    print(f"| opened after a retry of the approach and grasp | {retried} |")
    opened = [r.time_to_open for r in rows if r.time_to_open is not None]
    print(f"| time to open, median / max (s) | {_med_max(opened, '{:.2f}')} |")
    print(f"| peak wrist force, median / max (N) | {_med_max([r.peak_force for r in rows])} |")
    sim, wall, cpu = (sum(getattr(r, k) for r in rows) for k in ("sim_time", "wall_time", "cpu_time"))
    print(
        f"| real-time factor, wall (sum simulated / sum wall, one core each) | {sim / wall:.2f} |"
        if wall
        else ""
    )
    print(f"| real-time factor, CPU (sum simulated / sum process CPU) | {sim / cpu:.2f} |" if cpu else "")
    ticks = np.concatenate([np.asarray(r.ticks) for r in rows]) if rows else np.zeros(0)
    qp = np.concatenate([np.asarray(r.qp) for r in rows]) if rows else np.zeros(0)
    print(f"| controller time per control tick, median / p99 (ms) | {_ms(ticks, 50)} / {_ms(ticks, 99)} |")
    print(f"| QP solve, median / p99 (ms) | {_ms(qp, 50)} / {_ms(qp, 99)} |")
    print(f"| QP failures | {sum(r.qp_failures for r in rows)} |")
    causes = Counter((r.outcome, r.verdict.cause) for r in failed)
    if causes:
        print("\n| failure cause | outcome | episodes | seeds |\n|---|---|---:|---|")
        for (o, cause), k in sorted(causes.items(), key=lambda x: (-x[1], x[0][1])):
            seeds = ", ".join(
                str(r.scenario.seed) for r in failed if (r.outcome, r.verdict.cause) == (o, cause)
            )
            print(f"| {cause} | {o.value} | {k} | {seeds} |")
        print("\n| seed | outcome | failure path (controllers that failed) | detail |\n|---:|---|---|---|")
        for r in failed:
            print(f"| {r.scenario.seed} | {r.outcome.value} | {_path(r)} | {r.verdict.detail} |")
    print()


def compliance_table(on: list[EpisodeSummary], off: list[EpisodeSummary]) -> None:
    print("## Compliance where it matters: a door that jams mid-swing (`jammed_door_scenarios`)\n")
    print(
        "| seed | jammed at (deg) | on: outcome | on: peak force (N) | on: door (deg) "
        "| off: outcome | off: peak force (N) | off: door (deg) |\n|---:|---:|---|---:|---:|---|---:|---:|"
    )
    for a, b in zip(on, off, strict=True):
        stuck = float(np.rad2deg(a.scenario.faults.door_stuck_at or 0.0))
        print(
            f"| {a.scenario.seed} | {stuck:.1f} | {a.outcome.value} | {a.peak_force:.1f} | {a.door_deg:.1f} "
            f"| {b.outcome.value} | {b.peak_force:.1f} | {b.door_deg:.1f} |"
        )

    def line(label: str, fn: Callable[[list[EpisodeSummary]], str]) -> None:
        print(f"| {label} | {fn(on)} | {fn(off)} |")

    print("\n| metric | compliance on | compliance off |\n|---|---:|---:|")
    line("opened", lambda rs: f"{sum(r.outcome is Outcome.OPENED for r in rs)} / {len(rs)}")
    line("ended safely", lambda rs: f"{sum(r.outcome is Outcome.ENDED_SAFELY for r in rs)} / {len(rs)}")
    line("unsafe", lambda rs: f"{sum(r.outcome is Outcome.UNSAFE for r in rs)} / {len(rs)}")
    line("peak wrist force, median / max (N)", lambda rs: _med_max([r.peak_force for r in rs]))
    print()


def fault_table(rows: list[tuple[str, EpisodeSummary]]) -> None:
    print("## Injected faults: each ends through the spec's failure path\n")
    print("| fault | outcome | cause | ended at (s) | peak force (N) | failure path | root |")
    print("|---|---|---|---:|---:|---|---|")
    for label, r in rows:
        print(
            f"| {label} | {r.outcome.value} | {r.verdict.cause} | {r.sim_time:.2f} | {r.peak_force:.1f} "
            f"| {_path(r)} | {r.ended_by} |"
        )
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=100, help="scenarios of --family (seeds 0..N-1)")
    ap.add_argument("--family", default="standard", help="sample_scene family (models.scene.FAMILIES)")
    ap.add_argument("--first", type=int, default=0, help="first seed")
    ap.add_argument("--compliance", type=int, default=0, metavar="N",
                    help="also run N doors that jam mid-swing, compliant controller on and off")  # fmt: skip
    ap.add_argument("--faults", action="store_true", help="also run the injected faults")
    ap.add_argument("--sensors", choices=("on", "off"), default="on", help="sensor models (default on)")
    ap.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="parallel episodes (default: cores)"
    )
    args = ap.parse_args()
    if args.scenarios < 0 or args.compliance < 0 or args.jobs < 1:
        ap.error("--scenarios and --compliance must be >= 0, --jobs >= 1")
    runs = scenarios(args.scenarios, family=args.family, first=args.first, sensors=args.sensors == "on")
    comp_on = jammed_door_scenarios(args.compliance, sensors=args.sensors == "on")
    comp_off = [replace(sc, compliance=False) for sc in comp_on]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as ex:
        rows = list(ex.map(_run, runs))
        on = list(ex.map(_run, comp_on))
        off = list(ex.map(_run, comp_off))
        faults = list(ex.map(_run_fault, FAULT_SCENARIOS)) if args.faults else []
    total = time.perf_counter() - t0
    if rows:
        last = args.first + args.scenarios - 1
        scenario_table(
            rows,
            f"Door opening, {args.scenarios} randomized scenarios "
            f"(sample_scene({args.first}..{last}, family={args.family!r}), sensor models {args.sensors})",
        )
    if on:
        compliance_table(on, off)
    if faults:
        fault_table(faults)
    print(
        f"load average at the end (1 min, {os.cpu_count()} cores): {os.getloadavg()[0]:.1f}; "
        f"wall time of the whole benchmark ({args.jobs} jobs): {total:.1f} s"
    )


#: ``--faults``: the legacy scene of seed 0 with each fault (the handle out of view: the
#: door moved 1.2 m sideways, so the camera never sees the handle).
_SCENE = sample_scene(0)
FAULT_SCENARIOS: tuple[tuple[str, Scenario], ...] = (
    ("jammed latch", Scenario(0, "legacy", scene_override=replace(_SCENE, jammed_latch=True))),
    ("door stuck at 0.5 rad", Scenario(0, "legacy", faults=Faults(door_stuck_at=0.5))),
    (
        "door stuck at 0.5 rad, compliance off",
        Scenario(0, "legacy", compliance=False, faults=Faults(door_stuck_at=0.5)),
    ),
    ("gripper lets go once", Scenario(0, "legacy", faults=Faults(grasp_drops=1))),
    ("gripper always lets go", Scenario(0, "legacy", faults=Faults(grasp_drops=99))),
    ("handle out of view", Scenario(0, "legacy", scene_override=replace(_SCENE, door_dy=1.2))),
)


if __name__ == "__main__":
    main()
