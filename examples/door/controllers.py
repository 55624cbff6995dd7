"""One controller class for every controller type of ``examples/door_opening.dca``.

Written against :class:`dcagen.runtime.Controller`, with the ports the spec declares.
Each takes the :class:`~examples.door.world.World` (its hardware) in its constructor;
:func:`controller_table` maps the spec's type names to factories for the runtime.
Data between controllers flows only through the runtime's connections (the ports);
supervisors only start and stop. What travels on the ports:

* motion commands (``Vel``, ``In``, ``Out``, ``In1..3``): :class:`VelocityCommand`;
* ``ArmVel`` / ``Puma560Ctrl.Vel``: six joint rates; ``BaseVel`` / ``XR4000Ctrl.Vel``:
  base (ẋ, ẏ world, yaw rate);
* ``Joints`` / ``ArmState``: six joint angles; ``Odometry`` / ``Pose`` / ``BaseState``:
  base (x, y, yaw); ``Wrench``: external wrench on the gripper (world axes);
  ``Range``: the laser's five distances (-1: no hit).

A controller that has no input port for the state it needs (the linear approach, the
handle press, visual servoing) reads its sensors through the world's device layer,
as a driver would; none of them reads ground truth about the door or the handle, nor
the door's description (``tests/door/test_door_geometry.py`` scans for it). What they
estimate about the door (its plane, the lever, its spindle, the hinge side) is kept
in one :class:`~examples.door.control.door_model.DoorBelief` per robot host, written
by the approach and read by the press and the door model. Numbers that are design
choices (thresholds, gains, speeds) and the priors of a typical door are in
:class:`Tuning`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from dcagen.runtime import Controller, Input, InstanceDecl, Output
from examples.door.control.compliant import Admittance, AdmittanceParams
from examples.door.control.door_model import DoorBelief, DoorModel, ray_plane
from examples.door.control.qp import QPWeights, RedundancyQP
from examples.door.perception import (
    HandleDetection,
    depth_from_width,
    detect_handle,
    lever_length,
    spindle_end,
)
from examples.door.safety import SAFETY_TYPES
from examples.door.world import World
from models.params import BASE, GRIPPER, HOME_ARM_Q, LASER

FloatArray = npt.NDArray[np.float64]

#: Control period of the fast loop (s): 500 Hz.
FAST = 0.002


@dataclass(frozen=True)
class Tuning:
    """Design numbers of the controllers (SI units)."""

    standoff: float = 0.53  #: laser range (base front to door) that ends visual servoing
    vs_speed: float = 0.2  #: forward speed of visual servoing (m/s)
    vs_gain: float = 1.2  #: image-error gain (1/s)
    vs_period: float = 0.1  #: visual servoing rate (one rendered frame each)
    vs_lost_timeout: float = 2.0  #: fail when the handle has not been seen this long (s)
    hit_force: float = 6.0  #: contact threshold of the hit detector (N)
    #: Safety limit of the force-limit detector (N): above the stiffest door's need
    #: (``models.scene.required_pull_force``: 77 N), below the compliant pull's stall
    #: against a door that does not move (examples/door/README.md, "Limits").
    force_limit: float = 90.0
    approach_speed: float = 0.08  #: to the pre-grasp point (m/s)
    approach_final_speed: float = 0.02  #: the last few cm onto the lever (m/s)
    pregrasp: float = 0.06  #: pre-grasp distance in front of the lever (m)
    overshoot: float = 0.03  #: target beyond the lever axis, so the palm touches it (m)
    #: rad of tool turn: past the latch release (0.5) by more than the grasp slips on a
    #: lever whose spindle is estimated (up to ~0.1 rad), short of the stop (0.70)
    press_angle: float = 0.69
    press_rate: float = 0.45  #: rad/s
    #: door rate the model-based controller asks for (rad/s): the speed at which a door
    #: that jams mid-swing meets its stop (the impact's share of the peak force), and, with
    #: the force-saturated admittance, the stall force against a door that does not move
    #: (README, "Limits")
    pull_rate: float = 0.35
    open_angle: float = np.deg2rad(80.0)  #: the door model's "open"
    posture_gain: float = 0.5  #: configuration control (1/s)
    twist_lin_max: float = 0.3
    twist_ang_max: float = 1.0
    # Priors of a typical door, used only until something is measured (sources:
    # models.scene.STANDARD_RANGES). Each is refined: the standoff by the contact, the
    # spindle-to-hinge distance by the arc, the lever length by the camera.
    standoff_guess: float = 0.06  #: door face to lever axis (m): aims the approach
    spindle_to_hinge_guess: float = 0.83  #: a 0.9 m door with a 60-65 mm backset (m)
    lever_length_guess: float = 0.13  #: visual servoing's depth when the laser sees no door (m)
    lever_radius_guess: float = 0.01  #: lever axis behind the palm face at the grasp (m)
    #: Lever lengths the approach believes (m): wider than EN 1906's usual 0.11-0.15 m; a
    #: blob outside it is part of a lever or no lever, and the approach looks again.
    lever_length_range: tuple[float, float] = (0.08, 0.20)
    locate_tries: int = 3  #: times the approach backs off to see the whole lever
    backoff: float = 0.06  #: how far it backs off each time (m)


TUNING = Tuning()


@dataclass(frozen=True)
class VelocityCommand:
    """A motion command: a tool twist (world axes, linear first, at the TCP) plus a
    preferred joint-space velocity (9: base, arm) for the redundancy's secondary task."""

    twist: FloatArray = field(default_factory=lambda: np.zeros(6))
    posture: FloatArray = field(default_factory=lambda: np.zeros(9))

    def __add__(self, other: VelocityCommand) -> VelocityCommand:
        return VelocityCommand(self.twist + other.twist, self.posture + other.posture)


