"""The randomized door scenarios: what the benchmark's 100 episodes are, and one episode's summary.

A :class:`Scenario` is a seed and a family of :func:`models.scene.sample_scene`
(``"standard"``: issue 15's distribution — door at 1.0-2.5 m, either hinge side, the
handle's length, standoff and height, the closer and the friction randomised;
``"compliance"``: the same with the hinge axis tilted from vertical; ``"legacy"``: the
older, narrower ranges). The same seed gives the same door, and the sensor models are
seeded with it too.

:func:`jammed_door_scenarios` is where the compliant controller is what keeps the force
bounded: the standard door of each seed, jammed mid-swing at an angle drawn from
:data:`JAM_RANGE` (a leaf that binds on the floor or the frame). The pull meets the stop
at speed; with the force-saturated admittance it stalls under the force limit and the
jam detector ends the task through the spec's safe stop, while the rigid pull (the
compliant controller off) drives the force to several times the limit.

:func:`run_scenario` runs one from the spec (``door_opening_robust.dca`` by default) and
returns an :class:`EpisodeSummary`: small, picklable, what the benchmark tabulates (the
full :class:`~examples.door.loop.EpisodeResult` holds the trace and the recordings). An
exception in the episode is caught and becomes an ``unsafe`` summary, never a crash of
the benchmark.
"""

from __future__ import annotations

import os
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from examples.door.task import ROBUST_SPEC, DoorTask, Faults, Outcome, Verdict, judge
from models.scene import FAMILIES, SceneParams, sample_scene
from models.sensors import SensorSuite


@dataclass(frozen=True)
class Scenario:
    """One randomized episode's set-up."""

    seed: int
    family: str = "standard"
    sensors: bool = True  #: the sensor models on (seeded with ``seed``) or ideal sensors
    compliance: bool = True  #: the compliant controller on, or replaced by one that yields nothing
    faults: Faults = field(default_factory=Faults)
    #: A fixed scene instead of the sampled one (a fault in the scene, an experiment).
    scene_override: SceneParams | None = None

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"Scenario.family must be one of {sorted(FAMILIES)}, got {self.family!r}")

    @property
    def scene(self) -> SceneParams:
        if self.scene_override is not None:
            return self.scene_override
        return sample_scene(self.seed, family=self.family)

    def task(self) -> DoorTask:
        return DoorTask(self.scene, faults=self.faults)


def scenarios(n: int, *, family: str = "standard", first: int = 0, sensors: bool = True) -> list[Scenario]:
    """``n`` scenarios of ``family``, seeds ``first .. first + n - 1``."""
    if n < 0 or first < 0:
        raise ValueError(f"scenarios: n and first must be >= 0, got n={n}, first={first}")
    return [Scenario(s, family, sensors) for s in range(first, first + n)]


#: Hinge angles (rad) a jammed door stops at: from 20 deg (well into the pull, the press
#: long over) to 55 deg (short of the 70 deg success angle).
JAM_RANGE = (float(np.deg2rad(20.0)), float(np.deg2rad(55.0)))


def jam_angle(seed: int) -> float:
    """The angle (rad) the door of ``seed`` jams at in :func:`jammed_door_scenarios`
    (its own random stream, so the door itself is the standard family's of ``seed``)."""
    lo, hi = JAM_RANGE
    return float(np.random.default_rng([seed, 0x4A414D]).uniform(lo, hi))


def jammed_door_scenarios(
    n: int, *, first: int = 0, sensors: bool = True, compliance: bool = True
) -> list[Scenario]:
    """``n`` standard doors (seeds ``first ..``), each jammed at :func:`jam_angle` of its seed."""
    if n < 0 or first < 0:
        raise ValueError(f"jammed_door_scenarios: n and first must be >= 0, got n={n}, first={first}")
    return [
        Scenario(s, "standard", sensors, compliance, Faults(door_stuck_at=jam_angle(s)))
        for s in range(first, first + n)
    ]


@dataclass(frozen=True)
class EpisodeSummary:
    """What the benchmark needs of one episode."""

    scenario: Scenario
    verdict: Verdict
    door_deg: float  #: the largest door angle reached
    time_to_open: float | None
    peak_force: float  #: N, true wrist force
    sim_time: float
    wall_time: float
    cpu_time: float
    ended_by: str
    failures: tuple[tuple[float, str, str], ...]  #: (time, instance, reason) of every controller failure
    attempts: int  #: approach-and-grasp attempts started (the spec's bounded retry)
    ticks: tuple[float, ...] = ()  #: wall s per control tick
    qp: tuple[float, ...] = ()  #: QP solve times (s)
    qp_failures: int = 0

    @property
    def outcome(self) -> Outcome:
        return self.verdict.outcome


def run_scenario(sc: Scenario, spec: Path | str = ROBUST_SPEC) -> EpisodeSummary:
    """Run ``sc`` from ``spec`` (see the module docs)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from examples.door.loop import DoorLoop  # the loop pulls in MuJoCo rendering; only when run

    task = sc.task()
    suite = SensorSuite.realistic(sc.seed) if sc.sensors else None
    try:
        r = DoorLoop(task, spec, sensors=suite, compliance=sc.compliance).run()
    except Exception as exc:  # an episode that crashes is an unsafe one, with its reason
        where = traceback.extract_tb(exc.__traceback__)[-1]
        error = f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})"
        verdict = judge(
            task,
            opened=False,
            peak_force=0.0,
            root_failed=False,
            at_rest=False,
            first_failure=None,
            error=error,
        )
        return EpisodeSummary(sc, verdict, 0.0, None, 0.0, 0.0, 0.0, 0.0, f"exception: {error}", (), 0)
    assert r.verdict is not None
    attempts = sum(1 for e in r.trace if e.label == "done(main.dooropensyst.tries)")
    return EpisodeSummary(
        sc,
        r.verdict,
        float(np.rad2deg(r.max_door_angle)),
        r.time_to_open,
        r.peak_force,
        r.sim_time,
        r.wall_time,
        r.cpu_time,
        r.ended_by,
        tuple(r.failures),
        attempts,
        tuple(r.tick_times),
        tuple(r.qp_times),
        r.qp_failures,
    )
