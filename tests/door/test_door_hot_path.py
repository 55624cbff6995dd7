"""The control-rate code paths made cheaper for the real-time factor compute what the
plain code did: the redundancy resolution's twist saturation, the QP's fused solve (a
new array each call, never a view of its buffers; a bad answer or bad arguments a counted
failure), the sensor sample."""

from __future__ import annotations

import numpy as np
import pytest

from examples.door.control.qp import ANSWER_TOLERANCE, RedundancyQP, answer_guard
from examples.door.controllers import RedundancyResolution, _sat
from examples.door.world import SensorSample


def test_the_saturated_twist_is_each_part_saturated_as_before() -> None:
    rng = np.random.default_rng(2)
    for scale in (0.01, 0.3, 1.0, 5.0):
        for _ in range(50):
            twist = rng.normal(size=6) * scale
            got = RedundancyResolution.saturated(twist, 0.3, 1.0)
            want = np.concatenate((_sat(twist[:3], 0.3), _sat(twist[3:], 1.0)))
            np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-15)
            assert np.linalg.norm(got[:3]) <= 0.3 + 1e-12 and np.linalg.norm(got[3:]) <= 1.0 + 1e-12


def test_each_solve_returns_its_own_array() -> None:
    qp = RedundancyQP()
    q = np.r_[0.0, 0.0, 0.0, 0.297, 0.969, -3.46, 0.367, 0.953, 1.351]
    first = qp.solve(q, np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0]))
    kept = first.copy()
    second = qp.solve(q, np.array([0.0, -0.05, 0.02, 0.0, 0.0, 0.3]))
    np.testing.assert_array_equal(first, kept)  # the second solve did not overwrite it
    assert not np.shares_memory(first, second)
    assert not np.allclose(first, second)


@pytest.mark.parametrize(
    ("x", "failed"),
    [
        ([0.5, -0.5, 0.0], False),
        ([1.0 + 5e-7, -1.0, 0.0], False),  # within the tolerance: clamped onto the bound
        ([1.01, 0.0, 0.0], True),  # past its bound
        ([np.nan, 0.0, 0.0], True),
        ([0.0, np.inf, 0.0], True),
        ([0.0, 0.0, -np.inf], True),
    ],
)
def test_the_answer_guard_clamps_and_flags_a_bad_answer(x: list[float], failed: bool) -> None:
    qd, err = (np.asarray(r, dtype=float).ravel() for r in answer_guard(3)(x, -np.ones(3), np.ones(3)))
    assert (not float(err[0]) <= ANSWER_TOLERANCE) == failed
    if not failed:
        np.testing.assert_array_equal(qd, np.clip(x, -1.0, 1.0))


def test_an_unwritten_or_out_of_bounds_answer_is_a_counted_failure(monkeypatch: pytest.MonkeyPatch) -> None:
    qp = RedundancyQP()
    q = np.zeros(9)
    evaluate = qp._fused.evaluate

    def unwritten(*args: np.ndarray) -> tuple[np.ndarray, ...]:
        return qp._fused.results  # a compiled conic that failed returns before writing

    def out_of_bounds(*args: np.ndarray) -> tuple[np.ndarray, ...]:
        out = evaluate(*args)
        qp._err[0] = 1e3  # what the guard reports for an answer past its bound
        return out

    assert not np.array_equal(qp.solve(q, np.ones(6)), np.zeros(9))
    for bad in (unwritten, out_of_bounds):
        monkeypatch.setattr(qp._fused, "evaluate", bad)
        assert np.array_equal(qp.solve(q, np.ones(6)), np.zeros(9))
    assert qp.stats.failures == 2


@pytest.mark.parametrize("native", ["1", "0"], ids=["compiled", "virtual-machine"])
def test_non_finite_arguments_fail_on_either_path(native: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DCA_DOOR_NATIVE", native)
    qp = RedundancyQP()
    q = np.r_[0.0, 0.0, 0.0, 0.297, 0.969, -3.46, 0.367, 0.953, 1.351]
    for bad_q, bad_v in ((np.full(9, np.nan), np.ones(6)), (q, np.r_[np.inf, 0, 0, 0, 0, 0])):
        assert np.array_equal(qp.solve(bad_q, bad_v), np.zeros(9))
    assert qp.stats.failures == 2
    assert qp.solve(q, np.ones(6) * 0.1).any() and qp.stats.failures == 2


def test_a_sensor_sample_is_immutable() -> None:
    s = SensorSample(0.0, np.zeros(6), np.zeros(3), np.zeros(6), np.zeros(5), np.zeros(3))
    with pytest.raises(AttributeError):
        s.time = 1.0  # type: ignore[misc]