def _sat(v: FloatArray, limit: float) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)


#: The belief of controllers built without one (one per process: in a distributed run,
#: one per robot host, where the approach, the press and the door model run together).
_HOST_BELIEF = DoorBelief()


class WorldController(Controller):
    """A controller bound to the simulated hardware and its host's door belief."""

    def __init__(self, world: World, tuning: Tuning = TUNING, belief: DoorBelief | None = None) -> None:
        self.world = world
        self.tuning = tuning
        self.belief = _HOST_BELIEF if belief is None else belief


# ====================================================================== motion control
class RedundancyResolution(WorldController):
    """Spreads the commanded tool twist over base and arm with the QP (``control.qp``).

    Unfed ``In`` (no motion controller connected): zero twist, the robot holds still."""

    In = Input(doc="VelocityCommand")
    ArmState = Input(doc="arm joint angles (6)")
    BaseState = Input(doc="base pose (x, y, yaw)")
    ArmVel = Output(doc="joint rates (6)")
    BaseVel = Output(doc="base velocity (world ẋ, ẏ, yaw rate)")
    period = FAST

    def init(self) -> None:
        damping = QPWeights().damping
        self.qp = RedundancyQP(QPWeights(damping=damping))
        self.last_cmd = VelocityCommand()

    def calc(self) -> None:
        arm = self.ArmState.read()
        base = self.BaseState.read()
        if arm is None or base is None:
            return
        cmd: VelocityCommand | None = self.In.read() if self.In.fed else None
        if cmd is None:
            self.BaseVel.write(np.zeros(3))
            self.ArmVel.write(np.zeros(6))
            self.last_cmd = VelocityCommand()
            return
        t = self.tuning
        twist = np.concatenate((_sat(cmd.twist[:3], t.twist_lin_max), _sat(cmd.twist[3:], t.twist_ang_max)))
        self.last_cmd = cmd
        qd = self.qp.solve(np.concatenate((base, arm)), twist, cmd.posture)
        self.BaseVel.write(qd[:3])
        self.ArmVel.write(qd[3:])

    def stop(self) -> None:
        self.BaseVel.write(np.zeros(3))
        self.ArmVel.write(np.zeros(6))


