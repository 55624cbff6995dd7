"""Redundancy resolution of base + arm as a QP, with CasADi's conic interface.

Decision variable: ``qd`` (9: base ẋ, ẏ in world axes, yaw rate, then the six joint
rates). Given the configuration ``q``, a commanded tool twist ``v`` (6, world axes,
linear first) and a preferred joint-space velocity ``qd_pref`` (configuration control):

    min  || J(q) qd - v ||²_W  +  λ ||qd||²  +  μ || qd - qd_pref ||²
    s.t. max(-qd_max, k (q_min - q))  <=  qd  <=  min(qd_max, k (q_max - q))

The bounds are the velocity limits tightened near the joint limits (they reach zero at
the limit, so the joints slow down as they approach it and never cross it at rate k).
The matrices are one CasADi ``Function`` of (q, v, qd_pref); the QP is solved by a conic
plugin. Which plugin: :data:`VALIDATED_SOLVERS` are those whose answers were checked
(:func:`box_qp_kkt_error` against the optimality conditions, and against least squares
on unconstrained problems) in ``tests/door/test_qp_solver_validation.py``; the table of
every plugin is ``python -m benchmarks.bench_qp_solvers``. On this problem class CasADi
3.8.2's ``osqp``, ``qrqp`` and ``proxqp`` at default tolerances report success on answers
that violate the KKT conditions by O(1); ``daqp`` and ``qpoases`` are exact to round-off.
The default is ``daqp``. The hot path (:meth:`RedundancyQP.solve`) is one Function
of matrices, solve and check, compiled to machine code (``control.native``) where the
plugin has C code generation (daqp), with the same answers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, TypeVar

import casadi as ca
import numpy as np
import numpy.typing as npt

from examples.door.control.kinematics import symbolic_chain
from examples.door.control.native import compiled
from examples.door.control.numeric import NumpyFunction
from models.kinematics import build_model

FloatArray = npt.NDArray[np.float64]

#: Conic plugins whose answers were checked on this problem class (see the module docs).
VALIDATED_SOLVERS: tuple[str, ...] = ("daqp", "qpoases")
DEFAULT_SOLVER = "daqp"
#: Plugins CasADi generates C for (the others run on its virtual machine).
CODEGEN_SOLVERS: tuple[str, ...] = ("daqp",)


def solver_options(name: str) -> dict[str, Any]:
    """Quiet options for a conic plugin; ``error_on_fail`` off so we read ``success`` ourselves."""
    opts: dict[str, Any] = {"error_on_fail": False}
    if name == "qpoases":
        opts["printLevel"] = "none"
    elif name == "osqp":
        opts["osqp"] = {"verbose": False}
    elif name == "highs":
        opts["highs"] = {"output_flag": False}
    elif name == "qrqp":
        opts.update(print_iter=False, print_header=False, print_info=False)
    return opts


def box_qp_solver(name: str, n: int) -> ca.Function:
    """A conic solver for ``min ½xᵀHx + gᵀx, lb <= x <= ub`` with dense H (n x n), no A rows."""
    if not ca.has_conic(name):
        raise ValueError(
            f"CasADi has no conic plugin {name!r} here; validated ones: {', '.join(VALIDATED_SOLVERS)}"
        )
    return ca.conic(
        f"qp_{name}", name, {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity(0, n)}, solver_options(name)
    )


def box_qp_kkt_error(
    h: FloatArray, g: FloatArray, lb: FloatArray, ub: FloatArray, x: FloatArray, active_tol: float = 1e-7
) -> float:
    """Largest violation of the box-QP optimality conditions at ``x`` (0 at the exact optimum).

    Feasibility (lb <= x <= ub) and stationarity of the projected gradient: the gradient
    ``Hx + g`` vanishes on free variables, is >= 0 at a lower bound and <= 0 at an upper one.
    For a convex QP these are necessary and sufficient, so this is an independent check.
    """
    grad = h @ x + g
    err = float(max(np.max(lb - x, initial=0.0), np.max(x - ub, initial=0.0)))
    at_lo = x <= lb + active_tol
    at_hi = x >= ub - active_tol
    free = ~(at_lo | at_hi)
    if free.any():
        err = max(err, float(np.max(np.abs(grad[free]))))
    if at_lo.any():
        err = max(err, float(np.max(np.maximum(0.0, -grad[at_lo]))))
    if at_hi.any():
        err = max(err, float(np.max(np.maximum(0.0, grad[at_hi]))))
    return err


#: How far (per joint, rad/s or m/s) the plugin's answer may lie outside the bounds and
#: still count as a solution (it is clamped onto them).
ANSWER_TOLERANCE = 1e-6


Sym = TypeVar("Sym", ca.SX, ca.MX)


def non_finite(x: Sym) -> Sym:
    """How many entries of the column ``x`` are NaN or infinite, as an expression (a NaN
    fails every comparison; ``x - x`` would be simplified away to zero)."""
    return x.numel() - ca.sum1(ca.le(ca.fabs(x), np.finfo(float).max))


def answer_guard(n: int) -> ca.Function:
    """``guard(x, lb, ub) -> (qd, err)``: the plugin's answer ``x`` clamped onto the bounds,
    and how far it was outside them (the largest per-joint distance), plus one for each
    entry of ``x`` that is not finite (C's ``fmax`` drops a NaN, so the clamp alone would
    hide one). ``err <= ANSWER_TOLERANCE`` is a solution; anything else a failed solve."""
    x, lb, ub = ca.SX.sym("x", n), ca.SX.sym("lb", n), ca.SX.sym("ub", n)
    qd = ca.fmin(ca.fmax(x, lb), ub)
    err = ca.mmax(ca.fabs(qd - x)) + non_finite(x)
    return ca.Function("rr_guard", [x, lb, ub], [qd, err], ["x", "lb", "ub"], ["qd", "err"])


@dataclass(frozen=True)
class QPWeights:
    """Weights of the redundancy-resolution QP."""

    task: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)  #: W: linear, angular rows
    #: λ and μ are small: they regularise near singularities and choose among the
    #: redundant solutions, and must not eat into the tracking (larger values lose
    #: a third of a small linear twist next to a large angular one).
    damping: float = 1e-4  #: λ
    posture: float = 1e-3  #: μ
    limit_gain: float = 5.0  #: k (1/s): joint-limit-aware bounds
    #: How far inside the joint limits the bounds already reach zero (rad).
    limit_margin: float = 0.05


@dataclass
class QPStats:
    solves: int = 0
    failures: int = 0
    solve_times: list[float] = field(default_factory=list)


class RedundancyQP:
    """The redundancy-resolution QP for the TCP (see the module docs). Not thread-safe."""

    def __init__(
        self, weights: QPWeights | None = None, solver: str = DEFAULT_SOLVER, frame: str = "tcp"
    ) -> None:
        self.weights = weights or QPWeights()
        model = build_model()
        self.nq = model.nq
        w = self.weights
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", 6)
        qd_pref = ca.SX.sym("qd_pref", self.nq)
        _, _, jac = symbolic_chain(model, frame, q)
        wm = ca.diag(ca.DM(w.task))
        eye = ca.DM.eye(self.nq)
        h = 2.0 * (jac.T @ wm @ jac + (w.damping + w.posture) * eye)
        g = -2.0 * (jac.T @ wm @ v + w.posture * qd_pref)
        vmax = np.asarray(model.velocityLimit, dtype=float)
        qmin = np.asarray(model.lowerPositionLimit, dtype=float) + w.limit_margin
        qmax = np.asarray(model.upperPositionLimit, dtype=float) - w.limit_margin
        lb = ca.fmax(-vmax, w.limit_gain * (qmin - q))
        ub = ca.fmin(vmax, w.limit_gain * (qmax - q))
        ub = ca.fmax(ub, lb)  # outside a limit: the bound pair still admits a point
        # Common subexpressions merged (the Jacobian's products recur across H's entries):
        # about 13 % fewer instructions for CasADi's virtual machine, the same numbers.
        self.matrices = ca.Function(
            "rr_qp",
            [q, v, qd_pref],
            [h, g, lb, ub],
            ["q", "v", "qd_pref"],
            ["h", "g", "lbx", "ubx"],
            {"cse": True},
        )
        self.solver_name = solver
        self.solver = box_qp_solver(solver, self.nq)
        self.stats = QPStats()
        self._a = ca.DM(0, self.nq)
        # The hot path: matrices, solve and the answer's check fused into one Function
        # (each call from Python costs microseconds, more than the arithmetic), compiled
        # to machine code (``control.native``: a solve's median in an episode 27 -> 12 us,
        # the same numbers), called from numpy through ``control.numeric``.
        qm, vm, pm = ca.MX.sym("q", self.nq), ca.MX.sym("v", 6), ca.MX.sym("qd_pref", self.nq)
        hm, gm, lbm, ubm = self.matrices(qm, vm, pm)
        sol = self.solver(h=hm, g=gm, lbx=lbm, ubx=ubm, a=ca.MX(0, self.nq))
        qd, err = answer_guard(self.nq)(sol["x"], lbm, ubm)
        # Non-finite arguments are a failure whatever the plugin makes of them (in C, fmax
        # drops a NaN from the bounds).
        err = err + non_finite(ca.vertcat(qm, vm, pm))
        self.fused = ca.Function(
            "rr_solve", [qm, vm, pm], [ca.vertcat(qd, err)], ["q", "v", "qd_pref"], ["qd_err"]
        )
        native = compiled(self.fused) if solver in CODEGEN_SOLVERS else self.fused
        #: The hot path runs as machine code (else on CasADi's virtual machine).
        self.native = native is not self.fused
        self._fused = NumpyFunction(native)
        (out,) = self._fused.results
        self._qd, self._err = out[: self.nq], out[self.nq :]
        self._zeros = np.zeros(self.nq)

    def solve(self, q: FloatArray, v: FloatArray, qd_pref: FloatArray | None = None) -> FloatArray:
        """Joint-space velocity ``qd`` (9, a new array) realising the tool twist ``v`` as well
        as the bounds allow.

        On a solver failure the result is zero velocity (safe: the servos hold position),
        counted in ``stats.failures``."""
        t0 = time.perf_counter()
        # A compiled conic that fails returns before the outputs are written: the NaN
        # left here marks it (the virtual machine writes them, failed or not).
        self._err[0] = np.nan
        self._fused.evaluate(q, v, self._zeros if qd_pref is None else qd_pref)
        self.stats.solve_times.append(time.perf_counter() - t0)
        self.stats.solves += 1
        # The fused call hides the plugin's success flag; a failed solve shows as a
        # non-finite or out-of-bounds answer (:func:`answer_guard`) or an unwritten one,
        # and is replaced by the safe zero. NaN fails the comparison.
        if not self._err[0] <= ANSWER_TOLERANCE:
            self.stats.failures += 1
            return np.zeros(self.nq)
        return self._qd.copy()

    def solve_checked(
        self, q: FloatArray, v: FloatArray, qd_pref: FloatArray | None = None
    ) -> tuple[FloatArray, bool]:
        """The unfused path (matrices, then the plugin), with the plugin's own success flag."""
        pref = np.zeros(self.nq) if qd_pref is None else qd_pref
        h, g, lb, ub = self.matrices(q, v, pref)
        res = self.solver(h=h, g=g, lbx=lb, ubx=ub, a=self._a)
        return np.asarray(res["x"], dtype=float).reshape(self.nq), bool(self.solver.stats()["success"])
