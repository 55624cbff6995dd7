"""Validation of CasADi's conic plugins on the redundancy-resolution problem class.

A plugin's ``success`` flag is not trusted: each answer is checked against the box-QP
optimality conditions (:func:`~examples.door.control.qp.box_qp_kkt_error`). An answer
is **wrong** when the plugin reports success and the KKT error exceeds
:data:`WRONG_TOL`. ``benchmarks/bench_qp_solvers.py`` prints the table the README
quotes; ``tests/door/test_qp_solver_validation.py`` asserts that the plugins the
redundancy resolution may use are never wrong and that the check catches one that is.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from examples.door.control.qp import FloatArray, box_qp_kkt_error, box_qp_solver

#: The KKT error above which an answer reported as a success counts as wrong.
WRONG_TOL = 1e-6
#: The size of the problem class: base (3) + arm (6) joint rates.
N = 9


BoxQP = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def random_box_qp(rng: np.random.Generator, n: int = N) -> BoxQP:
    """``(H, g, lb, ub)`` shaped like the redundancy QP: ``H = JᵀJ + 1e-3 I`` with a
    random 6 x n Jacobian, a large linear term, and a box around zero on every variable."""
    jac = rng.normal(size=(6, n))
    h = jac.T @ jac + 1e-3 * np.eye(n)
    g = rng.normal(size=n) * 3.0
    lb = -rng.uniform(0.05, 1.0, n)
    ub = rng.uniform(0.05, 1.0, n)
    return h, g, lb, ub


@dataclass(frozen=True)
class SolverValidation:
    """What one plugin did on ``problems`` random problems."""

    solver: str
    problems: int
    reported_success: int  #: answers the plugin flagged as a success
    wrong: int  #: of those, answers whose KKT error exceeds :data:`WRONG_TOL`
    max_kkt_error: float  #: the largest KKT error over the flagged successes


def validate_solver(name: str, problems: int = 200, seed: int = 0) -> SolverValidation:
    """Solve ``problems`` random box QPs (from ``seed``) with plugin ``name`` and check each answer."""
    solver = box_qp_solver(name, N)
    rng = np.random.default_rng(seed)
    success = wrong = 0
    worst = 0.0
    for _ in range(problems):
        h, g, lb, ub = random_box_qp(rng)
        res = solver(h=h, g=g, lbx=lb, ubx=ub, a=ca.DM(0, N))
        if not solver.stats()["success"]:
            continue
        success += 1
        err = box_qp_kkt_error(h, g, lb, ub, np.asarray(res["x"], dtype=float).ravel())
        worst = max(worst, err)
        if err > WRONG_TOL:
            wrong += 1
    return SolverValidation(name, problems, success, wrong, worst)