class XR4000Ctrl(WorldController):
    """The base's velocity servo: commands the base actuators, reports odometry."""

    Vel = Input()
    Odometry = Output()
    period = FAST

    def calc(self) -> None:
        v = self.Vel.read()
        self.world.command_base(np.zeros(3) if v is None else v)
        self.Odometry.write(self.world.base_pose())

    def run(self) -> None:
        self.Odometry.write(self.world.base_pose())

    def stop(self) -> None:
        self.world.command_base(np.zeros(3))


class Puma560Ctrl(WorldController):
    """The arm's joint-velocity servo: commands the joint actuators, reports the joints."""

    Vel = Input()
    Joints = Output()
    period = FAST

    def run(self) -> None:
        self.Joints.write(self.world.arm_joints())

    def calc(self) -> None:
        v = self.Vel.read()
        self.world.command_arm(np.zeros(6) if v is None else v)
        self.Joints.write(self.world.arm_joints())

    def stop(self) -> None:
        self.world.command_arm(np.zeros(6))


# ====================================================================== sensors
class ForceTorque(WorldController):
    """The wrist F/T sensor (tool weight compensated, world axes)."""

    Wrench = Output()
    period = FAST

    def run(self) -> None:
        self.Wrench.write(self.world.wrench())

    def calc(self) -> None:
        self.Wrench.write(self.world.wrench())


class LaserSensor(WorldController):
    """The five-beam laser on the base's front face."""

    Range = Output()
    period = 0.01

    def run(self) -> None:
        self.Range.write(self.world.laser())

    def calc(self) -> None:
        self.Range.write(self.world.laser())


class XR4000Odometry(WorldController):
    Pose = Output()
    period = FAST

    def run(self) -> None:
        self.Pose.write(self.world.base_pose())

    def calc(self) -> None:
        self.Pose.write(self.world.base_pose())


class Puma560Joints(WorldController):
    Joints = Output()
    period = FAST

    def run(self) -> None:
        self.Joints.write(self.world.arm_joints())

    def calc(self) -> None:
        self.Joints.write(self.world.arm_joints())


# ====================================================================== detectors
class ForceThreshold(WorldController):
    """Done when the contact force, averaged over 30 ms, exceeds ``hit_force``.

    The average rejects the apparent wrench of the tool's own acceleration (the F/T
    compensation is quasi-static), e.g. when visual servoing stops the base abruptly."""

    In = Input(doc="Wrench")
    period = FAST
    window = 15

    def threshold(self) -> float:
        return self.tuning.hit_force

    def run(self) -> None:
        self.recent: deque[float] = deque(maxlen=self.window)

    def calc(self) -> None:
        w = self.In.read()
        if w is None:
            return
        self.recent.append(float(np.linalg.norm(w[:3])))
        if len(self.recent) == self.window and sum(self.recent) / self.window > self.threshold():
            self.trip(sum(self.recent) / self.window)

    def trip(self, force: float) -> None:
        self.done(round(force, 3))


class ForceLimit(ForceThreshold):
    """Fails (a safety abort) when the wrist force, averaged over 20 ms, exceeds ``force_limit``."""

    window = 10

    def threshold(self) -> float:
        return self.tuning.force_limit

    def trip(self, force: float) -> None:
        self.fail(f"wrist force {force:.1f} N over the {self.tuning.force_limit:.0f} N limit")


class DistanceThreshold(WorldController):
    """Done when the laser's central beams read less than the stand-off distance."""

    In = Input(doc="Range")
    period = 0.01

    def calc(self) -> None:
        r = self.In.read()
        if r is None:
            return
        central = [x for x in np.asarray(r)[1:4] if x > 0]
        if central and min(central) < self.tuning.standoff:
            self.done(round(float(min(central)), 4))


