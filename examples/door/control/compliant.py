"""The compliant controller: admittance on the measured wrist wrench, built in CasADi.

``v_next = v + (dt / tau) * (target(w - w_ref) - v)``: the tool yields to the contact
wrench ``w`` (world axes, the environment on the gripper) through a first-order filter
of time constant ``tau`` (the admittance's virtual inertia).

* Torques: per axis, ``deadband(m) / D`` clipped to ``v_max`` (``D`` in N m per rad/s).
* Forces, along the force: ``(|f| - deadband) / D`` (N per m/s) -- the deadband ignores
  sensor noise and the quasi-static errors of the tool-weight compensation -- and, past
  ``knee``, a yield that grows faster so that it reaches ``stall_speed`` at
  ``stall_force``; clipped to ``v_max_lin``. Added to the model-based pull (at most
  ``stall_speed``), it *saturates the contact force*: the pull stalls where the yield
  cancels it, at or under ``stall_force`` against an immovable door whatever the pull's
  speed, while a door that needs less than the knee is pulled with the plain damping.

At a stall (the tool still under a force over the knee) ``CompliantCtrl`` switches to a
second, softer law of the same form (``CompliantCtrl.hold_params``: the full pull stalls
at ~60 N): near 70 N the pressed lever slides in the fingers, whose friction carries the
pull, and its stick-slip makes 2 ms contact spikes over the force limit.

``tests/door`` checks the plain law, the stall and the hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

from examples.door.control.native import compiled
from examples.door.control.numeric import NumpyFunction

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class AdmittanceParams:
    #: Damping (N per m/s x3 -- the first is used along the force --, N m per rad/s x3).
    damping: tuple[float, ...] = (400.0, 400.0, 400.0, 10.0, 10.0, 10.0)
    #: The torque deadband exceeds the handle's spring (1.4 N m pressed): the admittance must
    #: not let the lever spring back and re-latch the door.
    deadband: tuple[float, ...] = (2.0, 2.0, 2.0, 2.5, 2.5, 2.5)
    #: Torque rates are clipped per axis (rad/s); the first three are unused (``v_max_lin``).
    v_max: tuple[float, ...] = (0.25, 0.25, 0.25, 0.6, 0.6, 0.6)
    #: The filter's time constant (s): short, so that the yield answers the force spikes of
    #: a door that stops dead within a few ms (0.03 s let a stall's chatter reach 91-93 N).
    tau: float = 0.015
    #: Force (N) from which the yield grows faster than ``1/D``: above what the doors of the
    #: standard family need at 70 deg (``models.scene.required_pull_force``: 99 % under 67 N,
    #: seeds 0-99 at most 64 N), so a stiff closer is pulled with the plain damping. (At
    #: 55 N the pull slowed under 2 cm/s near 60 deg against 21-24 N m/rad closers and the
    #: stall detector ended it.)
    knee: float = 62.0
    #: The contact force (N) at which the yield reaches ``stall_speed``. With the velocity
    #: servos' droop under load (~0.07 m/s at 60 N) a pull at its top speed stalls at 66-72 N
    #: against a door that does not move: over what the stiff doors need, under the 90 N
    #: force limit by the contact's chatter (+-10-15 N) when a door stops mid-swing.
    stall_force: float = 76.0
    #: The pull's top speed (m/s; ``Tuning.twist_lin_max``, passed by the controller).
    stall_speed: float = 0.3
    v_max_lin: float = 0.45  #: the yield's cap (m/s), above ``stall_speed``

    def __post_init__(self) -> None:
        plain = (self.stall_force - self.deadband[0]) / self.damping[0]
        if not 0.0 < self.knee < self.stall_force or plain >= self.stall_speed:
            raise ValueError(
                "AdmittanceParams: need 0 < knee < stall_force and the plain damping's yield at "
                f"stall_force ({plain:.3f} m/s) below stall_speed ({self.stall_speed} m/s)"
            )

    @property
    def knee_gain(self) -> float:
        """Extra yield per newton past the knee (m/s per N): reaches ``stall_speed`` at ``stall_force``."""
        plain = (self.stall_force - self.deadband[0]) / self.damping[0]
        return (self.stall_speed - plain) / (self.stall_force - self.knee)

    def yield_speed(self, force: float) -> float:
        """The steady yield (m/s) along a contact force of ``force`` N (the law above, in numpy)."""
        s = (
            max(force - self.deadband[0], 0.0) / self.damping[0]
            + max(force - self.knee, 0.0) * self.knee_gain
        )
        return min(s, self.v_max_lin)


def admittance_function(p: AdmittanceParams) -> ca.Function:
    """CasADi ``adm(w[6], w_ref[6], v[6], dt) -> v_next[6]`` (see the module docs)."""
    w = ca.SX.sym("w", 6)
    w_ref = ca.SX.sym("w_ref", 6)
    v = ca.SX.sym("v", 6)
    dt = ca.SX.sym("dt")
    e = w - w_ref
    f = e[:3]
    n = ca.norm_2(f)
    speed = ca.fmax(n - p.deadband[0], 0) / p.damping[0] + ca.fmax(n - p.knee, 0) * p.knee_gain
    speed = ca.fmin(speed, p.v_max_lin)
    lin = f * (speed / ca.fmax(n, 1e-9))
    m = e[3:]
    db = ca.DM(p.deadband[3:])
    shrunk = ca.sign(m) * ca.fmax(ca.fabs(m) - db, 0)
    vmax = ca.DM(p.v_max[3:])
    ang = ca.fmin(ca.fmax(shrunk / ca.DM(p.damping[3:]), -vmax), vmax)
    target = ca.vertcat(lin, ang)
    alpha = ca.fmin(dt / p.tau, 1)
    v_next = v + alpha * (target - v)
    return ca.Function("admittance", [w, w_ref, v, dt], [v_next], ["w", "w_ref", "v", "dt"], ["v_next"])


class Admittance:
    """Stateful wrapper: ``step(wrench, dt) -> twist`` (6, world axes)."""

    def __init__(self, params: AdmittanceParams | None = None) -> None:
        self.params = params or AdmittanceParams()
        # Machine code (``control.native``), called without the DM conversion at 500 Hz.
        self.fn = NumpyFunction(compiled(admittance_function(self.params)))
        self.v = np.zeros(6)
        self.w_ref = np.zeros(6)

    def reset(self) -> None:
        self.v = np.zeros(6)

    def step(self, wrench: FloatArray, dt: float) -> FloatArray:
        (self.v,) = self.fn(wrench, self.w_ref, self.v, dt)
        return self.v
