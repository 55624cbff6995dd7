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

The motions before the pull (visual servoing, the approach, the press) are in
:mod:`examples.door.motion`, the shared base (:class:`Tuning`, :class:`VelocityCommand`,
:class:`WorldController`) in :mod:`examples.door.base`; both are re-exported here.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping

import numpy as np
import pinocchio as pin

from dcagen.runtime import Controller, Input, InstanceDecl, Output
from examples.door.base import (
    FAST,
    TUNING,
    FloatArray,
    Tuning,
    VelocityCommand,
    WorldController,
    _sat,
)
from examples.door.control.compliant import Admittance, AdmittanceParams
from examples.door.control.door_model import DoorBelief, DoorModel, PullPace
from examples.door.control.qp import QPWeights, RedundancyQP
from examples.door.motion import (
    LinearTrajectory,
    PressHandle,
    VisualServoing,
    camera_ray,
    door_plane_from_laser,
)
from examples.door.safety import SAFETY_TYPES
from examples.door.world import World
from models.params import HOME_ARM_Q

__all__ = [
    "ALL_TYPES",
    "FAST",
    "TUNING",
    "LinearTrajectory",
    "PressHandle",
    "Tuning",
    "VelocityCommand",
    "VisualServoing",
    "WorldController",
    "_sat",
    "camera_ray",
    "controller_table",
    "door_plane_from_laser",
]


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
        twist = self.saturated(cmd.twist, t.twist_lin_max, t.twist_ang_max)
        self.last_cmd = cmd
        qd = self.qp.solve(np.concatenate((base, arm)), twist, cmd.posture)
        self.BaseVel.write(qd[:3])
        self.ArmVel.write(qd[3:])

    @staticmethod
    def saturated(twist: FloatArray, lin_max: float, ang_max: float) -> FloatArray:
        """``twist`` with its linear and its angular part each scaled down to its limit's
        norm (``_sat`` of each part; the same twist, not a copy, when both are within)."""
        lin, ang = twist[:3], twist[3:]
        n_lin, n_ang = float(lin @ lin) ** 0.5, float(ang @ ang) ** 0.5  # np.linalg.norm: ~4 us each
        if n_lin <= lin_max and n_ang <= ang_max:
            return twist
        return np.concatenate(
            (
                lin if n_lin <= lin_max else lin * (lin_max / n_lin),
                ang if n_ang <= ang_max else ang * (ang_max / n_ang),
            )
        )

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
    """Admittance on the wrist wrench (``control.compliant``): yields to contact forces.

    At a stall -- the contact force over ``hold_trigger`` while the tool (encoders and
    odometry through the kinematics) moved less than ``hold_motion`` in ``hold_window``
    -- it switches to a softer saturation (``hold``: stalls at ``hold_force``) until the
    tool moves again: a door that stopped dead is held at a force the grasp's friction
    carries, over the jam detector's threshold, instead of at the full pull's stall."""

    Wrench = Input()
    Joints = Input()
    Vel = Output()
    period = FAST
    #: N. Near 70 N the pressed lever, carried by the fingers' friction (2 x 40 N x 1.2,
    #: less what holds its spring), slides in them: stick-slip contact spikes of 2 ms to
    #: 127 N (seed 6 of ``examples.door.scenarios.jammed_door_scenarios``).
    hold_trigger: float = 60.0
    #: m in ``hold_window`` s: under 6.7 cm/s, while a pull runs at 0.19-0.3 m/s and the
    #: 15 stiffest-closer standard doors checked (seeds 7, 11, 21, 82, 91, ...) open as before.
    hold_motion: float = 0.002
    hold_window: float = 0.03
    #: N, the held stall: over the jam detector's 50 N (it must still trip), under the slip.
    hold_force: float = 60.0

    @classmethod
    def hold_params(cls, top_speed: float) -> AdmittanceParams:
        """The held saturation: a pull of up to ``top_speed`` stalls at ``hold_force``."""
        return AdmittanceParams(stall_speed=top_speed, knee=cls.hold_force - 10.0, stall_force=cls.hold_force)

    def run(self) -> None:
        # The force saturation is set for the pull's top speed (``twist_lin_max``).
        top = self.tuning.twist_lin_max
        self.adm = Admittance(AdmittanceParams(stall_speed=top))
        self.hold = Admittance(self.hold_params(top))
        self.places: deque[FloatArray] = deque(maxlen=max(2, round(self.hold_window / FAST) + 1))
        self.held = False

    def calc(self) -> None:
        w = self.Wrench.read()
        if w is None:
            return
        wrench = np.asarray(w)
        self.places.append(self.world.tool_pose().translation.copy())
        full = len(self.places) == self.places.maxlen
        travel = float(np.linalg.norm(self.places[-1] - self.places[0]))
        force = float(np.linalg.norm(wrench[:3]))
        held = self.held
        if not held and full and force > self.hold_trigger and travel < self.hold_motion:
            held = True
        elif held and full and travel > 2.0 * self.hold_motion:
            held = False
        if held != self.held:  # the filter's state carries over: no step in the command
            (self.hold if held else self.adm).v = (self.adm if held else self.hold).v.copy()
            self.held = held
        adm = self.hold if held else self.adm
        self.Vel.write(VelocityCommand(adm.step(wrench, FAST)))


def _tool_pose_from(world: World, joints: FloatArray, pose: FloatArray) -> pin.SE3:
    return world.kin.fk(np.concatenate((pose, joints)), "tcp")


class ModelBasedCtrl(WorldController):
    """Pulls along the door's arc as the door model predicts it (``control.door_model``);
    ends when the model says the door is open (``open_angle``). The first hinge estimate
    comes from the host's :class:`DoorBelief` (door plane, spindle, hinge side) and a
    typical spindle-to-hinge distance; the arc refines it. The pull's speed is kept at
    ``pull_rate`` of door under load by :class:`~examples.door.control.door_model.PullPace`
    (the compliant controller's yield and the servos' droop make the tool lag it), at most
    ``twist_lin_max``, where the force-saturated admittance stalls it under the force
    limit. Fails without a belief."""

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
            self.pace = PullPace(cap=self.tuning.twist_lin_max, gain=self.tuning.pace_gain)
        m = self.model
        m.observe(tool.translation)
        angle = m.angle(tool.translation)
        if angle >= self.tuning.open_angle:
            self.Vel.write(VelocityCommand())
            self.done(round(angle, 4))
            return
        t = self.tuning
        ramp = min(1.0, (self.now() - self.t0) / 0.3)
        twist = m.pull_twist(tool.translation, ramp * t.pull_rate)
        # The linear pull at the speed that keeps the door at ``pull_rate`` under load
        # (:class:`PullPace`), at most the pull's top speed.
        dist = max(float(np.linalg.norm(tool.translation[:2] - m.hinge)), 0.1)
        target = ramp * t.pull_rate * dist
        speed = target if ramp < 1.0 else self.pace.speed(self.now(), tool.translation, target, FAST)
        twist[:3] = m.pull_twist(tool.translation, speed / dist)[:3]
        # The tool turns with the door and otherwise keeps its grasp orientation, which
        # keeps the lever pressed (the velocity servos alone would let its spring lift it).
        # The pressed lever's spring loads the fingers, which holds it against sliding
        # towards the lips when a door stops dead (a lever let back to rest, square in
        # the fingers, slides there under the impact and strikes the lips at 260-370 N).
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
