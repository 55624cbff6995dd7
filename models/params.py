"""The numbers behind the robot and door models: the single source of truth.

Both the MJCF files (written by :mod:`models.mjcf_gen`) and the Pinocchio model
(:mod:`models.kinematics`) are built from the constants in this module, so the two
models cannot drift apart. All quantities are SI: metres, radians, kilograms,
seconds, newtons, newton-metres.

Sources
-------
PUMA 560 (standard Denavit-Hartenberg, Paul's sign convention):
  * kinematics, masses, centres of mass, link inertias (about the COM, in the DH
    link frame), motor inertias ``Jm``, gear ratios ``G`` and motor viscous
    friction ``B``: P. Corke and B. Armstrong-Hélouvry, "A search for consensus
    among model parameters reported for the PUMA 560 robot", ICRA 1994, as
    tabulated in Corke's Robotics Toolbox (``Puma560.py`` / ``mdl_puma560.m``),
    which in turn rests on B. Armstrong, O. Khatib, J. Burdick, "The explicit
    dynamic model and inertial parameters of the PUMA 560 arm", ICRA 1986;
  * joint limits: the Unimation ranges of Corke's MATLAB toolbox (``mdl_puma560.m``:
    q1 ±160°, q2 -45..225°, q3 -225..45°, q4 -110..170°, q5 ±100°, q6 ±266°); they
    admit the elbow-up, wrist-forward poses a mobile manipulator works in;
  * maximum joint torques: Armstrong, Khatib & Burdick 1986, Table 7;
  * joint velocity limits: derived, motor velocity limits (Corke 1996, 120, 163,
    129, 406, 366, 440 rad/s at the motor) divided by the gear ratios.

Deviations from the published values (each needed by a physics engine, each small):
  * link 1 has no published mass (Armstrong found none: link 1 turns about its own
    axis on a fixed pedestal, so its mass never enters the fixed-base dynamics).
    MuJoCo rejects massless moving bodies, so link 1 gets 1 g on the joint-1 axis.
    Its published inertia is 0.35 kg m² about the joint-1 axis only (Ixx = Izz = 0),
    which violates the triangle inequality of a rigid body; the two transverse
    moments are set to 0.175 (a flat disc), the axial moment is kept.
  * link 3's published inertia (0.066, 0.086, 0.0125) violates the triangle
    inequality (0.066 + 0.0125 < 0.086); Izz3 is raised to 0.020, the smallest value
    that makes it physical.
  * armature (reflected motor inertia) is ``Jm * G**2`` at the link side and the
    joint damping is ``B * G**2``; Coulomb friction is left out because the joint
    velocity servos of a real PUMA controller overcome it (and modelling it would
    make every velocity command lag by ``friction / kv``).

XR4000-like base (Nomadic Technologies XR4000, holonomic, about 150 kg): a box
0.62 m x 0.62 m x 0.66 m. The base has no suspension model; it moves on three
world-frame joints (x, y slides and a yaw hinge), the way a holonomic base with a
velocity interface behaves. Base velocity limits are those of the XR4000 data sheet
order of magnitude (about 1 m/s); we use conservative values.

Door: a standard interior door (EN 14351 sizes): 0.90 m opening, 2.05 m high, a
25 kg, 40 mm leaf, a lever handle 0.95 - 1.10 m above the floor (DIN 18101 / ADA
ranges), and a light linear closer: 4 - 12 N m/rad preloaded by 0.6 rad, so 2.4 - 7.2
N m when shut (below an EN 1154 size 1 closer) and a 15 - 30 N pull at the handle to
hold the door at 70 degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "ARM",
    "BASE",
    "CAMERAS",
    "DISTRACTORS",
    "DOOR",
    "FT_SENSOR",
    "GRIPPER",
    "HOME_ARM_Q",
    "HOME_GRIPPER_OPENING",
    "LASER",
    "PHYSICS_TIMESTEP",
    "ArmLink",
    "BaseParams",
    "CameraParams",
    "Distractor",
    "DoorParams",
    "FTSensorParams",
    "GripperParams",
    "LaserParams",
]

DEG = math.pi / 180.0

#: Physics step of every model in this package, seconds (1 kHz).
PHYSICS_TIMESTEP = 0.001


@dataclass(frozen=True)
class ArmLink:
    """One PUMA 560 link, standard DH: ``T(i-1 -> i) = Rz(q) Tz(d) Tx(a) Rx(alpha)``.

    ``com`` and ``inertia`` (Ixx, Iyy, Izz about the COM, products zero) are given in
    DH frame ``i``. ``armature`` and ``damping`` are link-side values. ``kv`` is the
    gain of the joint velocity servo, N m s/rad: torque = kv (q̇_cmd - q̇), clipped to
    ``torque_limit``.
    """

    name: str
    a: float
    alpha: float
    d: float
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    armature: float
    damping: float
    qlim: tuple[float, float]
    torque_limit: float
    velocity_limit: float
    kv: float


def _link(
    name: str,
    a: float,
    alpha: float,
    d: float,
    mass: float,
    com: tuple[float, float, float],
    inertia: tuple[float, float, float],
    jm: float,
    gear: float,
    b_motor: float,
    qlim_deg: tuple[float, float],
    torque_limit: float,
    motor_speed_limit: float,
    kv: float,
) -> ArmLink:
    g2 = gear * gear
    return ArmLink(
        name=name,
        a=a,
        alpha=alpha,
        d=d,
        mass=mass,
        com=com,
        inertia=inertia,
        armature=jm * g2,
        damping=b_motor * g2,
        qlim=(qlim_deg[0] * DEG, qlim_deg[1] * DEG),
        torque_limit=torque_limit,
        velocity_limit=round(motor_speed_limit / abs(gear), 3),
        kv=kv,
    )


# Servo gains: chosen so that kv / (armature + link inertia about the axis) gives a
# velocity-loop time constant of about 10 ms at a typical configuration (joints 1-3)
# and 10 ms for the wrist; at a 1 ms step with the implicit-in-velocity integrator
# they are far inside the stable range.
#: The six PUMA 560 links (values and sources: see the module docstring).
ARM: tuple[ArmLink, ...] = (
    _link("j1", 0.0, math.pi / 2, 0.0, 0.001, (0.0, 0.0, 0.0), (0.175, 0.35, 0.175),
          200e-6, -62.6111, 1.48e-3, (-160.0, 160.0), 97.6, 120.0, 400.0),
    _link("j2", 0.4318, 0.0, 0.0, 17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539),
          200e-6, 107.815, 0.817e-3, (-45.0, 225.0), 186.4, 163.0, 500.0),
    _link("j3", 0.0203, -math.pi / 2, 0.15005, 4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.020),
          200e-6, -53.7063, 1.38e-3, (-225.0, 45.0), 89.4, 129.0, 120.0),
    _link("j4", 0.0, math.pi / 2, 0.4318, 0.82, (0.0, 0.019, 0.0), (1.8e-3, 1.3e-3, 1.8e-3),
          33e-6, 76.0364, 71.2e-6, (-110.0, 170.0), 24.2, 406.0, 25.0),
    _link("j5", 0.0, -math.pi / 2, 0.0, 0.34, (0.0, 0.0, 0.0), (0.3e-3, 0.4e-3, 0.3e-3),
          33e-6, 71.923, 82.6e-6, (-100.0, 100.0), 20.1, 366.0, 25.0),
    _link("j6", 0.0, 0.0, 0.0, 0.09, (0.0, 0.0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3),
          33e-6, 76.686, 36.7e-6, (-266.0, 266.0), 21.3, 440.0, 25.0),
)


@dataclass(frozen=True)
class BaseParams:
    """The holonomic base: a box on world-frame x/y slides and a yaw hinge.

    The base body frame sits on the floor under the centre of the box, x forward,
    z up. ``arm_mount`` is the PUMA frame 0 (the shoulder: joints 1 and 2 meet
    there) in the base frame.
    """

    mass: float = 150.0
    half_size: tuple[float, float, float] = (0.31, 0.31, 0.33)
    ground_clearance: float = 0.05
    arm_mount: tuple[float, float, float] = (0.0, 0.0, 1.0)
    column_radius: float = 0.09
    kv_xy: float = 3000.0          # N s/m; (150 + 25) kg / 3000 -> 60 ms time constant
    kv_yaw: float = 600.0          # N m s/rad
    force_limit_xy: float = 600.0  # N
    torque_limit_yaw: float = 200.0  # N m
    velocity_limit_xy: float = 0.8   # m/s
    velocity_limit_yaw: float = 1.5  # rad/s

    @property
    def top_z(self) -> float:
        """Height of the top face of the box above the floor."""
        return self.ground_clearance + 2.0 * self.half_size[2]

    @property
    def inertia(self) -> tuple[float, float, float]:
        """Principal inertia of the (uniform) box about its centre."""
        a, b, c = (2.0 * h for h in self.half_size)
        m = self.mass
        return (m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0)

    @property
    def com(self) -> tuple[float, float, float]:
        """Centre of the box in the base frame."""
        return (0.0, 0.0, self.ground_clearance + self.half_size[2])


@dataclass(frozen=True)
class FTSensorParams:
    """Six-axis wrist force/torque sensor (ATI Gamma-like: 75 mm x 33 mm, 0.25 kg).

    The sensor sits on the PUMA flange, ``flange_offset`` along z6 from the wrist
    centre (frame 6). Its measurement frame (site ``wrist_ft``) is on its tool-side
    face, axes parallel to frame 6.
    """

    flange_offset: float = 0.05625
    radius: float = 0.0377
    thickness: float = 0.0333
    mass: float = 0.255


@dataclass(frozen=True)
class GripperParams:
    """Parallel two-finger gripper on the F/T sensor.

    Gripper frame = F/T measurement frame: z the approach direction, the fingers
    slide along ±y. Each finger joint reads the distance of its inner face from the
    gripper's y = 0 plane (0 = closed, ``max_opening`` = open). The tool centre
    point (site ``tcp``) is midway along the fingers. Each fingertip has a small
    inward lip (a hook, as door-handling fingers have) so a grasped lever cannot slide
    out of the fingers when the gripper pulls.
    """

    palm_half_size: tuple[float, float, float] = (0.035, 0.05, 0.015)
    palm_mass: float = 0.6
    finger_half_size: tuple[float, float, float] = (0.009, 0.006, 0.028)
    finger_mass: float = 0.08
    lip_depth: float = 0.006    # how far the tip lip reaches inwards
    lip_length: float = 0.008   # its extent along the finger
    lip_mass: float = 0.005
    max_opening: float = 0.045  # per finger, m (aperture 90 mm)
    kp: float = 4000.0          # N/m position servo: full force 10 mm short of the target
    kv: float = 0.0             # N s/m in the servo; the damping is in the finger joints
    finger_damping: float = 150.0  # N s/m per finger: closes at about 0.1 m/s, like a real gripper
    force_limit: float = 40.0   # N per finger
    friction: float = 1.2

    @property
    def tcp_z(self) -> float:
        """Distance of the tool centre point from the gripper frame along z."""
        return 2.0 * self.palm_half_size[2] + self.finger_half_size[2]


@dataclass(frozen=True)
class CameraParams:
    """A pinhole camera (MuJoCo convention: looks along its -z, image x right, y up).

    ``pos`` and ``xyaxes`` (the camera's x and y axes, MJCF style) are in the frame
    of ``body``: ``"base"`` (the base frame) or ``"gripper"`` (the F/T measurement
    frame). ``width``/``height`` are the suggested image size in pixels.
    """

    name: str
    body: str
    pos: tuple[float, float, float]
    xyaxes: tuple[float, float, float, float, float, float]
    fovy_deg: float
    width: int
    height: int


@dataclass(frozen=True)
class LaserParams:
    """A fan of MuJoCo rangefinders on the front of the base, like a planar laser scanner.

    Beam ``k`` leaves the base's front face at height ``height`` and points at
    ``angles[k]`` (radians, about the base z axis, 0 = straight ahead). A beam that
    hits nothing within MuJoCo's ray reads -1.
    """

    height: float = 0.25
    angles: tuple[float, ...] = (-20.0 * DEG, -10.0 * DEG, 0.0, 10.0 * DEG, 20.0 * DEG)


@dataclass(frozen=True)
class DoorParams:
    """Nominal door, frame and latch geometry and physics.

    Door frame coordinates (body ``door_frame``): origin on the floor at the centre
    of the doorway, in the plane of the wall's face on the robot's side; x points
    through the wall away from the robot, y along the wall, z up. The hinge is on
    the -y side of the doorway, on the robot-side face; the door opens towards the
    robot (positive hinge angle), so it is pulled open.
    """

    opening_width: float = 0.90
    opening_height: float = 2.05
    wall_thickness: float = 0.12
    wall_half_length: float = 1.6
    wall_height: float = 2.40
    leaf_thickness: float = 0.04
    leaf_gap: float = 0.003
    leaf_floor_gap: float = 0.01
    leaf_mass: float = 25.0
    hinge_range: tuple[float, float] = (0.0, 110.0 * DEG)
    hinge_damping: float = 4.0        # N m s/rad (closer's hydraulic damping)
    hinge_friction: float = 1.0       # N m (frictionloss)
    closer_stiffness: float = 8.0     # N m/rad
    closer_preload_angle: float = 0.6  # springref = -this: the closer holds the door shut
    # Lever handle, on the robot-side face, near the free edge, pointing to the hinge.
    handle_height: float = 1.02
    handle_backset: float = 0.065     # from the free edge to the spindle
    handle_length: float = 0.13       # spindle axis to lever tip
    handle_radius: float = 0.011
    handle_standoff: float = 0.06     # door face to lever axis
    handle_mass: float = 0.15
    handle_range: tuple[float, float] = (0.0, 0.70)
    handle_stiffness: float = 1.5     # N m/rad
    handle_preload_angle: float = 0.25
    handle_damping: float = 0.06     # N m s/rad, about 0.7 of critical
    handle_rgba: tuple[float, float, float, float] = (1.0, 0.35, 0.0, 1.0)
    # Latch bolt: slides along -y of the leaf (positive = retracted), coupled to the handle.
    latch_protrusion: float = 0.013   # bolt tip beyond the leaf edge when extended
    latch_half_size: tuple[float, float, float] = (0.008, 0.015, 0.012)
    latch_travel: float = 0.016
    latch_ratio: float = 0.02         # m of retraction per rad of handle rotation
    latch_mass: float = 0.05
    latch_stiffness: float = 80.0     # N/m, spring pushing the bolt out
    latch_preload: float = 0.008
    strike_clearance: float = 0.001   # bolt to strike lip, door closed
    strike_depth: float = 0.025
    strike_lip_thickness: float = 0.004
    strike_chamfer: float = 0.011     # 45-degree ramp, must exceed latch_engagement
    strike_half_height: float = 0.03
    strike_friction: float = 0.1
    leaf_rgba: tuple[float, float, float, float] = (0.55, 0.42, 0.30, 1.0)
    wall_rgba: tuple[float, float, float, float] = (0.85, 0.85, 0.82, 1.0)
    frame_rgba: tuple[float, float, float, float] = (0.95, 0.95, 0.95, 1.0)

    @property
    def leaf_width(self) -> float:
        """Width of the door leaf (opening minus a gap on each side)."""
        return self.opening_width - 2.0 * self.leaf_gap

    @property
    def latch_engagement(self) -> float:
        """How far the extended bolt reaches past the strike face into the pocket."""
        return self.latch_protrusion - self.leaf_gap

    @property
    def latch_release_angle(self) -> float:
        """Handle angle (rad) beyond which the bolt clears the strike and the door is free."""
        return self.latch_engagement / self.latch_ratio

    @property
    def handle_spindle_y(self) -> float:
        """y of the handle spindle in the leaf frame (leaf frame origin on the hinge axis)."""
        return self.leaf_gap + self.leaf_width - self.handle_backset


#: Nominal robot parts.
BASE = BaseParams()
FT_SENSOR = FTSensorParams()
GRIPPER = GripperParams()
LASER = LaserParams()
_BASE_CAM_PITCH = 12.0 * DEG  # looking forward, tilted up towards handle height
#: Base camera (front top edge of the base, looking forward along base +x, pitched up,
#: image right = base -y) and wrist camera (beside the palm, looking along the
#: approach axis z, image up = gripper +y, the finger-closing direction).
CAMERAS: tuple[CameraParams, ...] = (
    CameraParams(
        "base_cam", "base",
        (BASE.half_size[0] - 0.02, 0.0, BASE.top_z + 0.03),
        (0.0, -1.0, 0.0, -math.sin(_BASE_CAM_PITCH), 0.0, math.cos(_BASE_CAM_PITCH)),
        60.0, 320, 240,
    ),
    CameraParams(
        "wrist_cam", "gripper",
        (GRIPPER.palm_half_size[0] + 0.012, 0.0, 2.0 * GRIPPER.palm_half_size[2]),
        (-1.0, 0.0, 0.0, 0.0, 1.0, 0.0),
        70.0, 320, 240,
    ),
)
#: Nominal door.
DOOR = DoorParams()


@dataclass(frozen=True)
class Distractor:
    """A coloured object on the wall or floor that is not the handle (it tests perception).

    ``pos`` is in the door frame (x through the wall, negative: on the robot's side; y
    along it; z up), ``size`` MuJoCo half sizes of its ``kind`` ("box" or "cylinder").
    Decorative: no collisions; the laser and the cameras still see it.
    """

    name: str
    kind: str
    pos: tuple[float, float, float]
    size: tuple[float, ...]
    rgba: tuple[float, float, float, float]
    emission: float = 0.0


#: The distractors: a safety sign in the handle's own orange (same hue, same emission, a
#: square instead of a lever) beside the door near handle height, a red fire extinguisher
#: on the floor against the wall, a saturated blue poster and a yellow caution strip
#: (vertical) on the hinge side, so the handle is not the only saturated colour in view.
DISTRACTORS: tuple[Distractor, ...] = (
    Distractor("sign", "box", (-0.004, 0.80, 1.18), (0.004, 0.06, 0.06), DOOR.handle_rgba, 0.35),
    Distractor("extinguisher", "cylinder", (-0.10, 0.98, 0.32), (0.075, 0.32), (0.80, 0.06, 0.04, 1.0)),
    Distractor("poster", "box", (-0.004, -0.95, 1.35), (0.004, 0.20, 0.28), (0.10, 0.30, 0.90, 1.0)),
    Distractor("caution", "box", (-0.004, -0.62, 1.00), (0.004, 0.025, 0.30), (0.95, 0.80, 0.05, 1.0)),
)

#: A comfortable arm configuration (elbow up, away from the wrist singularity q5 = 0):
#: the tool centre point about 0.66 m ahead of the base centre at 1.0 m height, the
#: approach axis (tool z) along base +x and the fingers closing vertically (tool y =
#: up). Found by damped least squares on the Pinocchio model, rounded to 1e-3 rad.
HOME_ARM_Q: tuple[float, ...] = (0.297, 0.969, -3.46, 0.367, 0.953, 1.351)
#: Finger opening at start, per finger (m).
HOME_GRIPPER_OPENING: float = 0.04
