"""The door task's device controllers: the sensor drivers (wrist F/T, laser, odometry,
arm encoders), which publish a reading every period, the threshold detectors, which end
(``done``) or fail when a reading crosses a :class:`~examples.door.base.Tuning` limit, and
the gripper. Each reads its hardware through the :class:`~examples.door.world.World`'s
device layer; the table of every type is :data:`examples.door.controllers.ALL_TYPES`."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from dcagen.runtime import Input, Output
from examples.door.base import FAST, WorldController


# ====================================================================== sensors
class ForceTorque(WorldController):
    """The wrist F/T sensor (tool weight compensated, world axes)."""

    Wrench = Output()
    period = FAST

    def run(self) -> None:
        self._out = self.Wrench  # the port, resolved once (500 Hz)
        self._out.write(self.world.wrench())

    def calc(self) -> None:
        self._out.write(self.world.wrench())


class LaserSensor(WorldController):
    """The five-beam laser on the base's front face."""

    Range = Output()
    period = 0.01

    def run(self) -> None:
        self._out = self.Range  # the port, resolved once
        self._out.write(self.world.laser())

    def calc(self) -> None:
        self._out.write(self.world.laser())


class XR4000Odometry(WorldController):
    Pose = Output()
    period = FAST

    def run(self) -> None:
        self._out = self.Pose  # the port, resolved once (500 Hz)
        self._out.write(self.world.base_pose())

    def calc(self) -> None:
        self._out.write(self.world.base_pose())


class Puma560Joints(WorldController):
    Joints = Output()
    period = FAST

    def run(self) -> None:
        self._out = self.Joints  # the port, resolved once (500 Hz)
        self._out.write(self.world.arm_joints())

    def calc(self) -> None:
        self._out.write(self.world.arm_joints())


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
        fx, fy, fz = np.asarray(w)[:3].tolist()
        self.recent.append(math.hypot(fx, fy, fz))  # np.linalg.norm: ~4 us at 500 Hz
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
