"""The door task (dm_control style: the task apart from the model and the loop).

The task owns the episode's set-up (a randomised scenario from ``sample_scene(seed)``),
its success metric (door opened to ``success_angle`` within ``time_limit`` of simulated
time, under ``force_limit``), its termination (success, time limit, or the supervisor
tree having ended by itself) and the faults it injects (:class:`Faults`). It reads
ground truth (the hinge angle): that is the judge, never the robot.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from examples.door.controllers import TUNING
from examples.door.world import World
from models.scene import SceneParams, build_scene, sample_scene

HERE = Path(__file__).resolve().parent
#: The corrected paper spec with its detector groups fixed (see the file's header).
RUNNABLE_SPEC = HERE / "door_opening_runnable.dca"
#: The runnable spec plus a force limit and abort on a lost handle.
SAFE_SPEC = HERE / "door_opening_safe.dca"
#: Failure paths that end safely: bounded retry, grasp/latch/jam monitors, a safe stop.
ROBUST_SPEC = HERE / "door_opening_robust.dca"

#: The door's hinge joint in the scene model (``models.scene``'s ``door/`` prefix).
HINGE_JOINT = "door/hinge"
#: The stuck door's limit (MuJoCo solref: time constant s, damping ratio): a binding leaf
#: that stops within ~0.1 s, not a rigid stop that the door hits at full speed.
STUCK_SOLREF = (0.1, 1.0)


@dataclass(frozen=True)
class Faults:
    """Faults the task injects beyond the scene's own (``SceneParams.jammed_latch``).

    Attributes:
        door_stuck_at: the door jams at this hinge angle (rad): the hinge's range ends
            there with a soft limit (``STUCK_SOLREF``), as a leaf that binds on the floor
            or the frame drags to a stop over a few degrees. ``None``: no jam.
        grasp_drops: how many times the gripper lets go of the lever (0: never): each
            time the fingers have held something for ``drop_after`` s, they are forced
            open, as a slipping or faulty gripper would.
        drop_after: seconds of holding before a drop.
    """

    door_stuck_at: float | None = None
    grasp_drops: int = 0
    drop_after: float = 0.5

    def __post_init__(self) -> None:
        if self.door_stuck_at is not None and not 0.0 < self.door_stuck_at < 1.9:
            raise ValueError(f"Faults.door_stuck_at must be in (0, 1.9) rad, got {self.door_stuck_at!r}")
        if self.grasp_drops < 0 or self.drop_after <= 0.0:
            raise ValueError("Faults: grasp_drops must be >= 0 and drop_after > 0")


class FaultInjector:
    """The mutable state of the injected faults during one episode (:meth:`step` after
    every physics step). It acts on the world's actuators, as the fault would."""

    #: Per-finger opening band that counts as holding something (m): closed further than
    #: the lower bound is empty, opened wider than the upper is not holding.
    HOLDING = (0.004, 0.03)

    def __init__(self, faults: Faults) -> None:
        self.faults = faults
        self.drops = 0
        self.held_since: float | None = None

    def step(self, world: World) -> None:
        f = self.faults
        if self.drops >= f.grasp_drops:
            return
        t = float(world.data.time)
        lo, hi = self.HOLDING
        if not lo < world.finger_opening() < hi:
            self.held_since = None
            return
        if self.held_since is None:
            self.held_since = t
        elif t - self.held_since >= f.drop_after:
            world.command_gripper(0.04)
            self.drops += 1
            self.held_since = None


@dataclass(frozen=True)
class DoorTask:
    """One episode's definition."""

    scene: SceneParams = field(default_factory=SceneParams)
    success_angle: float = float(np.deg2rad(70.0))
    time_limit: float = 60.0
    #: Peak wrist force (N) the task accepts: the spec's force limit
    #: (``Tuning.force_limit``, justified in examples/door/README.md "Limits").
    force_limit: float = TUNING.force_limit
    faults: Faults = field(default_factory=Faults)

    @staticmethod
    def from_seed(seed: int, *, jammed_latch: bool = False, family: str = "legacy") -> DoorTask:
        return DoorTask(sample_scene(seed, family=family, jammed_latch=jammed_latch))

    def build(self) -> mujoco.MjModel:
        model = build_scene(self.scene)
        stuck = self.faults.door_stuck_at
        if stuck is not None:
            j = model.joint(HINGE_JOINT).id
            model.jnt_limited[j] = 1
            model.jnt_range[j] = (float(model.jnt_range[j][0]), stuck)
            model.jnt_solref[j] = STUCK_SOLREF
        return model

    def injector(self) -> FaultInjector:
        return FaultInjector(self.faults)

    def succeeded(self, door_angle: float) -> bool:
        return door_angle >= self.success_angle


class Outcome(enum.Enum):
    """How an episode ended, as the benchmark counts it."""

    #: The door reached ``success_angle`` within ``time_limit``, the peak force under the limit.
    OPENED = "opened"
    #: The root ended by itself through the spec's failure path (✗), the robot at rest,
    #: the peak force under the limit.
    ENDED_SAFELY = "ended safely"
    #: Anything else: the force over the limit, the time limit reached without the door
    #: open or the task ended, the robot still moving at the end, an exception.
    UNSAFE = "unsafe"


#: The cause of a failure, from the instance that failed first (its path under the task
#: group); the benchmark's per-cause columns.
CAUSES: dict[str, str] = {
    "visualserv": "handle not found",
    "approach": "approach failed",
    "graspmon.monitor": "lost grasp",
    "presshandle": "press failed",
    "latchmon.monitor": "latch not released",
    "watch.jam": "door jammed",
    "watch.limit": "force limit",
    "tries": "retries used up",
    "deadline.budget": "time budget used up",
}
TASK_GROUP = "main.dooropensyst"


@dataclass(frozen=True)
class Verdict:
    """The task's judgement of one episode: the outcome and its cause."""

    outcome: Outcome
    #: "opened", one of :data:`CAUSES`' values, "force over the limit", "time limit",
    #: "robot not at rest", "exception", or the failing instance's own path.
    cause: str
    detail: str = ""


def cause_of(instance: str) -> str:
    """The cause named by the instance that failed (a path from the root)."""
    return CAUSES.get(instance.removeprefix(TASK_GROUP + "."), instance)


def judge(
    task: DoorTask,
    *,
    opened: bool,
    peak_force: float,
    root_failed: bool,
    at_rest: bool,
    first_failure: tuple[str, str] | None,
    error: str | None = None,
) -> Verdict:
    """Classify an episode (see :class:`Outcome`); ``first_failure``: (instance, reason)
    of the first controller that failed, if any."""
    if error is not None:
        return Verdict(Outcome.UNSAFE, "exception", error)
    if peak_force >= task.force_limit:
        cause = "force over the limit"
        detail = f"peak {peak_force:.1f} N >= {task.force_limit:.0f} N"
        if first_failure is not None:
            detail += f"; first failure: {cause_of(first_failure[0])}: {first_failure[1]}"
        return Verdict(Outcome.UNSAFE, cause, detail)
    if opened:
        return Verdict(Outcome.OPENED, "opened")
    if not root_failed:
        return Verdict(Outcome.UNSAFE, "time limit", "neither opened nor ended by the spec")
    cause = "root failed" if first_failure is None else cause_of(first_failure[0])
    detail = "" if first_failure is None else first_failure[1]
    if not at_rest:
        return Verdict(Outcome.UNSAFE, "robot not at rest", f"{cause}: {detail}")
    return Verdict(Outcome.ENDED_SAFELY, cause, detail)
