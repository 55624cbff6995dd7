"""The door task's failure detectors and recovery motions (``door_opening_robust.dca``).

What can go wrong, and the controller that notices it (each *fails* with a reason that
says what it saw, so the spec's algebra decides what happens next):

* :class:`GraspMonitor` — the grasp: the fingers closed on nothing, or the lever slipped
  out of them (the finger opening left the width it settled at) while pressing or pulling;
* :class:`LatchMonitor` — the latch: the pull has gone on for ``latch_timeout`` and the
  tool (so the door) has not moved: the handle did not release the latch;
* :class:`JamMonitor` — a jammed door: the wrist force stays above ``jam_force`` while the
  tool stands still (a door that moves yields; one that is stuck only pushes back);
* :class:`RetryBudget` — the bounded retry: ends ✓ while attempts are left (one per
  start), fails when they are used up;
* :class:`Deadline` — the time budget: fails when the task has run too long for the
  safe stop to fit in the time left.

And the motions that end a failure safely:

* :class:`Settled` — ends once the tool is at rest, while the compliant controller alone
  lets the door take back what it stored (before the gripper opens);
* :class:`Retract` — backs the tool off along its approach axis (after the gripper opened);
* :class:`Halt` — commands nothing (the motion controller holds the robot still), waits
  until the encoders and odometry show the robot at rest, then fails: the task was given
  up and the robot is safe. It is the spec's last word on a failure, so the root ends ✗
  with its reason.

Like every controller of the door task, these read only the robot's own sensors through
the :class:`~examples.door.world.World` device layer (finger encoders, joint encoders,
odometry, the F/T through a port), never a door parameter or ground truth. Their design
numbers are in :class:`SafetyTuning`. They do not import :mod:`examples.door.controllers`
(which registers them in its ``ALL_TYPES``), so the import goes one way.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from dcagen.runtime import Controller, Input, Output
from examples.door.world import World

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SafetyTuning:
    """Design numbers of the failure detectors and recovery motions (SI units)."""

    #: Per-finger opening below which the fingers hold nothing (a lever is far thicker).
    empty_opening: float = 0.004
    #: The grasp is lost when the fingers open this much wider than the width they settled
    #: at. The pull holds the lever pressed while its spring turns it back towards rest
    #: in the fingers, so it lies across them and spreads them: by 6-9 mm at 30 deg of
    #: door, by 12-13 mm near 70 deg against the stiffest closers (55-62 N), where a
    #: tighter bound gave up grasps that held. A lever that slips out closes the fingers
    #: (``empty_opening``); fingers forced open go to the full 45 mm.
    grasp_slip: float = 0.02
    #: Consecutive 10 ms readings that must agree before the grasp counts as lost.
    grasp_ticks: int = 3
    #: Pulling time within which the door must have moved (s), whatever the force; the pull
    #: ramps up in 0.3 s and a free door moves the tool by centimetres within a second.
    latch_timeout: float = 2.5
    #: Tool travel (from its position when the pull began) that counts as the door moving.
    latch_motion: float = 0.02
    #: Wrist force (N) above which a door that has not moved is latched: an unlatched one
    #: starts to move at its closer preload plus friction, at most ~26 N at the handle for
    #: the stiffest sampled door ((24 N m/rad x 0.6 rad + 5 N m) / 0.75 m).
    latch_force: float = 40.0
    latch_window: float = 0.05  #: s, the force's mean
    #: Wrist force (N, mean over ``jam_window``) above which a tool that stands still is
    #: pushing against a stuck door. A door that moves, even one that creeps open against
    #: a stiff (or tilted) closer, keeps the tool moving (``jam_motion``); against a stuck
    #: one the force-saturated admittance (``control.compliant``) stalls the pull at
    #: 58-72 N (pulls of 0.19-0.3 m/s) within ~0.1 s of the impact, and the compliant
    #: controller's hold (``CompliantCtrl.hold_force``) then keeps it at 55-60 N, so the
    #: detector trips on that stall, under the held force and well below the 90 N limit.
    jam_force: float = 50.0
    jam_window: float = 0.1  #: s, the force's mean
    #: Net tool travel over ``jam_still`` below which the tool counts as standing still (m):
    #: under 2 cm/s, while a door that creeps open against a stiff closer still makes more.
    #: The window is short because at a stall the lever slides in the fingers until their
    #: lips catch it (a 270 N spike ~0.12 s after the impact, seed 8 of
    #: ``examples.door.scenarios.jammed_door_scenarios`` with 0.2 s windows).
    jam_motion: float = 0.002
    jam_still: float = 0.1  #: s
    #: Tool rotation over ``jam_still`` below which it counts as standing still (rad): the
    #: press turns the tool about the lever's spindle, a few cm away, so a lever pressed
    #: slowly against its spring moves the tool by less than ``jam_motion`` while it turns
    #: at 0.25 rad/s (0.025 rad in 0.1 s); against the lever's stop the turn stalls. A
    #: stalled pull still turns the tool by up to ~0.01 rad in 0.1 s (its wrist yields to
    #: the chatter of the contact), which must not hold the trip back.
    jam_turn: float = 0.014
    #: How far ``Retract`` backs the tool off (m): far enough that the wrist camera sees the
    #: whole lever again for the next approach.
    retract_distance: float = 0.3
    retract_speed: float = 0.06  #: m/s (slow: a finger that meets the lever must not strike it)
    retract_timeout: float = 8.0  #: ``Retract`` ends after this even if blocked (s)
    retract_damping: float = 300.0  #: its admittance, N per m/s
    retract_deadband: float = 3.0  #: N: F/T noise and the tool-weight compensation's error
    #: ``Settled``: the tool is at rest when it moved less than this over the window (m).
    settle_motion: float = 0.003
    settle_window: float = 0.3  #: s
    #: s; a door still swinging shut by then is let go of. Long enough for a door jammed
    #: at 55 deg to swing back under a soft closer with the tool yielding (~4 cm/s,
    #: ~20 s): one let go of while it swings shut springs its lever into the opening
    #: fingers' lips (110-230 N; seeds 3 and 8 of
    #: ``examples.door.scenarios.jammed_door_scenarios`` with 8 s).
    settle_timeout: float = 25.0
    #: ``Halt``: the robot is at rest when every joint rate is below these for ``rest_time``.
    rest_joint_rate: float = 0.02  #: rad/s (arm), m/s and rad/s (base)
    rest_time: float = 0.2
    halt_timeout: float = 3.0  #: s; ``Halt`` reports a robot that will not come to rest


SAFETY = SafetyTuning()


def _force(wrench: Any) -> float:
    """The force's magnitude (N) of a wrench (force first): plain floats, where
    ``np.linalg.norm`` of a 3-vector costs ~4 us at the control rate."""
    fx, fy, fz = np.asarray(wrench)[:3].tolist()
    return math.hypot(fx, fy, fz)


#: Period of the safety controllers (100 Hz: a human-scale reaction, 10 ms).
PERIOD = 0.01


class SafetyController(Controller):
    """A safety controller bound to the simulated hardware (like the door controllers)."""

    period = PERIOD

    def __init__(self, world: World, *_tuning: Any) -> None:
        # ``controller_table`` passes the door controllers' Tuning too; these have their own.
        self.world = world
        self.safety = SAFETY


def _int_arg(params: dict[str, str], name: str, default: int) -> int:
    raw = params.get(name, str(default)).strip('"')
    try:
        return int(raw)
    except ValueError as exc:
        raise ValueError(f"{name} must be an integer, got {raw!r}") from exc


class RetryBudget(SafetyController):
    """Ends ✓ on its first tick while attempts are left (the instance's ``attempts``
    argument, default 2), counting one per start; fails once they are used up.

    The count lives across starts (``init`` runs once per episode, ``run`` per start):
    in ``budget :; (attempt ; recover)`` it is what bounds the recurrence."""

    def init(self) -> None:
        self.attempts = _int_arg(self.params, "attempts", 2)
        self.started = 0

    def run(self) -> None:
        self.started += 1

    def calc(self) -> None:
        if self.started > self.attempts:
            self.fail(f"gave up after {self.attempts} failed attempts")
        else:
            self.done(self.started)


class Deadline(SafetyController):
    """The task's time budget: fails once ``seconds`` (the instance's argument, default
    45) have passed since its start. Beside the task (``task # deadline``) it ends an
    attempt that is still going when the budget is spent, so the safe stop (typically
    5-10 s: the door swings back with the tool yielding, the gripper opens, the tool
    backs off) begins while there is time for it; without it a second attempt that runs
    late is cut off by the episode's end instead of ending through the spec."""

    def init(self) -> None:
        raw = self.params.get("seconds", "45").strip('"')
        try:
            self.limit = float(raw)
        except ValueError as exc:
            raise ValueError(f"Deadline: seconds must be a number, got {raw!r}") from exc
        if self.limit <= 0.0:
            raise ValueError(f"Deadline: seconds must be > 0, got {self.limit!r}")

    def run(self) -> None:
        self.t0 = self.now()

    def calc(self) -> None:
        if self.now() - self.t0 >= self.limit:
            self.fail(f"time budget used up: the task has run {self.limit:.0f} s")


class GraspMonitor(SafetyController):
    """Watches the grasp from the finger encoders while the handle is pressed and pulled.

    Fails at once if the fingers closed on nothing (opening below ``empty_opening``);
    otherwise the opening it sees first is the lever's width, and it fails when, for
    ``grasp_ticks`` readings, the fingers have closed below ``empty_opening`` (the lever
    slipped out) or opened ``grasp_slip`` wider than that width (they were forced open).
    Never ends otherwise."""

    def run(self) -> None:
        self.width: float | None = None
        self.off = 0

    def calc(self) -> None:
        s = self.safety
        x = self.world.finger_opening()
        if self.width is None:
            if x < s.empty_opening:
                self.fail(f"lost grasp: the fingers closed on nothing (opening {x * 1e3:.1f} mm)")
                return
            self.width = x
            return
        lost = x < s.empty_opening or x > self.width + s.grasp_slip
        self.off = self.off + 1 if lost else 0
        if self.off >= s.grasp_ticks:
            self.fail(f"lost grasp: the finger opening went from {self.width * 1e3:.1f} to {x * 1e3:.1f} mm")


class LatchMonitor(SafetyController):
    """Runs beside the pull: fails while the tool (encoders + odometry through the
    kinematics) has not yet moved ``latch_motion`` from where the pull began, if the
    wrist force (input ``In``, mean over ``latch_window``) passes ``latch_force`` — more
    than any unlatched door needs to start moving — or the pull has gone on for
    ``latch_timeout``: the door is still latched. Once the door has moved it only idles."""

    In = Input(doc="Wrench")

    def run(self) -> None:
        self.t0 = self.now()
        self.p0 = self.world.tool_pose().translation.copy()
        self.moved = False
        self.forces: deque[float] = deque(maxlen=max(1, round(self.safety.latch_window / PERIOD)))

    def calc(self) -> None:
        if self.moved:
            return
        s = self.safety
        w = self.In.read()
        if w is not None:
            self.forces.append(_force(w))
        travel = float(np.linalg.norm(self.world.tool_pose().translation - self.p0))
        full = len(self.forces) == self.forces.maxlen
        force = sum(self.forces) / len(self.forces) if self.forces else 0.0
        if travel >= s.latch_motion:
            self.moved = True
        elif (full and force > s.latch_force) or self.now() - self.t0 >= s.latch_timeout:
            self.fail(
                f"latch did not release: the door did not move ({travel * 1e3:.0f} mm in "
                f"{self.now() - self.t0:.1f} s of pulling, {force:.0f} N at the wrist)"
            )


class JamMonitor(SafetyController):
    """Fails when the wrist force, averaged over ``jam_window``, is above ``jam_force``
    while the tool moved less than ``jam_motion`` and turned less than ``jam_turn`` in
    the last ``jam_still``: the robot is
    pushing or pulling against something that does not give (a jammed door, a stuck
    latch). Input ``In``: the wrench (world axes)."""

    In = Input(doc="Wrench")

    def run(self) -> None:
        s = self.safety
        self.forces: deque[float] = deque(maxlen=max(1, round(s.jam_window / PERIOD)))
        self.places: deque[pin.SE3] = deque(maxlen=max(2, round(s.jam_still / PERIOD)))

    def calc(self) -> None:
        w = self.In.read()
        if w is None:
            return
        s = self.safety
        self.forces.append(_force(w))
        self.places.append(self.world.tool_pose())
        if len(self.places) < (self.places.maxlen or 1):
            return
        mean = sum(self.forces) / len(self.forces)
        if mean <= s.jam_force:  # the usual case: no need for the tool's motion
            return
        first, last = self.places[0], self.places[-1]
        travel = float(np.linalg.norm(last.translation - first.translation))
        turn = float(np.linalg.norm(pin.log3(last.rotation @ first.rotation.T)))
        if mean > s.jam_force and travel < s.jam_motion and turn < s.jam_turn:
            self.fail(
                f"door jammed: {mean:.0f} N at the wrist with the tool standing still (it moved "
                f"{travel * 1e3:.1f} mm and turned {np.rad2deg(turn):.1f} deg in {s.jam_still:.1f} s)"
            )


def _sat(v: FloatArray, limit: float) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)


