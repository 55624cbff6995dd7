"""The control-rate code paths made cheaper for the real-time factor compute what the
plain code did: the redundancy resolution's twist saturation, the QP's fused solve (a
new array each call, never a view of its buffers), the sensor sample."""

from __future__ import annotations

import numpy as np
import pytest

from examples.door.control.qp import RedundancyQP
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


def test_an_out_of_bounds_or_nan_answer_is_a_counted_failure(monkeypatch: pytest.MonkeyPatch) -> None:
    qp = RedundancyQP()
    q = np.zeros(9)
    evaluate = qp._fused.evaluate

    def corrupt(value: float) -> None:
        def bad(*args: np.ndarray) -> tuple[np.ndarray, ...]:
            out = evaluate(*args)
            qp._x[0] = value  # the plugin's answer, past its bound or not a number
            return out

        monkeypatch.setattr(qp._fused, "evaluate", bad)

    for value in (np.nan, 1e3):
        corrupt(value)
        assert np.array_equal(qp.solve(q, np.ones(6)), np.zeros(9))
    assert qp.stats.failures == 2


def test_a_sensor_sample_is_immutable() -> None:
    s = SensorSample(0.0, np.zeros(6), np.zeros(3), np.zeros(6), np.zeros(5), np.zeros(3))
    with pytest.raises(AttributeError):
        s.time = 1.0  # type: ignore[misc]
