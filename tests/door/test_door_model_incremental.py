"""The door model's arc fit kept as running sums (``DoorModel.observe``, O(1) a tick)
gives the batch least-squares fit's estimates to round-off, sample by sample, and the
same hinge as the batch refit the model used to run every tick."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from examples.door.control.door_model import DoorModel
from tests.door.test_door_controllers import _belief

FloatArray = npt.NDArray[np.float64]


def _arc(
    side: float, distance: float, depth: float, sweep: float, noise: float, seed: int
) -> list[FloatArray]:
    """Grasp points (x, y, z) of a door of ``distance`` turning by ``sweep`` rad about a pin
    ``depth`` behind the face, with ``noise`` m of sensing noise."""
    p0 = np.array([1.44, 0.08 - side * 0.06, 1.0])
    hinge = np.array([1.5 + depth, 0.08 - side * distance])
    rel0 = p0[:2] - hinge
    rng = np.random.default_rng(seed)
    points = [p0]
    for a in np.linspace(0.0, sweep, 400)[1:]:
        c, s = math.cos(side * a), math.sin(side * a)
        xy = hinge + np.array([c * rel0[0] - s * rel0[1], s * rel0[0] + c * rel0[1]])
        points.append(np.r_[xy + noise * rng.standard_normal(2), 1.0])
    return points


def _batch_refit(m: DoorModel, p: FloatArray) -> None:
    """The observe step as it was, a batch least-squares refit over every sample."""
    if not m.samples or np.linalg.norm(p[:2] - m.samples[-1]) > 0.005:
        m.samples.append(p[:2].copy())
    if len(m.samples) < 8 or m.angle(p) < 0.25:
        return
    t, u = m.batch_fit()
    if abs(t) < 0.25 and abs(u) < 0.08:
        across = np.array([-m.along[1], m.along[0]])
        m.hinge = m.first + t * m.along + u * across
        m.radius = float(np.linalg.norm(m.start_xy - m.hinge))


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["right", "left"])
@pytest.mark.parametrize(("distance", "depth"), [(0.72, 0.0), (0.94, 0.04), (0.83, 0.02)])
@pytest.mark.parametrize("noise", [0.0, 0.001])
def test_the_running_fit_is_the_batch_fit_sample_by_sample(
    side: float, distance: float, depth: float, noise: float
) -> None:
    m = DoorModel.from_grasp(np.array([1.44, 0.08 - side * 0.06, 1.0]), _belief(side), 0.83)
    compared = 0
    for p in _arc(side, distance, depth, 1.2, noise, seed=4):
        m.observe(p)
        if len(m.samples) >= 3:
            fit = m.fit()
            assert fit is not None
            t, u = m.batch_fit()
            # Normal equations square the condition number of a short arc's fit: round-off
            # of ~1e-12 m on its first centimetres, far under a micrometre either way.
            assert fit == pytest.approx((t, u), rel=1e-9, abs=1e-11)
            compared += 1
    assert compared > 100


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["right", "left"])
def test_the_hinge_follows_the_batch_refit_through_a_pull(side: float) -> None:
    start = np.array([1.44, 0.08 - side * 0.06, 1.0])
    fast = DoorModel.from_grasp(start, _belief(side), 0.83)
    slow = DoorModel.from_grasp(start, _belief(side), 0.83)
    for p in _arc(side, 0.9, 0.03, 1.4, 0.0008, seed=9):
        fast.observe(p)
        _batch_refit(slow, p)
        np.testing.assert_allclose(fast.hinge, slow.hinge, rtol=0.0, atol=1e-10)
        assert fast.radius == pytest.approx(slow.radius, abs=1e-10)
        assert fast.angle(p) == pytest.approx(slow.angle(p), abs=1e-10)
        np.testing.assert_allclose(fast.pull_twist(p, 0.35), slow_twist(slow, p, 0.35), atol=1e-12)
    assert len(fast.samples) == len(slow.samples) > 50
    assert not np.allclose(fast.hinge, fast.first)  # the fit moved the hinge


def slow_twist(m: DoorModel, p: FloatArray, rate: float, k_radial: float = 2.0) -> FloatArray:
    """The pull twist as numpy arrays computed it."""
    rel = p[:2] - m.hinge
    dist = float(np.linalg.norm(rel))
    radial = rel / max(dist, 1e-6)
    tangent = m.sign * np.array([-rel[1], rel[0]])
    lin = rate * tangent + k_radial * (m.radius - dist) * radial
    return np.array([lin[0], lin[1], 0.0, 0.0, 0.0, m.sign * rate])


def test_samples_on_one_line_determine_no_fit_and_leave_the_hinge() -> None:
    """A grasp point that only slides along one line (not an arc) leaves the fit singular:
    no refit, the first estimate stays."""
    start = np.array([1.44, 0.02, 1.0])
    m = DoorModel.from_grasp(start, _belief(1.0), 0.83)
    first = m.hinge.copy()
    for k in range(1, 40):
        m.observe(start + np.array([-0.01 * k, 0.0, 0.0]))
    assert len(m.samples) == 39 and m.fit() is None
    np.testing.assert_array_equal(m.hinge, first)