def level(rotation: FloatArray) -> FloatArray:
    """``rotation`` turned about its own z axis until its x axis is horizontal (y up): the
    gripper's approach pose (the fingers above and below a lever at rest), undoing the
    press's turn. A z axis that points straight up or down is returned unchanged."""
    z = rotation[:, 2]
    x = np.cross(np.array([0.0, 0.0, 1.0]), z)
    n = float(np.linalg.norm(x))
    if n < 1e-6:
        return rotation.copy()
    x /= n
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class Retract(SafetyController):
    """Backs the tool off by ``retract_distance`` along its approach axis (tool -z, as it
    was when the retraction began), turning it level (:func:`level`: the wrist camera
    sees a lever at rest as the approach expects it), and yields to contact: an
    admittance on the wrist F/T (read as its own sensor, 30 ms mean) adds ``F / D`` to
    the motion, so a lever that springs back against a finger, or a lip that catches it,
    pushes the tool aside instead of being dragged (the force stalls near
    ``retract_damping * retract_speed``). Ends when it is there, or after
    ``retract_timeout`` if something holds it. Output ``Vel``: a motion command."""

    Vel = Output(doc="VelocityCommand")
    period = 0.002  #: the admittance needs the control rate

    def run(self) -> None:
        # The motion command type lives with the door controllers, which import this
        # module to register its types: imported here, at use, to keep the import one-way.
        from examples.door.controllers import VelocityCommand

        self.command = VelocityCommand
        tool = self.world.tool_pose()
        self.r0 = level(tool.rotation)
        self.goal = tool.translation - self.safety.retract_distance * tool.rotation[:, 2]
        self.t0 = self.now()
        self.wrench: deque[FloatArray] = deque(maxlen=15)
        self.Vel.write(VelocityCommand())

    def calc(self) -> None:
        s = self.safety
        tool = self.world.tool_pose()
        self.wrench.append(np.asarray(self.world.wrench()[:3], dtype=float))
        force = np.mean(self.wrench, axis=0)
        magnitude = float(np.linalg.norm(force))
        yielding = (
            force * (max(0.0, magnitude - s.retract_deadband) / (magnitude * s.retract_damping))
            if magnitude > 0.0
            else np.zeros(3)
        )
        e_p = self.goal - tool.translation
        e_r = pin.log3(self.r0 @ tool.rotation.T)
        there = float(np.linalg.norm(e_p)) < 0.005 and float(np.linalg.norm(e_r)) < 0.05
        if there or self.now() - self.t0 > s.retract_timeout:
            self.Vel.write(self.command())
            self.done(round(float(np.linalg.norm(e_p)), 4))
            return
        self.Vel.write(self.command(np.r_[_sat(3.0 * e_p, s.retract_speed) + yielding, _sat(2.0 * e_r, 0.5)]))

    def stop(self) -> None:
        self.Vel.write(self.command())


