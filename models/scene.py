"""The door-opening scene: world + robot + door, randomisable.

``build_scene(params)`` loads the three committed MJCF files (``models/mjcf``),
applies the scenario's parameters to the door with ``mujoco.MjSpec`` (pose of the
door frame, handle height, hinge friction, closer stiffness, the jammed-latch
fault) and compiles one ``mujoco.MjModel``. Every robot name is prefixed
``robot/`` and every door name ``door/`` (see :mod:`models.robot` for named
accessors, so controllers never spell these strings).

World frame: the robot's base starts at the origin facing +x; the door frame's
origin (floor, doorway centre, robot-side wall face) is nominally at
``NOMINAL_DOOR_POSE`` and opens towards the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from models.mjcf_gen import MJCF_DIR
from models.params import DEG, DOOR

__all__ = [
    "DOOR_PREFIX",
    "NOMINAL_DOOR_POSE",
    "RANDOM_RANGES",
    "ROBOT_PREFIX",
    "SceneParams",
    "build_scene",
    "build_scene_spec",
    "sample_scene",
]

#: Name prefix of every robot element in the scene model.
ROBOT_PREFIX = "robot/"
#: Name prefix of every door element in the scene model.
DOOR_PREFIX = "door/"

#: Door frame origin in the world (x, y in metres, yaw in radians) before the offsets:
#: 1.5 m ahead of the robot, shifted so that the handle is in front of it.
NOMINAL_DOOR_POSE: tuple[float, float, float] = (1.5, -0.30, 0.0)

#: Ranges ``sample_scene`` draws from, uniformly (field name -> (low, high)).
RANDOM_RANGES: dict[str, tuple[float, float]] = {
    "door_dx": (-0.15, 0.15),
    "door_dy": (-0.15, 0.15),
    "door_yaw": (-10.0 * DEG, 10.0 * DEG),
    "handle_height": (0.95, 1.10),
    "hinge_friction": (0.3, 2.0),
    "closer_stiffness": (4.0, 12.0),
}

# Limits a scenario must respect to be buildable at all (wider than RANDOM_RANGES so
# tests and experiments can go beyond the randomised scenarios).
_HARD_LIMITS: dict[str, tuple[float, float]] = {
    "door_dx": (-1.0, 3.0),
    "door_dy": (-1.5, 1.5),
    "door_yaw": (-math.pi / 4, math.pi / 4),
    "handle_height": (0.6, 1.4),
    "hinge_friction": (0.0, 50.0),
    "closer_stiffness": (0.0, 200.0),
}


@dataclass(frozen=True)
class SceneParams:
    """One scenario of the door-opening task.

    Attributes:
        door_dx: offset of the door frame along world x from ``NOMINAL_DOOR_POSE`` (m).
        door_dy: offset along world y (m).
        door_yaw: rotation of the door frame about the vertical through its origin (rad).
        handle_height: height of the handle spindle above the floor (m).
        hinge_friction: dry friction of the door hinge (N m, MuJoCo ``frictionloss``).
        closer_stiffness: closer spring rate (N m/rad); the spring is preloaded shut.
        jammed_latch: fault: the latch bolt cannot retract, so the door stays shut
            whatever the handle does (the handle still turns).

    Raises:
        ValueError: a field is not a finite number or is outside its buildable range;
            the message names the field and the range.
    """

    door_dx: float = 0.0
    door_dy: float = 0.0
    door_yaw: float = 0.0
    handle_height: float = DOOR.handle_height
    hinge_friction: float = DOOR.hinge_friction
    closer_stiffness: float = DOOR.closer_stiffness
    jammed_latch: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "jammed_latch":
                if not isinstance(value, bool):
                    raise ValueError(f"SceneParams.jammed_latch must be a bool, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"SceneParams.{f.name} must be a finite number, got {value!r}")
            lo, hi = _HARD_LIMITS[f.name]
            if not lo <= value <= hi:
                raise ValueError(
                    f"SceneParams.{f.name} = {value!r} is outside the buildable range [{lo}, {hi}]"
                )

    @property
    def door_pose(self) -> tuple[float, float, float]:
        """World pose (x, y, yaw) of the door frame origin."""
        x0, y0, yaw0 = NOMINAL_DOOR_POSE
        return (x0 + self.door_dx, y0 + self.door_dy, yaw0 + self.door_yaw)


def sample_scene(seed: int, *, jammed_latch: bool = False) -> SceneParams:
    """Draw a scenario uniformly from ``RANDOM_RANGES``; the same seed gives the same scenario.

    Faults are never drawn: pass ``jammed_latch=True`` to inject one.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"sample_scene: seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    draws = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in RANDOM_RANGES.items()}
    return SceneParams(jammed_latch=jammed_latch, **draws)


def _load(name: str) -> mujoco.MjSpec:
    path = MJCF_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: regenerate it with `python -m models.mjcf_gen`")
    return mujoco.MjSpec.from_file(str(path))


def build_scene_spec(params: SceneParams | None = None) -> mujoco.MjSpec:
    """The uncompiled scene for ``params`` (default: the nominal scenario).

    Use this to add things (markers, extra cameras) before compiling; otherwise
    call :func:`build_scene`.
    """
    p = SceneParams() if params is None else params
    world = _load("world.xml")
    robot = _load("robot.xml")
    door = _load("door.xml")

    hinge = door.joint("hinge")
    hinge.frictionloss = p.hinge_friction
    # MuJoCo 4 stores stiffness as polynomial coefficients (linear, quadratic, cubic);
    # MuJoCo 3 as one number.
    if np.ndim(hinge.stiffness) == 0:
        hinge.stiffness = p.closer_stiffness
    else:
        hinge.stiffness = [p.closer_stiffness, 0.0, 0.0]
    # The lockset (handle, latch) and the strike move together with the handle height.
    for body_name in ("lockset", "strike"):
        body = door.body(body_name)
        body.pos = [body.pos[0], body.pos[1], p.handle_height]
    # Jammed latch: the handle no longer drives the bolt (follower limit off) and the
    # bolt is pinned out (latch_jam); the handle itself still turns.
    door.tendon("latch_follower").limited = (
        mujoco.mjtLimited.mjLIMITED_FALSE if p.jammed_latch else mujoco.mjtLimited.mjLIMITED_TRUE
    )
    door.equality("latch_jam").active = p.jammed_latch

    robot_frame = world.worldbody.add_frame(pos=[0.0, 0.0, 0.0])
    world.attach(robot, prefix=ROBOT_PREFIX, frame=robot_frame)
    x, y, yaw = p.door_pose
    door_frame = world.worldbody.add_frame(
        pos=[x, y, 0.0], quat=[math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]
    )
    world.attach(door, prefix=DOOR_PREFIX, frame=door_frame)
    return world


def build_scene(params: SceneParams | None = None) -> mujoco.MjModel:
    """Compile the scene for ``params`` (default: the nominal scenario).

    The model runs at 1 kHz (``opt.timestep = 0.001``) with the implicit-in-velocity
    integrator. Its robot starts at qpos = 0 (arm stretched); call
    :func:`models.robot.reset_home` for the home pose.
    """
    return build_scene_spec(params).compile()
