"""The door-opening scene: world + robot + door, randomisable.

``build_scene(params)`` loads the three MJCF documents (``models/mjcf``; a door whose
geometry differs from the nominal one -- width, backset, lever length, standoff,
hinge side, hinge tilt -- is written by :func:`models.mjcf_gen.door_xml` for it),
applies the scenario's other parameters with ``mujoco.MjSpec`` (pose of the door
frame, handle height, hinge friction, closer stiffness, the jammed-latch fault) and
compiles one ``mujoco.MjModel``. Every robot name is prefixed ``robot/`` and every
door name ``door/`` (see :mod:`models.robot` for named accessors, so controllers
never spell these strings).

World frame: the robot's base starts at the origin facing +x; the door frame's
origin (floor, doorway centre, robot-side wall face) is nominally at
``NOMINAL_DOOR_POSE`` and opens towards the robot. Whatever the door's width and hinge
side, the door is placed so that its handle's spindle sits where the nominal door's
does (plus the scenario's offsets): the robot starts facing the handle.

Scenario families (:data:`FAMILIES`, drawn by :func:`sample_scene`):

``legacy``
    the ranges before issue 15 (:data:`RANDOM_RANGES`): nominal geometry, right hand.
``standard``
    issue 15's distribution: the door 1.0-2.5 m ahead, handle 0.85-1.15 m high, closer
    up to twice the legacy stiffness, hinge friction up to 5 N m, either hinge side, and
    the lever and door geometry drawn from the ranges of common residential and
    commercial hardware (sources in :data:`STANDARD_RANGES`).
``compliance``
    ``standard`` plus a hinge axis leaning 1.5-3 degrees from vertical (the door model
    assumes a vertical axis, so the grasp point leaves the modelled arc: the family where
    the compliant controller is what keeps the force bounded).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from models.mjcf_gen import MJCF_DIR, door_xml
from models.params import DEG, DOOR, DoorParams

__all__ = [
    "COMPLIANCE_RANGES",
    "DOOR_PREFIX",
    "FAMILIES",
    "NOMINAL_DOOR_POSE",
    "RANDOM_RANGES",
    "ROBOT_PREFIX",
    "STANDARD_RANGES",
    "SceneParams",
    "build_scene",
    "build_scene_spec",
    "required_pull_force",
    "sample_scene",
]

#: Name prefix of every robot element in the scene model.
ROBOT_PREFIX = "robot/"
#: Name prefix of every door element in the scene model.
DOOR_PREFIX = "door/"

#: Door frame origin in the world (x, y in metres, yaw in radians) before the offsets:
#: 1.5 m ahead of the robot, shifted so that the handle is in front of it (for the
#: nominal door; other widths and the left hand keep its spindle at the same place).
NOMINAL_DOOR_POSE: tuple[float, float, float] = (1.5, -0.30, 0.0)

#: Ranges of the ``legacy`` family, drawn uniformly (field name -> (low, high)).
RANDOM_RANGES: dict[str, tuple[float, float]] = {
    "door_dx": (-0.15, 0.15),
    "door_dy": (-0.15, 0.15),
    "door_yaw": (-10.0 * DEG, 10.0 * DEG),
    "handle_height": (0.95, 1.10),
    "hinge_friction": (0.3, 2.0),
    "closer_stiffness": (4.0, 12.0),
}

#: Ranges of the ``standard`` family (issue 15), drawn uniformly; ``hinge_side`` is a
#: fair coin. Sources:
#:  * door distance (base centre to the wall face) 1.0-2.5 m: ``door_dx`` from the
#:    nominal 1.5 m; the issue's range;
#:  * ``handle_height`` 0.85-1.15 m: ADA 2010 s. 404.2.7 / 308 (operable parts 34-48 in,
#:    0.86-1.22 m), EN 17210 / DIN 18040 (0.80-1.05 m), DIN 18101 (1.05 m nominal);
#:  * ``closer_stiffness`` 4-24 N m/rad: twice the legacy maximum; preloaded by 0.6 rad
#:    that is 2.4-14.4 N m when shut, EN 1154 sizes 1-3 (closing moment >= 9, 13, 18 N m);
#:  * ``hinge_friction`` 0.3-5 N m: worn or painted-over hinges (the issue's range);
#:  * ``door_width`` 0.80-1.00 m clear opening: EN 14351-1 / DIN 18101 leaf widths
#:    (760-1010 mm), ADA's 32 in (0.81 m) minimum clear width;
#:  * ``handle_backset`` 0.055-0.070 m: EN 12209 / DIN 18251 mortice locks (55, 60, 65
#:    mm backsets), ANSI A156.13 70 mm (2 3/4 in);
#:  * ``handle_length`` 0.11-0.15 m: EN 1906 lever handles of residential and commercial
#:    ranges (typically 110-150 mm spindle to tip);
#:  * ``handle_standoff`` 0.05-0.07 m (door face to lever axis): EN 1906 / BS 8300's
#:    >= 40 mm (45 mm recommended) hand clearance behind a lever of 18-22 mm diameter.
STANDARD_RANGES: dict[str, tuple[float, float]] = {
    "door_dx": (-0.50, 1.00),
    "door_dy": (-0.15, 0.15),
    "door_yaw": (-10.0 * DEG, 10.0 * DEG),
    "handle_height": (0.85, 1.15),
    "hinge_friction": (0.3, 5.0),
    "closer_stiffness": (4.0, 24.0),
    "door_width": (0.80, 1.00),
    "handle_backset": (0.055, 0.070),
    "handle_length": (0.11, 0.15),
    "handle_standoff": (0.05, 0.07),
}

#: The ``compliance`` family adds a hinge axis leaning this far from vertical (rad,
#: drawn uniformly; towards the robot, so the free edge rises as the door opens: a hinge
#: mounted out of plumb, or a frame that has settled).
COMPLIANCE_RANGES: dict[str, tuple[float, float]] = {"hinge_tilt": (1.5 * DEG, 3.0 * DEG)}

#: Family name -> the ranges it draws (``hinge_side`` is drawn where ``door_width`` is).
FAMILIES: dict[str, dict[str, tuple[float, float]]] = {
    "legacy": RANDOM_RANGES,
    "standard": STANDARD_RANGES,
    "compliance": {**STANDARD_RANGES, **COMPLIANCE_RANGES},
}

# Limits a scenario must respect to be buildable at all (wider than the families'
# ranges so tests and experiments can go beyond the randomised scenarios).
_HARD_LIMITS: dict[str, tuple[float, float]] = {
    "door_dx": (-1.0, 3.0),
    "door_dy": (-1.5, 1.5),
    "door_yaw": (-math.pi / 4, math.pi / 4),
    "handle_height": (0.6, 1.4),
    "hinge_friction": (0.0, 50.0),
    "closer_stiffness": (0.0, 200.0),
    "door_width": (0.70, 1.20),
    "handle_backset": (0.04, 0.10),
    "handle_length": (0.08, 0.20),
    "handle_standoff": (0.035, 0.10),
    "hinge_tilt": (-10.0 * DEG, 10.0 * DEG),
}
_SIDES = ("right", "left")
#: Door-frame y of the nominal door's spindle (the place every door's spindle is put).
_NOMINAL_SPINDLE_Y = DOOR.handle_spindle_y - DOOR.opening_width / 2.0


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
        door_width: clear width of the doorway (m); the leaf is 6 mm narrower.
        handle_backset: leaf's free edge to the handle spindle (m).
        handle_length: spindle axis to lever tip (m).
        handle_standoff: door face to the lever's axis (m).
        hinge_side: "right" (hinge on the robot's right) or "left" (mirrored door).
        hinge_tilt: hinge axis leaning from vertical towards the robot (rad).
        jammed_latch: fault: the latch bolt cannot retract, so the door stays shut
            whatever the handle does (the handle still turns).

    Raises:
        ValueError: a field is not a finite number or is outside its buildable range, or
            ``hinge_side`` is not "right"/"left"; the message names the field.
    """

    door_dx: float = 0.0
    door_dy: float = 0.0
    door_yaw: float = 0.0
    handle_height: float = DOOR.handle_height
    hinge_friction: float = DOOR.hinge_friction
    closer_stiffness: float = DOOR.closer_stiffness
    door_width: float = DOOR.opening_width
    handle_backset: float = DOOR.handle_backset
    handle_length: float = DOOR.handle_length
    handle_standoff: float = DOOR.handle_standoff
    hinge_side: str = "right"
    hinge_tilt: float = 0.0
    jammed_latch: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "jammed_latch":
                if not isinstance(value, bool):
                    raise ValueError(f"SceneParams.jammed_latch must be a bool, got {value!r}")
                continue
            if f.name == "hinge_side":
                if value not in _SIDES:
                    raise ValueError(f'SceneParams.hinge_side must be "right" or "left", got {value!r}')
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"SceneParams.{f.name} must be a finite number, got {value!r}")
            lo, hi = _HARD_LIMITS[f.name]
            if not lo <= value <= hi:
                raise ValueError(
                    f"SceneParams.{f.name} = {value!r} is outside the buildable range [{lo}, {hi}]"
                )

    @staticmethod
    def sample(seed: int, *, family: str = "legacy", jammed_latch: bool = False) -> SceneParams:
        """:func:`sample_scene`."""
        return sample_scene(seed, family=family, jammed_latch=jammed_latch)

    @property
    def door(self) -> DoorParams:
        """The door's geometry and physics as :class:`~models.params.DoorParams`."""
        return dataclasses.replace(
            DOOR,
            opening_width=self.door_width,
            handle_backset=self.handle_backset,
            handle_length=self.handle_length,
            handle_standoff=self.handle_standoff,
            handle_height=self.handle_height,
            hinge_friction=self.hinge_friction,
            closer_stiffness=self.closer_stiffness,
        )

    @property
    def spindle_to_hinge(self) -> float:
        """Distance from the handle spindle to the hinge axis along the door (m)."""
        return self.door.handle_spindle_y

    @property
    def door_distance(self) -> float:
        """Distance from the robot's base centre to the wall face, along world x (m)."""
        return NOMINAL_DOOR_POSE[0] + self.door_dx

    @property
    def door_pose(self) -> tuple[float, float, float]:
        """World pose (x, y, yaw) of the door frame origin (the spindle kept ahead of the robot)."""
        x0, y0, yaw0 = NOMINAL_DOOR_POSE
        s = 1.0 if self.hinge_side == "right" else -1.0
        spindle_y = s * (self.door.handle_spindle_y - self.door_width / 2.0)
        return (x0 + self.door_dx, y0 + _NOMINAL_SPINDLE_Y - spindle_y + self.door_dy, yaw0 + self.door_yaw)

    @property
    def nominal_geometry(self) -> bool:
        """True when the committed ``door.xml`` describes this door (only the MjSpec edits differ)."""
        d = DOOR
        return (
            self.door_width == d.opening_width
            and self.handle_backset == d.handle_backset
            and self.handle_length == d.handle_length
            and self.handle_standoff == d.handle_standoff
            and self.hinge_side == "right"
            and self.hinge_tilt == 0.0
        )


