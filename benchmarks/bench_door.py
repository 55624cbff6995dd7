"""Benchmark: the door task on all 20 randomised scenarios, run from the spec.

Each scenario runs twice: with ideal sensors and with the sensor models on
(``models.sensors.SensorSuite.realistic(seed)``: F/T noise and bias drift, camera noise,
exposure and lighting, laser noise, odometry from wheel motion with slip and drift, one
control tick of latency). Prints markdown tables: per scenario (success, door angle,
time to open, peak wrist force, real-time factor, for each sensor setting), the summary,
and the timing of the control loop: per-tick controller time (all ``calc()`` calls due
at one control tick, median and p99), the redundancy-resolution QP solve (median, p99),
and the real-time factor (simulated seconds per wall second; physics 1 kHz, control 500
Hz).

    .venv/bin/python benchmarks/bench_door.py [--seeds 20] [--jobs 2] [--sensors both|on|off]

Episodes run in ``--jobs`` processes; each episode's timings are its own (one core each).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Row:
    seed: int
    success: bool
    door_deg: float
    time_to_open: float | None
    peak_force: float
    sim_time: float
    wall_time: float
    cpu_time: float
    ticks: tuple[float, ...]
    qp: tuple[float, ...]
    qp_failures: int
    ended_by: str
    sensors: bool


def one(seed: int, jammed: bool = False, sensors: bool = False) -> Row:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from examples.door.loop import DoorLoop
    from examples.door.task import RUNNABLE_SPEC, SAFE_SPEC, DoorTask
    from models.sensors import SensorSuite

    task = DoorTask.from_seed(seed, jammed_latch=jammed)
    suite = SensorSuite.realistic(seed) if sensors else None
    r = DoorLoop(task, SAFE_SPEC if jammed else RUNNABLE_SPEC, sensors=suite).run()
    return Row(
        seed,
        r.success,
        float(np.rad2deg(r.max_door_angle)),
        r.time_to_open,
        r.peak_force,
        r.sim_time,
        r.wall_time,
        r.cpu_time,
        tuple(r.tick_times),
        tuple(r.qp_times),
        r.qp_failures,
        r.ended_by,
        sensors,
    )


def _ms(xs: np.ndarray, q: float) -> str:
    return f"{np.percentile(xs, q) * 1e3:.3f}" if xs.size else "-"


def _ok(r: Row) -> bool:
    return r.success and r.peak_force < 60.0


def _cells(r: Row) -> str:
    tto = f"{r.time_to_open:.2f}" if r.time_to_open is not None else "-"
    rtf = r.sim_time / r.cpu_time
    return f"{'yes' if _ok(r) else 'NO'} | {r.door_deg:.1f} | {tto} | {r.peak_force:.1f} | {rtf:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--faults", type=int, default=3, help="jammed-latch scenarios (safe spec) to run too")
    ap.add_argument("--sensors", choices=("both", "on", "off"), default="both")
    args = ap.parse_args()
    settings = {"both": (False, True), "on": (True,), "off": (False,)}[args.sensors]
    seeds = [s for _ in settings for s in range(args.seeds)]
    flags = [f for f in settings for _ in range(args.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as ex:
        runs = list(ex.map(one, seeds, [False] * len(seeds), flags))
        faults = list(ex.map(one, range(args.faults), [True] * args.faults))
    total = time.perf_counter() - t0
    by = {(r.seed, r.sensors): r for r in runs}
    print(f"## Door opening, {args.seeds} randomised scenarios (sample_scene(0..{args.seeds - 1}))\n")
    cols = ("success", "door angle (deg)", "time to open (s)", "peak wrist force (N)", "RTF CPU")
    names = {False: "ideal sensors", True: "sensor models on"}
    print("| seed | " + " | ".join(f"{c} ({names[f]})" for f in settings for c in cols) + " |")
    print("|---:|" + "|".join([":---:|---:|---:|---:|---:"] * len(settings)) + "|")
    for seed in range(args.seeds):
        print(f"| {seed} | " + " | ".join(_cells(by[(seed, f)]) for f in settings) + " |")
    print("\n| metric | " + " | ".join(names[f] for f in settings) + " |\n|---|" + "---:|" * len(settings))

    def line(label: str, fn: object) -> None:
        assert callable(fn)
        print(f"| {label} | " + " | ".join(fn([r for r in runs if r.sensors == f]) for f in settings) + " |")

    line(
        "success (door >= 70 deg within 60 s, peak force < 60 N)",
        lambda rs: f"{sum(map(_ok, rs))} / {len(rs)}",
    )
    line(
        "time to open, median / max (s)",
        lambda rs: (lambda t: f"{np.median(t):.2f} / {t.max():.2f}" if t.size else "-")(
            np.array([r.time_to_open for r in rs if r.success and r.time_to_open is not None])
        ),
    )
    line(
        "peak wrist force, median / max (N)",
        lambda rs: f"{np.median([r.peak_force for r in rs]):.1f} / {max(r.peak_force for r in rs):.1f}",
    )
    line(
        "real-time factor, wall (sum simulated / sum wall, each episode on one core)",
        lambda rs: f"{sum(r.sim_time for r in rs) / sum(r.wall_time for r in rs):.2f}",
    )
    line(
        "real-time factor, CPU (sum simulated / sum process CPU time)",
        lambda rs: f"{sum(r.sim_time for r in rs) / sum(r.cpu_time for r in rs):.2f}",
    )
    failed = [r for r in runs if not _ok(r)]
    for r in failed:
        print(f"\nfailed: seed {r.seed}, {names[r.sensors]}: {r.ended_by}, peak {r.peak_force:.1f} N")
    print(f"\nload average during the run (1 min, {os.cpu_count()} cores): {os.getloadavg()[0]:.1f}; "
          f"wall time of the whole benchmark ({args.jobs} jobs): {total:.1f} s")  # fmt: skip
    ticks = np.concatenate([np.asarray(r.ticks) for r in runs]) if runs else np.zeros(0)
    qp = np.concatenate([np.asarray(r.qp) for r in runs]) if runs else np.zeros(0)
    print("\n| timing (ms) | median | p99 | samples |\n|---|---:|---:|---:|")
    print(
        "| controller time per control tick (every calc due at that tick) "
        f"| {_ms(ticks, 50)} | {_ms(ticks, 99)} | {ticks.size} |"
    )
    print(
        "| QP solve (redundancy resolution, daqp, one fused CasADi call) "
        f"| {_ms(qp, 50)} | {_ms(qp, 99)} | {qp.size} |"
    )
    print(f"\nQP failures: {sum(r.qp_failures for r in runs)}")
    if faults:
        print("\n## Jammed latch (door_opening_safe.dca): ends through the force-limit preemption\n")
        print("| seed | door angle (deg) | ended at (s) | peak wrist force (N) | ended by |")
        print("|---:|---:|---:|---:|---|")
        for r in faults:
            print(f"| {r.seed} | {r.door_deg:.1f} | {r.sim_time:.2f} | {r.peak_force:.1f} | {r.ended_by} |")


if __name__ == "__main__":
    main()
