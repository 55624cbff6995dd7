"""Benchmark: the door task on all 20 randomised scenarios, run from the spec.

Prints markdown tables: per scenario (success, door angle, time to open, peak wrist
force, real-time factor), the summary, and the timing of the control loop: per-tick
controller time (all ``calc()`` calls due at one control tick, median and p99), the
redundancy-resolution QP solve (median, p99), and the real-time factor (simulated
seconds per wall second; physics 1 kHz, control 500 Hz).

    .venv/bin/python benchmarks/bench_door.py [--seeds 20] [--jobs 2]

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


def one(seed: int, jammed: bool = False) -> Row:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from examples.door.loop import DoorLoop
    from examples.door.task import RUNNABLE_SPEC, SAFE_SPEC, DoorTask

    task = DoorTask.from_seed(seed, jammed_latch=jammed)
    r = DoorLoop(task, SAFE_SPEC if jammed else RUNNABLE_SPEC).run()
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
    )


def _ms(xs: np.ndarray, q: float) -> str:
    return f"{np.percentile(xs, q) * 1e3:.3f}" if xs.size else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--faults", type=int, default=3, help="jammed-latch scenarios (safe spec) to run too")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as ex:
        rows = list(ex.map(one, range(args.seeds)))
        faults = list(ex.map(one, range(args.faults), [True] * args.faults))
    total = time.perf_counter() - t0
    print(f"## Door opening, {args.seeds} randomised scenarios (sample_scene(0..{args.seeds - 1}))\n")
    print(
        "| seed | success | door angle (deg) | time to open (s) | peak wrist force (N) "
        "| RTF wall | RTF CPU | ended by |"
    )
    print("|---:|:---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        tto = f"{r.time_to_open:.2f}" if r.time_to_open is not None else "-"
        print(
            f"| {r.seed} | {'yes' if r.success else 'NO'} | {r.door_deg:.1f} | {tto} | {r.peak_force:.1f} | "
            f"{r.sim_time / r.wall_time:.2f} | {r.sim_time / r.cpu_time:.2f} | {r.ended_by} |"
        )
    ok = [r for r in rows if r.success]
    ttos = np.array([r.time_to_open for r in ok if r.time_to_open is not None])
    peaks = np.array([r.peak_force for r in rows])
    print("\n| metric | value |\n|---|---:|")
    print(
        f"| success (door >= 70 deg within 60 s, peak force < 60 N) | "
        f"{sum(1 for r in ok if r.peak_force < 60.0)} / {len(rows)} |"
    )
    if ttos.size:
        print(f"| time to open, median / max (s) | {np.median(ttos):.2f} / {ttos.max():.2f} |")
    print(f"| peak wrist force, median / max (N) | {np.median(peaks):.1f} / {peaks.max():.1f} |")
    sim = sum(r.sim_time for r in rows)
    wall = sum(r.wall_time for r in rows)
    cpu = sum(r.cpu_time for r in rows)
    print(
        f"| real-time factor, wall (sum simulated / sum wall, each episode on one core) | {sim / wall:.2f} |"
    )
    print(f"| real-time factor, CPU (sum simulated / sum process CPU time) | {sim / cpu:.2f} |")
    print(f"| load average during the run (1 min, {os.cpu_count()} cores) | {os.getloadavg()[0]:.1f} |")
    print(f"| wall time of the whole benchmark ({args.jobs} jobs) | {total:.1f} s |")
    ticks = np.concatenate([np.asarray(r.ticks) for r in rows]) if rows else np.zeros(0)
    qp = np.concatenate([np.asarray(r.qp) for r in rows]) if rows else np.zeros(0)
    print("\n| timing (ms) | median | p99 | samples |\n|---|---:|---:|---:|")
    print(
        "| controller time per control tick (every calc due at that tick) "
        f"| {_ms(ticks, 50)} | {_ms(ticks, 99)} | {ticks.size} |"
    )
    print(
        "| QP solve (redundancy resolution, daqp, one fused CasADi call) "
        f"| {_ms(qp, 50)} | {_ms(qp, 99)} | {qp.size} |"
    )
    print(f"\nQP failures: {sum(r.qp_failures for r in rows)}")
    if faults:
        print("\n## Jammed latch (door_opening_safe.dca): ends through the force-limit preemption\n")
        print("| seed | door angle (deg) | ended at (s) | peak wrist force (N) | ended by |")
        print("|---:|---:|---:|---:|---|")
        for r in faults:
            print(f"| {r.seed} | {r.door_deg:.1f} | {r.sim_time:.2f} | {r.peak_force:.1f} | {r.ended_by} |")


if __name__ == "__main__":
    main()