def sample_scene(seed: int, *, family: str = "legacy", jammed_latch: bool = False) -> SceneParams:
    """Draw a scenario of ``family`` (:data:`FAMILIES`) uniformly; the same seed gives the same scenario.

    Faults are never drawn: pass ``jammed_latch=True`` to inject one. The ``legacy``
    family draws exactly what this function drew before the other families existed.

    Raises:
        ValueError: a negative or non-integer seed, or an unknown family.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"sample_scene: seed must be a non-negative integer, got {seed!r}")
    if family not in FAMILIES:
        raise ValueError(f"sample_scene: unknown family {family!r}; one of {', '.join(FAMILIES)}")
    rng = np.random.default_rng(int(seed))
    draws: dict[str, object] = {
        name: float(rng.uniform(lo, hi)) for name, (lo, hi) in FAMILIES[family].items()
    }
    if family != "legacy":
        draws["hinge_side"] = _SIDES[int(rng.integers(2))]
    return SceneParams(jammed_latch=jammed_latch, **draws)  # type: ignore[arg-type]


def required_pull_force(params: SceneParams, angle: float, rate: float = 0.4) -> float:
    """Force (N) at the grasp point that holds the door turning at ``rate`` rad/s at ``angle`` rad.

    Quasi-static: the closer's torque (preloaded), the hinge's dry friction and its
    hydraulic damping at ``rate``, over the grasp radius (the lever grasped at its
    middle, where the controllers aim). The pull is tangential, so this is the
    smallest force that opens the door; what the robot measures adds the tool's own
    dynamics and any radial error of the door model.
    """
    d = params.door
    torque = (
        params.closer_stiffness * (angle + d.closer_preload_angle)
        + params.hinge_friction
        + d.hinge_damping * rate
    )
    radius = math.hypot(params.spindle_to_hinge - 0.5 * params.handle_length, params.handle_standoff)
    return torque / radius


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
    door = (
        _load("door.xml")
        if p.nominal_geometry
        else mujoco.MjSpec.from_string(door_xml(p.door, hinge_side=p.hinge_side, hinge_tilt=p.hinge_tilt))
    )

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