# ====================================================================== motions
class VisualServoing(WorldController):
    """Image-based visual servoing on the handle, wrist camera, eye in hand.

    Drives the camera forward along its optical axis while steering so that the
    handle's centroid lands where a point straight ahead of the TCP would appear (the
    camera-to-TCP transform is calibration). The handle's depth: the camera ray through
    the blob meets the door plane the laser sees (less a typical standoff); without a
    door in the laser's fan, the lever's apparent length and a typical lever's length.
    Without a detection it commands no motion, and fails after ``vs_lost_timeout``."""

    Vel = Output()
    period = TUNING.vs_period

    def init(self) -> None:
        kin = self.world.kin
        q0 = self.world.q()
        cam, tcp = kin.fk(q0, "wrist_cam"), kin.fk(q0, "tcp")
        self.tcp_in_cam = cam.inverse() * tcp  # constant: both frames ride on joint 6
        self.k = self.world.camera_matrix("wrist_cam")

    def run(self) -> None:
        self.last_seen = self.now()
        self.detections = 0
        self.Vel.write(VelocityCommand())

    def target_pixel(self, depth: float) -> tuple[float, float]:
        """Pixel where the point ``depth`` ahead of the TCP's origin (camera depth) appears."""
        z_tool = self.tcp_in_cam.rotation[:, 2]
        p0 = self.tcp_in_cam.translation
        # The point on the TCP's approach axis at camera depth ``depth``.
        s = (depth + p0[2]) / max(-z_tool[2], 1e-6)
        p = p0 + s * z_tool
        f, cx, cy = self.k[0, 0], self.k[0, 2], self.k[1, 2]
        return f * p[0] / -p[2] + cx, -f * p[1] / -p[2] + cy

    def calc(self) -> None:
        det = detect_handle(self.world.render("wrist_cam"))
        if det is None:
            self.Vel.write(VelocityCommand())
            if self.now() - self.last_seen > self.tuning.vs_lost_timeout:
                self.fail("visual servoing: the handle is not in the camera's view")
            return
        self.last_seen = self.now()
        self.detections += 1
        f = self.k[0, 0]
        depth = float(np.clip(self.depth(det), 0.15, 3.0))
        tu, tv = self.target_pixel(depth)
        eu, ev = det.u - tu, det.v - tv
        g = self.tuning.vs_gain
        v_cam = np.array([g * eu * depth / f, -g * ev * depth / f, -self.tuning.vs_speed])
        r_cam = self.world.tool_pose("wrist_cam").rotation
        self.Vel.write(VelocityCommand(np.r_[r_cam @ v_cam, 0.0, 0.0, 0.0]))

    def depth(self, det: HandleDetection) -> float:
        """Camera depth (m) of the handle: ray through the blob to the laser's door plane."""
        w = self.world
        plane = door_plane_from_laser(w.laser(), w.base_pose())
        if plane is not None:
            cam = w.tool_pose("wrist_cam")
            centre, n2 = plane
            n = np.array([n2[0], n2[1], 0.0])
            face = np.array([centre[0], centre[1], cam.translation[2]])
            ray = cam.rotation @ camera_ray(det.u, det.v, self.k)
            hit = ray_plane(cam.translation, ray, face - self.tuning.standoff_guess * n, n)
            if hit is not None:
                return float(-(cam.rotation.T @ (hit - cam.translation))[2])
        return depth_from_width(det, self.k[0, 0], self.tuning.lever_length_guess)

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


def camera_ray(u: float, v: float, k: FloatArray) -> FloatArray:
    """Direction (camera frame, MuJoCo convention: looking along -z) through pixel (u, v)."""
    return np.array([(u - k[0, 2]) / k[0, 0], -(v - k[1, 2]) / k[1, 1], -1.0])


