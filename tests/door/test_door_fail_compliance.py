"""The force-saturated admittance (``examples.door.control.compliant``): what bounds the
force of a pull against a door that stops giving."""

from __future__ import annotations

import numpy as np
import pytest

from examples.door.control.compliant import Admittance, AdmittanceParams
from examples.door.safety import SAFETY


def _steady(adm: Admittance, wrench: np.ndarray) -> np.ndarray:
    for _ in range(500):
        v = adm.step(wrench, 0.002)
    return v


def test_the_yield_follows_the_law_along_the_force_below_and_past_the_knee() -> None:
    p = AdmittanceParams()
    adm = Admittance(p)
    direction = np.array([0.6, -0.8, 0.0])
    for force in (10.0, p.knee, 0.5 * (p.knee + p.stall_force), p.stall_force, 200.0):
        adm.reset()
        v = _steady(adm, np.r_[force * direction, 0.0, 0.0, 0.0])
        assert np.allclose(v[:3], p.yield_speed(force) * direction, atol=1e-9), force
        assert np.allclose(v[3:], 0.0)
    assert p.yield_speed(10.0) == pytest.approx((10.0 - p.deadband[0]) / p.damping[0])
    assert p.yield_speed(p.stall_force) == pytest.approx(p.stall_speed)
    assert p.yield_speed(1000.0) == p.v_max_lin


@pytest.mark.parametrize("pull", [0.15, 0.22, 0.3])
def test_a_pull_stalls_under_the_stall_force_and_over_the_jam_detectors_threshold(pull: float) -> None:
    # The steady force against an immovable door is where the yield cancels the pull.
    p = AdmittanceParams()
    forces = np.linspace(0.0, 150.0, 15001)
    stall = float(forces[np.argmax([p.yield_speed(f) >= pull for f in forces])])
    assert stall <= p.stall_force + 1e-9
    assert stall > SAFETY.jam_force  # so the stall detector sees every stalled pull


def test_bad_admittance_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="knee < stall_force"):
        AdmittanceParams(knee=80.0)
    with pytest.raises(ValueError, match="below stall_speed"):
        AdmittanceParams(stall_speed=0.1)
