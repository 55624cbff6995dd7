"""The compliant controller: admittance on the measured wrist wrench, built in CasADi.

``v_next = v + (dt / tau) * (sat(deadband(w - w_ref) / D) - v)``: the tool yields to the
contact wrench ``w`` (world axes, the environment on the gripper) with damping ``D``
(N per m/s, N m per rad/s), through a deadband that ignores sensor noise and the
quasi-static errors of the tool-weight compensation, and a first-order filter of time
constant ``tau`` (the admittance's virtual inertia). Added to the model-based pull, it
bounds the contact force: the pull stalls where ``|F| = D |v_pull|``, so the steady force
against an immovable door is ``D`` times the pull speed (``tests/door`` checks this).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class AdmittanceParams:
    damping: tuple[float, ...] = (400.0, 400.0, 400.0, 10.0, 10.0, 10.0)
    #: The torque deadband exceeds the handle's spring (1.4 N m pressed): the admittance must
    #: not let the lever spring back and re-latch the door.
    deadband: tuple[float, ...] = (2.0, 2.0, 2.0, 2.5, 2.5, 2.5)
    v_max: tuple[float, ...] = (0.25, 0.25, 0.25, 0.6, 0.6, 0.6)
    tau: float = 0.03


def admittance_function(p: AdmittanceParams) -> ca.Function:
    """CasADi ``adm(w[6], w_ref[6], v[6], dt) -> v_next[6]`` (see the module docs)."""
    w = ca.SX.sym("w", 6)
    w_ref = ca.SX.sym("w_ref", 6)
    v = ca.SX.sym("v", 6)
    dt = ca.SX.sym("dt")
    e = w - w_ref
    db = ca.DM(p.deadband)
    shrunk = ca.sign(e) * ca.fmax(ca.fabs(e) - db, 0)
    target = shrunk / ca.DM(p.damping)
    vmax = ca.DM(p.v_max)
    target = ca.fmin(ca.fmax(target, -vmax), vmax)
    alpha = ca.fmin(dt / p.tau, 1)
    v_next = v + alpha * (target - v)
    return ca.Function("admittance", [w, w_ref, v, dt], [v_next], ["w", "w_ref", "v", "dt"], ["v_next"])


class Admittance:
    """Stateful wrapper: ``step(wrench, dt) -> twist`` (6, world axes)."""

    def __init__(self, params: AdmittanceParams | None = None) -> None:
        self.params = params or AdmittanceParams()
        self.fn = admittance_function(self.params)
        self.v = np.zeros(6)
        self.w_ref = np.zeros(6)

    def reset(self) -> None:
        self.v = np.zeros(6)

    def step(self, wrench: FloatArray, dt: float) -> FloatArray:
        self.v = np.asarray(self.fn(wrench, self.w_ref, self.v, dt), dtype=float).reshape(6)
        return self.v
