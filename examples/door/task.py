"""The door task (dm_control style: the task apart from the model and the loop).

The task owns the episode's set-up (a randomised scenario from ``sample_scene(seed)``),
its success metric (door opened to ``success_angle`` within ``time_limit`` of simulated
time), and its termination (success, time limit, or the supervisor tree having ended by
itself). It reads ground truth (the hinge angle): that is the judge, never the robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from models.scene import SceneParams, build_scene, sample_scene

HERE = Path(__file__).resolve().parent
#: The corrected paper spec with its detector groups fixed (see the file's header).
RUNNABLE_SPEC = HERE / "door_opening_runnable.dca"
#: The runnable spec plus a force limit and abort on a lost handle.
SAFE_SPEC = HERE / "door_opening_safe.dca"


@dataclass(frozen=True)
class DoorTask:
    """One episode's definition."""

    scene: SceneParams = field(default_factory=SceneParams)
    success_angle: float = float(np.deg2rad(70.0))
    time_limit: float = 60.0
    #: Peak wrist force (N) the task accepts. Why 60 N: the door needs 15-30 N at the
    #: handle (models/README), so 60 N is twice the worst normal pull, yet far below what
    #: would damage a door fitting or strain the PUMA's wrist (its joints 4-6 give ~20 N m,
    #: about 100 N at the tool). It is also the spec's force limit (door_opening_safe.dca).
    force_limit: float = 60.0

    @staticmethod
    def from_seed(seed: int, *, jammed_latch: bool = False) -> DoorTask:
        return DoorTask(sample_scene(seed, jammed_latch=jammed_latch))

    def build(self) -> mujoco.MjModel:
        return build_scene(self.scene)

    def succeeded(self, door_angle: float) -> bool:
        return door_angle >= self.success_angle