def door_plane_from_laser(ranges: FloatArray, base_pose: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """(point on the door face, unit normal into the door), world xy, from the laser fan.

    A line fitted through the beams' hit points; ``None`` with fewer than 3 hits."""
    x, y, yaw = base_pose
    c, s = np.cos(yaw), np.sin(yaw)
    pts = []
    for r, a in zip(ranges, LASER.angles, strict=True):
        if r > 0:
            pb = np.array([BASE.half_size[0] + 0.005 + r * np.cos(a), r * np.sin(a)])
            pts.append(np.array([x + c * pb[0] - s * pb[1], y + s * pb[0] + c * pb[1]]))
    if len(pts) < 3:
        return None
    p = np.array(pts)
    centre = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centre)
    normal = vt[-1]
    forward = np.array([c, s])
    if normal @ forward < 0:
        normal = -normal
    return centre, normal / np.linalg.norm(normal)


class LinearTrajectory(WorldController):
    """Straight-line approach onto the lever, gripper aligned with the door.

    At its start it holds still for ``scans`` laser periods and locates the lever: the
    door plane from the mean laser fan, the lever's pixel from the wrist camera, their
    intersection (the lever axis assumed ``standoff_guess`` in front of the face: the
    approach's overshoot covers the range of real standoffs, and the contact ends it).
    From the same image it estimates what the press and the pull need and writes it to
    the host's :class:`DoorBelief`: the lever's spindle end (:func:`spindle_end`), so the
    hinge side (the lever points from the spindle towards the hinge), the camera ray
    through the spindle, and the lever's length. Visual servoing ends close to the
    lever, so the lever may run out of the image: then (or when its ends look alike, or
    no lever-shaped blob is left in view) the tool backs off ``backoff`` along the door
    normal, facing the door, and looks again, at most ``locate_tries`` times. Then it
    moves the TCP through a pre-grasp point onto the lever (a little beyond it, so the
    palm touches and the hit detector ends it); it ends by itself if it gets there
    without touching. It fails when it cannot locate the
    door or the handle, cannot see the lever's spindle end, or the lever it sees is not
    of a lever's length (``lever_length_range``)."""

    Vel = Output()
    period = 0.01
    #: Laser scans averaged (one per period, the robot holding still) before locating:
    #: the scanner's white noise (about 1 cm) averages down by the square root.
    scans = 10

    def run(self) -> None:
        self.ranges: list[FloatArray] = []
        self.waypoints: list[tuple[FloatArray, float]] = []
        self.tries = 0
        self.looking = False  #: the waypoint is a place to look from, not the lever
        self.Vel.write(VelocityCommand())

    def look_again(self, n: FloatArray) -> bool:
        """Back off along the door normal to see the whole lever; False when out of tries."""
        self.tries += 1
        if self.tries > self.tuning.locate_tries:
            return False
        up = np.array([0.0, 0.0, 1.0])
        self.r_goal = np.column_stack([np.cross(up, n), up, n])
        back = self.world.tool_pose().translation - self.tuning.backoff * n
        self.waypoints = [(back, self.tuning.approach_speed)]
        self.looking = True
        return True

    def locate(self) -> None:
        w = self.world
        stack = np.array(self.ranges)
        hits = (stack > 0).all(axis=0)
        mean = np.where(hits, stack.mean(axis=0), -1.0)
        plane = door_plane_from_laser(mean, w.base_pose())
        image = w.render("wrist_cam")
        det = detect_handle(image)
        if plane is None:
            self.fail("approach: cannot locate the door (the laser sees no door)")
            return
        centre, n2 = plane
        n = np.array([n2[0], n2[1], 0.0])
        if det is None:  # too close to see it whole (no longer a lever's shape): back off
            if not self.look_again(n):
                self.fail("approach: cannot locate the handle (the camera sees no handle)")
            return
        end = spindle_end(image, det)
        cut = det.u_min == 0 or det.u_max == det.width - 1
        if end == 0 or cut:
            if not self.look_again(n):
                self.fail("approach: cannot see the lever's spindle end")
            return
        cam = w.tool_pose("wrist_cam")
        k = w.camera_matrix("wrist_cam")
        face = np.array([centre[0], centre[1], cam.translation[2]])
        lever_plane = face - self.tuning.standoff_guess * n
        lever = ray_plane(cam.translation, cam.rotation @ camera_ray(det.u, det.v, k), lever_plane, n)
        if lever is None:
            self.fail("approach: the camera ray through the handle misses the door")
            return
        # The spindle's pixel: half a blob height in from the spindle end (the lever's
        # rounded end); the lever points from there towards the hinge.
        half = 0.5 * (det.v_max - det.v_min + 1)
        u_spindle = det.u_max + 0.5 - half if end > 0 else det.u_min - 0.5 + half
        spindle_dir = cam.rotation @ camera_ray(u_spindle, det.v, k)
        image_x = cam.rotation[:, 0] * (-end)  # image direction spindle -> tip, in the world
        along = image_x - (image_x @ n) * n
        along[2] = 0.0
        depth = float(-(cam.rotation.T @ (lever - cam.translation))[2])
        length = lever_length(det, k[0, 0], depth)
        lo, hi = self.tuning.lever_length_range
        if not lo <= length <= hi:  # a part of the lever, or not a lever: look again
            if not self.look_again(n):
                self.fail(f"approach: the lever seen is {length:.3f} m long, not a door lever")
            return
        b = self.belief
        b.face_point, b.normal = face, n
        b.lever = lever
        b.spindle_ray = (cam.translation.copy(), spindle_dir / np.linalg.norm(spindle_dir))
        b.hinge_dir = along / np.linalg.norm(along)
        b.lever_length = length
        b.standoff = None  # measured at the grasp
        up = np.array([0.0, 0.0, 1.0])
        self.r_goal = np.column_stack([np.cross(up, n), up, n])
        self.lever = lever
        self.waypoints = [
            (lever - self.tuning.pregrasp * n, self.tuning.approach_speed),
            (lever + self.tuning.overshoot * n, self.tuning.approach_final_speed),
        ]

    def calc(self) -> None:
        if not self.waypoints:
            self.ranges.append(np.asarray(self.world.laser(), dtype=float))
            if len(self.ranges) >= self.scans:
                self.locate()
            self.Vel.write(VelocityCommand())
            return
        tool = self.world.tool_pose()
        goal, speed = self.waypoints[0]
        e_p = goal - tool.translation
        e_r = pin.log3(self.r_goal @ tool.rotation.T)
        lin = _sat(3.0 * e_p, speed)
        ang = _sat(3.0 * e_r, 0.4)
        if np.linalg.norm(e_p) < 0.004 and np.linalg.norm(e_r) < 0.02:
            self.waypoints.pop(0)
            if self.looking:  # there: hold still, scan and locate again
                self.looking = False
                self.ranges = []
                self.Vel.write(VelocityCommand())
                return
            if not self.waypoints:
                self.Vel.write(VelocityCommand())
                self.done()
                return
        self.Vel.write(VelocityCommand(np.r_[lin, ang]))

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