class Settled(SafetyController):
    """Ends when the tool has come to rest: it moved less than ``settle_motion`` over the
    last ``settle_window`` (encoders + odometry through the kinematics). Beside the
    compliant controller alone (``yielding # settle``) it waits until a door that was
    being pulled has let go of the stored force — a half-open door swung back under its
    closer, a stalled pull relaxed — before the gripper opens; ends anyway after
    ``settle_timeout``."""

    def run(self) -> None:
        self.t0 = self.now()
        n = max(2, round(self.safety.settle_window / PERIOD))
        self.places: deque[FloatArray] = deque(maxlen=n)

    def calc(self) -> None:
        s = self.safety
        self.places.append(self.world.tool_pose().translation.copy())
        travel = float(np.linalg.norm(self.places[-1] - self.places[0]))
        if len(self.places) == self.places.maxlen and travel < s.settle_motion:
            self.done(round(self.now() - self.t0, 3))
        elif self.now() - self.t0 > s.settle_timeout:
            self.done(round(self.now() - self.t0, 3))


class Halt(SafetyController):
    """The end of a failure path: commands no motion, waits until the robot is at rest
    (every base and arm rate from odometry and encoders below ``rest_joint_rate`` for
    ``rest_time``) and then fails — the task was given up, the robot stopped. Fails
    saying so also if the robot is not at rest within ``halt_timeout``."""

    def run(self) -> None:
        self.t0 = self.now()
        self.last: FloatArray | None = None
        self.still = 0.0

    def calc(self) -> None:
        s = self.safety
        q = np.concatenate((self.world.base_pose(), self.world.arm_joints()))
        if self.last is not None:
            rate = float(np.max(np.abs(q - self.last))) / PERIOD
            self.still = self.still + PERIOD if rate < s.rest_joint_rate else 0.0
        self.last = q
        if self.still >= s.rest_time:
            self.fail("task abandoned: gripper open, tool backed off, robot at rest")
        elif self.now() - self.t0 > s.halt_timeout:
            self.fail(f"task abandoned: the robot did not come to rest within {s.halt_timeout:.0f} s")


#: The types ``examples.door.controllers.ALL_TYPES`` registers. Typed loosely on purpose:
#: they share the door controllers' constructor ``(world, tuning)`` without subclassing
#: ``WorldController`` (that would make the import go both ways).
SAFETY_TYPES: tuple[type[Any], ...] = (
    RetryBudget,
    Deadline,
    GraspMonitor,
    LatchMonitor,
    JamMonitor,
    Retract,
    Settled,
    Halt,
)
