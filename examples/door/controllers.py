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

The sensor drivers, the threshold detectors and the gripper are in
:mod:`examples.door.devices`, the motions before the pull (visual servoing, the approach,
the press) in :mod:`examples.door.motion`, the shared base (:class:`Tuning`, :class:`VelocityCommand`,
:class:`WorldController`) in :mod:`examples.door.base`; both are re-exported here.
"""

from __future__ import annotations

import math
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
from examples.door.devices import (
    DistanceThreshold,
    ForceLimit,
    ForceThreshold,
    ForceTorque,
    GripperControl,
    LaserSensor,
    Puma560Joints,
    XR4000Odometry,
)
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
        # Plain floats: np.linalg.norm of a 3-vector costs ~4 us, math.hypot ~0.1 us.
        x, y, z, a, b, c = twist.tolist()
        n_lin, n_ang = math.hypot(x, y, z), math.hypot(a, b, c)
        if n_lin <= lin_max and n_ang <= ang_max:
            return twist
        lin, ang = twist[:3], twist[3:]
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
        v = self._vel.read()
        self.world.command_base(np.zeros(3) if v is None else v)
        self._odometry.write(self.world.base_pose())

    def run(self) -> None:
        self._vel, self._odometry = self.Vel, self.Odometry  # the ports, resolved once (500 Hz)
        self._odometry.write(self.world.base_pose())

    def stop(self) -> None:
        self.world.command_base(np.zeros(3))


class Puma560Ctrl(WorldController):
    """The arm's joint-velocity servo: commands the joint actuators, reports the joints."""

    Vel = Input()
    Joints = Output()
    period = FAST

    def run(self) -> None:
        self._vel, self._joints = self.Vel, self.Joints  # the ports, resolved once (500 Hz)
        self._joints.write(self.world.arm_joints())

    def calc(self) -> None:
        v = self._vel.read()
        self.world.command_arm(np.zeros(6) if v is None else v)
        self._joints.write(self.world.arm_joints())

    def stop(self) -> None:
        self.world.command_arm(np.zeros(6))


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
        self.places: deque[tuple[float, ...]] = deque(maxlen=max(2, round(self.hold_window / FAST) + 1))
        self.held = False

    def calc(self) -> None:
        w = self.Wrench.read()
        if w is None:
            return
        wrench = np.asarray(w)
        # Plain floats: cheaper at 500 Hz than copied arrays and np.linalg.norm.
        self.places.append(tuple(self.world.tool_pose().translation.tolist()))
        full = len(self.places) == self.places.maxlen
        (x0, y0, z0), (x1, y1, z1) = self.places[0], self.places[-1]
        travel = math.hypot(x1 - x0, y1 - y0, z1 - z0)
        fx, fy, fz = wrench[:3].tolist()
        force = math.hypot(fx, fy, fz)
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
        now = self.now()
        ramp = min(1.0, (now - self.t0) / 0.3)
        rate = ramp * t.pull_rate
        # The linear pull at the speed that keeps the door at ``pull_rate`` under load
        # (:class:`PullPace`), at most the pull's top speed; the tool's turn is the door's
        # at ``rate`` (the model's twist at that rate, whatever the pace adds).
        hx, hy = m.hinge.tolist()
        dist = max(math.hypot(float(tool.translation[0]) - hx, float(tool.translation[1]) - hy), 0.1)
        target = rate * dist
        speed = target if ramp < 1.0 else self.pace.speed(now, tool.translation, target, FAST)
        twist = m.pull_twist(tool.translation, speed / dist)
        twist[5] = m.sign * rate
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
        # One new command (``VelocityCommand.__add__`` would make a command and two arrays
        # per input): the first two inputs summed into new arrays, a third added in place;
        # the inputs are left untouched.
        given: list[VelocityCommand] = []
        for port in (self.In1, self.In2, self.In3):
            v = port.read() if port.fed else None
            if v is not None:
                given.append(v)
        if not given:
            self.Out.write(VelocityCommand())
            return
        if len(given) == 1:
            twist, posture = given[0].twist.copy(), given[0].posture.copy()
        else:
            twist, posture = given[0].twist + given[1].twist, given[0].posture + given[1].posture
            for v in given[2:]:
                twist += v.twist
                posture += v.posture
        self.Out.write(VelocityCommand(twist, posture))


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