class PressHandle(WorldController):
    """Turns the grasped lever about its spindle by ``press_angle``, then ends.

    The spindle axis is tool z (the approach aligned the tool with the door normal)
    through the point where the camera ray through the lever's spindle end (the host's
    :class:`DoorBelief`) crosses the grasp's plane; the turn's sense is the one that
    takes the grasp point down (it depends on the hinge side). At its start it also
    measures the lever's standoff from the door: the palm touches the lever, so its axis
    is a lever radius beyond the palm face. Closed loop on the tool's measured rotation
    about the spindle axis since the start. Fails without a located spindle."""

    Vel = Output()
    period = 0.01

    def run(self) -> None:
        tool = self.world.tool_pose()
        self.r0 = tool.rotation.copy()
        self.p0 = tool.translation.copy()
        self.t0 = self.now()
        b = self.belief
        spindle = b.spindle_near(self.p0) if b.complete else None
        if spindle is None:
            self.fail("press handle: the lever's spindle was not located")
            return
        self.spindle = spindle
        # The grasp point goes down when the tool turns by sense * angle about tool z.
        down = float(np.cross(self.r0[:, 2], self.p0 - spindle)[2])
        self.sense = -1.0 if down > 0 else 1.0
        palm_to_tcp = GRIPPER.tcp_z - 2.0 * GRIPPER.palm_half_size[2]
        lever_axis = self.p0 - (palm_to_tcp - self.tuning.lever_radius_guess) * self.r0[:, 2]
        b.standoff = b.depth_of(lever_axis)

    def turned(self, r: FloatArray) -> float:
        rel = self.r0.T @ r
        return self.sense * float(np.arctan2(rel[1, 0], rel[0, 0]))

    def calc(self) -> None:
        r = self.world.tool_pose().rotation
        angle = self.turned(r)
        t = self.tuning
        if angle >= t.press_angle:
            self.Vel.write(VelocityCommand())
            self.done(round(angle, 4))
            return
        if self.now() - self.t0 > 4.0 * t.press_angle / t.press_rate:
            self.fail(f"press handle: turned only {angle:.2f} of {t.press_angle:.2f} rad")
            return
        rate = min(t.press_rate, 3.0 * (t.press_angle + 0.03 - angle))
        axis = self.sense * self.r0[:, 2]
        omega = rate * axis
        # Stay on the circle about the spindle: feed-forward plus a correction toward the
        # point the measured turn puts the TCP at.
        p = self.world.tool_pose().translation
        p_des = self.spindle + pin.exp3(angle * axis) @ (self.p0 - self.spindle)
        lin = np.cross(omega, p - self.spindle) + 4.0 * (p_des - p)
        self.Vel.write(VelocityCommand(np.r_[lin, omega]))

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


