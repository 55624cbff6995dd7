"""Validate the QP solver before trusting it: its answers, not its success flag.

Several bundled CasADi conic plugins report success on wrong answers for this problem
class; the ones the redundancy resolution uses (VALIDATED_SOLVERS) are checked here
against the box-QP optimality conditions and, unconstrained, against numpy's lstsq.
The README's table of every plugin is printed by ``benchmarks/bench_qp_solvers.py``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from examples.door.control.kinematics import casadi_kinematics
from examples.door.control.qp import (
    DEFAULT_SOLVER,
    VALIDATED_SOLVERS,
    RedundancyQP,
    box_qp_kkt_error,
    box_qp_solver,
)
from examples.door.control.qp_validation import WRONG_TOL, validate_solver
from models.kinematics import Kinematics


@pytest.mark.parametrize("name", VALIDATED_SOLVERS)
def test_validated_solvers_meet_the_kkt_conditions_on_random_box_qps(name: str) -> None:
    v = validate_solver(name, problems=100, seed=1)
    assert v.reported_success == 100 and v.wrong == 0 and v.max_kkt_error < WRONG_TOL


@pytest.mark.parametrize("name", VALIDATED_SOLVERS)
def test_validated_solvers_match_least_squares_when_no_bound_is_active(name: str) -> None:
    solver = box_qp_solver(name, 9)
    rng = np.random.default_rng(2)
    for _ in range(50):
        jac = rng.normal(size=(6, 9))
        v = rng.normal(size=6)
        lam = 1e-2
        h = 2.0 * (jac.T @ jac + lam * np.eye(9))
        g = -2.0 * jac.T @ v
        ref = np.linalg.lstsq(np.vstack([jac, np.sqrt(lam) * np.eye(9)]), np.r_[v, np.zeros(9)], rcond=None)[
            0
        ]
        res = solver(h=h, g=g, lbx=-1e3 * np.ones(9), ubx=1e3 * np.ones(9), a=ca.DM(0, 9))
        np.testing.assert_allclose(np.asarray(res["x"]).ravel(), ref, atol=1e-8)


def test_the_kkt_check_catches_a_solver_that_reports_success_on_a_wrong_answer() -> None:
    """The check is not vacuous: OSQP at default tolerances is caught on this class."""
    v = validate_solver("osqp", problems=30, seed=0)
    assert v.reported_success == 30 and v.wrong > 0


def test_redundancy_qp_realises_a_feasible_twist_and_respects_joint_limit_bounds() -> None:
    qp = RedundancyQP(solver=DEFAULT_SOLVER)
    kin = Kinematics()
    ck = casadi_kinematics("tcp")
    q = np.r_[0.0, 0.0, 0.0, 0.297, 0.969, -3.46, 0.367, 0.953, 1.351]
    v = np.array([0.05, -0.02, 0.03, 0.0, 0.0, 0.1])
    qd = qp.solve(q, v)
    np.testing.assert_allclose(kin.jacobian(q) @ qd, v, atol=1e-2)  # damping + posture regularise
    np.testing.assert_allclose(ck.jacobian(q), kin.jacobian(q), atol=1e-9)
    # At a joint's upper limit, the QP never drives it further up.
    q_lim = q.copy()
    q_lim[3 + 4] = kin.model.upperPositionLimit[7]
    qd = qp.solve(q_lim, np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0]))
    assert qd[7] <= 1e-9
    h, g, lb, ub = (np.asarray(a, dtype=float) for a in qp.matrices(q, v, np.zeros(9)))
    assert box_qp_kkt_error(h, g.ravel(), lb.ravel(), ub.ravel(), qp.solve(q, v)) < 1e-6


def test_unknown_solver_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="no conic plugin 'nosuch'"):
        box_qp_solver("nosuch", 9)


def test_the_fused_hot_path_gives_the_checked_answer_on_random_configurations() -> None:
    qp = RedundancyQP()
    kin = Kinematics()
    rng = np.random.default_rng(5)
    lo, hi = kin.model.lowerPositionLimit.copy(), kin.model.upperPositionLimit.copy()
    lo[:3], hi[:3] = -2.0, 2.0
    for _ in range(30):
        q = rng.uniform(lo, hi)
        v = rng.normal(size=6) * 0.3
        pref = rng.normal(size=9) * 0.1
        x_checked, ok = qp.solve_checked(q, v, pref)
        assert ok
        np.testing.assert_allclose(qp.solve(q, v, pref), x_checked, atol=1e-9)
        h, g, lb, ub = (np.asarray(a, dtype=float).ravel() for a in qp.matrices(q, v, pref))
        assert box_qp_kkt_error(h.reshape(9, 9), g, lb, ub, x_checked) < 1e-6
    assert qp.stats.failures == 0


def test_a_failed_solve_commands_zero_velocity_and_is_counted() -> None:
    qp = RedundancyQP()
    q = np.full(9, np.nan)
    qd = qp.solve(q, np.ones(6))
    assert np.array_equal(qd, np.zeros(9))
    assert qp.stats.failures == 1
