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
as a driver would; none of them reads ground truth about the door or the handle.
Numbers that are design choices (thresholds, gains, speeds) are in :class:`Tuning`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from dcagen.runtime import Controller, Input, InstanceDecl, Output
from examples.door.control.compliant import Admittance
from examples.door.control.door_model import FACE_OFFSET, GRIP_TO_SPINDLE, DoorModel
from examples.door.control.qp import QPWeights, RedundancyQP
from examples.door.perception import depth_from_width, detect_handle
from examples.door.world import World
from models.params import DOOR, HOME_ARM_Q, LASER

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
    force_limit: float = 60.0  #: safety limit of the force-limit detector (N)
    approach_speed: float = 0.08  #: to the pre-grasp point (m/s)
    approach_final_speed: float = 0.02  #: the last few cm onto the lever (m/s)
    pregrasp: float = 0.06  #: pre-grasp distance in front of the lever (m)
    overshoot: float = 0.03  #: target beyond the lever axis, so the palm touches it (m)
    press_angle: float = 0.66  #: rad, past the latch release (0.5), short of the stop (0.70)
    press_rate: float = 0.45  #: rad/s
    pull_rate: float = 0.3  #: door rate the model-based controller asks for (rad/s)
    open_angle: float = np.deg2rad(80.0)  #: the door model's "open"
    posture_gain: float = 0.5  #: configuration control (1/s)
    twist_lin_max: float = 0.3
    twist_ang_max: float = 1.0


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


class WorldController(Controller):
    """A controller bound to the simulated hardware."""

    def __init__(self, world: World, tuning: Tuning = TUNING) -> None:
        self.world = world
        self.tuning = tuning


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
    camera-to-TCP transform is calibration). Depth from the lever's apparent length.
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
        depth = float(np.clip(depth_from_width(det, f, DOOR.handle_length), 0.15, 3.0))
        tu, tv = self.target_pixel(depth)
        eu, ev = det.u - tu, det.v - tv
        g = self.tuning.vs_gain
        v_cam = np.array([g * eu * depth / f, -g * ev * depth / f, -self.tuning.vs_speed])
        r_cam = self.world.tool_pose("wrist_cam").rotation
        self.Vel.write(VelocityCommand(np.r_[r_cam @ v_cam, 0.0, 0.0, 0.0]))

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


def door_plane_from_laser(ranges: FloatArray, base_pose: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """(point on the door face, unit normal into the door), world xy, from the laser fan.

    A line fitted through the beams' hit points; ``None`` with fewer than 3 hits."""
    x, y, yaw = base_pose
    c, s = np.cos(yaw), np.sin(yaw)
    pts = []
    for r, a in zip(ranges, LASER.angles, strict=True):
        if r > 0:
            pb = np.array([0.315 + r * np.cos(a), r * np.sin(a)])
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
    door plane from the mean laser fan, the lever's
    pixel from the wrist camera, their intersection (the lever axis sits ``FACE_OFFSET``
    in front of the face, the door model's prior). Then it moves the TCP through a
    pre-grasp point onto the lever (a little beyond it, so the palm touches and the hit
    detector ends it); it ends by itself if it gets there without touching."""

    Vel = Output()
    period = 0.01
    #: Laser scans averaged (one per period, the robot holding still) before locating:
    #: the scanner's white noise (about 1 cm) averages down by the square root.
    scans = 10

    def run(self) -> None:
        self.ranges: list[FloatArray] = []
        self.waypoints: list[tuple[FloatArray, float]] = []
        self.Vel.write(VelocityCommand())

    def locate(self) -> None:
        w = self.world
        stack = np.array(self.ranges)
        hits = (stack > 0).all(axis=0)
        mean = np.where(hits, stack.mean(axis=0), -1.0)
        plane = door_plane_from_laser(mean, w.base_pose())
        det = detect_handle(w.render("wrist_cam"))
        if plane is None or det is None:
            self.fail("approach: cannot locate the handle (laser or camera sees no door/handle)")
            return
        centre, n2 = plane
        n = np.array([n2[0], n2[1], 0.0])
        cam = w.tool_pose("wrist_cam")
        k = w.camera_matrix("wrist_cam")
        ray_c = np.array([(det.u - k[0, 2]) / k[0, 0], -(det.v - k[1, 2]) / k[1, 1], -1.0])
        ray = cam.rotation @ ray_c
        # The lever axis plane: FACE_OFFSET in front of the door face.
        plane_pt = np.array([centre[0], centre[1], 0.0]) - FACE_OFFSET * n
        denom = float(ray @ n)
        if abs(denom) < 1e-6:
            self.fail("approach: camera ray parallel to the door")
            return
        s = float((plane_pt - cam.translation) @ n) / denom
        lever = cam.translation + s * ray
        up = np.array([0.0, 0.0, 1.0])
        r_goal = np.column_stack([np.cross(up, n), up, n])
        self.lever = lever
        self.r_goal = r_goal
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
            if not self.waypoints:
                self.Vel.write(VelocityCommand())
                self.done()
                return
        self.Vel.write(VelocityCommand(np.r_[lin, ang]))

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


class PressHandle(WorldController):
    """Turns the grasped lever about its spindle by ``press_angle``, then ends.

    The spindle axis is tool z (the approach aligned the tool with the door normal); the
    spindle sits ``GRIP_TO_SPINDLE`` along tool +x from the TCP (the door model's prior:
    the gripper holds the lever at the blob's centroid, about mid-lever). Closed loop on
    the tool's measured rotation about that axis since the start."""

    Vel = Output()
    period = 0.01

    def run(self) -> None:
        tool = self.world.tool_pose()
        self.r0 = tool.rotation.copy()
        self.p0 = tool.translation.copy()
        self.spindle = self.p0 + self.r0 @ np.array([GRIP_TO_SPINDLE, 0.0, 0.0])
        self.t0 = self.now()

    def turned(self, r: FloatArray) -> float:
        rel = self.r0.T @ r
        return float(np.arctan2(rel[1, 0], rel[0, 0]))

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
        axis = self.r0[:, 2]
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
        self.adm = Admittance()

    def calc(self) -> None:
        w = self.Wrench.read()
        if w is None:
            return
        self.Vel.write(VelocityCommand(self.adm.step(np.asarray(w), FAST)))


def _tool_pose_from(world: World, joints: FloatArray, pose: FloatArray) -> pin.SE3:
    return world.kin.fk(np.concatenate((pose, joints)), "tcp")


class ModelBasedCtrl(WorldController):
    """Pulls along the door's arc as the door model predicts it (``control.door_model``);
    ends when the model says the door is open (``open_angle``)."""

    Joints = Input()
    Pose = Input()
    Vel = Output()
    period = FAST

    def run(self) -> None:
        self.model: DoorModel | None = None
        self.t0 = self.now()

    def calc(self) -> None:
        j, p = self.Joints.read(), self.Pose.read()
        if j is None or p is None:
            return
        tool = _tool_pose_from(self.world, j, p)
        if self.model is None:
            self.model = DoorModel.from_grasp(
                tool.translation, tool.rotation, np.array([GRIP_TO_SPINDLE, 0.0, 0.0])
            )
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
)


def controller_table(
    world: World, tuning: Tuning = TUNING
) -> Mapping[str, Callable[[InstanceDecl], Controller]]:
    """Spec type name -> factory ``f(instance) -> Controller`` bound to ``world``."""

    def factory(cls: type[WorldController]) -> Callable[[InstanceDecl], Controller]:
        return lambda _inst: cls(world, tuning)

    return {cls.__name__: factory(cls) for cls in ALL_TYPES}