class GripperControl(WorldController):
    """Opens or closes the gripper (the instance's ``mode`` argument), ends when it has."""

    period = 0.01

    def run(self) -> None:
        mode = self.params.get("mode", "").strip('"')
        if mode not in ("open", "close"):
            self.fail(f'GripperControl: mode must be "open" or "close", got {mode!r}')
            return
        self.mode = mode
        self.t0 = self.now()
        self.last = self.world.finger_opening()
        self.world.command_gripper(0.04 if mode == "open" else 0.0)

    def calc(self) -> None:
        x = self.world.finger_opening()
        moving = abs(x - self.last) > 1e-4
        self.last = x
        if self.mode == "open" and x > 0.038:
            self.done(round(x, 4))
        elif self.mode == "close" and self.now() - self.t0 > 0.2 and not moving:
            self.done(round(x, 4))


# ====================================================================== door opening
class CompliantCtrl(WorldController):
    """Admittance on the wrist wrench (``control.compliant``): yields to contact forces."""

    Wrench = Input()
    Joints = Input()
    Vel = Output()
    period = FAST

    def run(self) -> None:
        # The force saturation is set for the pull's top speed (``twist_lin_max``).
        self.adm = Admittance(AdmittanceParams(stall_speed=self.tuning.twist_lin_max))

    def calc(self) -> None:
        w = self.Wrench.read()
        if w is None:
            return
        self.Vel.write(VelocityCommand(self.adm.step(np.asarray(w), FAST)))


def _tool_pose_from(world: World, joints: FloatArray, pose: FloatArray) -> pin.SE3:
    return world.kin.fk(np.concatenate((pose, joints)), "tcp")


class ModelBasedCtrl(WorldController):
    """Pulls along the door's arc as the door model predicts it (``control.door_model``);
    ends when the model says the door is open (``open_angle``). The first hinge estimate
    comes from the host's :class:`DoorBelief` (door plane, spindle, hinge side) and a
    typical spindle-to-hinge distance; the arc refines it. Fails without a belief."""

    Joints = Input()
    Pose = Input()
    Vel = Output()
    period = FAST

    def run(self) -> None:
        self.model: DoorModel | None = None
        self.t0 = self.now()
        if not self.belief.complete:
            self.fail("door model: the door and its lever were not located")

    def calc(self) -> None:
        j, p = self.Joints.read(), self.Pose.read()
        if j is None or p is None:
            return
        tool = _tool_pose_from(self.world, j, p)
        if self.model is None:
            guess = self.tuning.spindle_to_hinge_guess
            self.model = DoorModel.from_grasp(tool.translation, self.belief, guess)
            self.r_start = tool.rotation.copy()
        m = self.model
        m.observe(tool.translation)
        angle = m.angle(tool.translation)
        if angle >= self.tuning.open_angle:
            self.Vel.write(VelocityCommand())
            self.done(round(angle, 4))
            return
        ramp = min(1.0, (self.now() - self.t0) / 0.3)
        twist = m.pull_twist(tool.translation, ramp * self.tuning.pull_rate)
        # The tool turns with the door and otherwise keeps its grasp orientation, which
        # keeps the lever pressed (the velocity servos alone would let its spring lift it).
        r_des = pin.exp3(np.array([0.0, 0.0, m.sign * angle])) @ self.r_start
        twist[3:] += 3.0 * pin.log3(r_des @ tool.rotation.T)
        self.Vel.write(VelocityCommand(twist))


class ConfigCtrl(WorldController):
    """Keeps the arm near its home configuration (the base takes up the motion): a
    preferred joint velocity for the redundancy resolution's secondary task."""

    Joints = Input()
    Pose = Input()
    Vel = Output()
    period = 0.01

    def calc(self) -> None:
        j = self.Joints.read()
        if j is None:
            return
        pref = np.zeros(9)
        pref[3:] = self.tuning.posture_gain * (np.asarray(HOME_ARM_Q) - j)
        pref[3 + 3 :] = 0.0  # the wrist follows the task (the press, the door's turn)
        self.Vel.write(VelocityCommand(posture=pref))


class AddVelocity(WorldController):
    """Fuses its inputs by addition (the paper's AddVelocity); unfed inputs count as zero."""

    In1 = Input()
    In2 = Input()
    In3 = Input()
    Out = Output()
    period = FAST

    def calc(self) -> None:
        total = VelocityCommand()
        for port in (self.In1, self.In2, self.In3):
            v = port.read() if port.fed else None
            if v is not None:
                total = total + v
        self.Out.write(total)


# ====================================================================== the table
ALL_TYPES: tuple[type[WorldController], ...] = (
    RedundancyResolution,
    XR4000Ctrl,
    Puma560Ctrl,
    ForceTorque,
    LaserSensor,
    XR4000Odometry,
    Puma560Joints,
    ForceThreshold,
    ForceLimit,
    DistanceThreshold,
    VisualServoing,
    LinearTrajectory,
    PressHandle,
    GripperControl,
    CompliantCtrl,
    ModelBasedCtrl,
    ConfigCtrl,
    AddVelocity,
    *SAFETY_TYPES,  # failure detectors and recovery motions (examples/door/safety.py)
)


def controller_table(
    world: World, tuning: Tuning = TUNING
) -> Mapping[str, Callable[[InstanceDecl], Controller]]:
    """Spec type name -> factory ``f(instance) -> Controller`` bound to ``world``."""

    belief = DoorBelief()  # this robot's estimate of the door, shared by its controllers

    def factory(cls: type[WorldController]) -> Callable[[InstanceDecl], Controller]:
        if issubclass(cls, WorldController):
            return lambda _inst: cls(world, tuning, belief)
        return lambda _inst: cls(world, tuning)

    return {cls.__name__: factory(cls) for cls in ALL_TYPES}
