"""Sensor models draw their noise a block at a time (models/sensors.py, ``_Normals``): the
readings are those of the per-sample recursions, bit for bit, whatever the block size and
when the time step changes inside a block; and the camera's normals (``gaussian_f32``)
are standard normal."""

from __future__ import annotations

import math

import numpy as np
import pytest

import models.sensors as sensors
from models.sensors import (
    FTModel,
    FTNoise,
    LaserModel,
    LaserNoise,
    OdometryModel,
    OdometryNoise,
    gaussian_f32,
)

RNG = np.random.default_rng


class _FTRef:
    """The F/T model one sample at a time (one row of 12 normals a sample)."""

    def __init__(self, p: FTNoise, rng: np.random.Generator) -> None:
        self.std = np.array([p.force_std] * 3 + [p.torque_std] * 3)
        self.walk = np.array([p.drift_force] * 3 + [p.drift_torque] * 3)
        self.bias = rng.standard_normal(6) * np.array([p.bias_force_std] * 3 + [p.bias_torque_std] * 3)
        self.z = sensors._Normals(rng, 12)

    def apply(self, wrench: np.ndarray, dt: float) -> np.ndarray:
        z = self.z.draw()
        self.bias = self.bias + self.walk * math.sqrt(dt) * z[6:]
        return wrench + self.bias + self.std * z[:6]


class _OdoRef:
    """The odometry one step at a time (the Gauss-Markov slip updated each step)."""

    def __init__(self, p: OdometryNoise, rng: np.random.Generator) -> None:
        self.p = p
        self.scale = (p.scale_std * rng.standard_normal(3)).tolist()
        self.yaw_bias = p.yaw_drift_std * float(rng.standard_normal())
        self.slip = [0.0, 0.0, 0.0]
        self.z = sensors._Normals(rng, 3)
        self.pose = [0.0, 0.0, 0.0]

    def step(self, v: list[float], yaw_true: float, dt: float) -> None:
        p, sl, k = self.p, self.slip, self.scale
        if p.slip_std > 0:
            a = dt / p.slip_tau
            g = p.slip_std * math.sqrt(2.0 * a)
            z0, z1, z2 = self.z.draw().tolist()
            sl = self.slip = [
                sl[0] * (1.0 - a) + g * z0,
                sl[1] * (1.0 - a) + g * z1,
                sl[2] * (1.0 - a) + g * z2,
            ]
        c, s = math.cos(yaw_true), math.sin(yaw_true)
        fwd, left = c * v[0] + s * v[1], -s * v[0] + c * v[1]
        fwd, left = fwd * (1.0 + k[0] + sl[0]), left * (1.0 + k[1] + sl[1])
        w = v[2] * (1.0 + k[2] + sl[2]) + self.yaw_bias
        x, y, yaw = self.pose
        yaw += w * dt
        self.pose = [
            x + (math.cos(yaw) * fwd - math.sin(yaw) * left) * dt,
            y + (math.sin(yaw) * fwd + math.cos(yaw) * left) * dt,
            yaw,
        ]


def _dts(n: int) -> list[float]:
    """Mostly 2 ms, with runs of another step inside blocks and across their ends."""
    return [0.001 if 300 <= i < 340 or 1020 <= i < 1030 else 0.002 for i in range(n)]


@pytest.mark.parametrize("block", [1, 7, 1024])
def test_ft_readings_are_the_per_sample_recursions(block: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sensors._Normals.__init__, "__defaults__", (block,))
    w = RNG(9).standard_normal((2200, 6))
    for seed in range(3):
        m, ref = FTModel(FTNoise(), RNG(seed)), _FTRef(FTNoise(), RNG(seed))
        for i, dt in enumerate(_dts(len(w))):
            got = m.apply(w[i], dt)
            assert np.array_equal(got, ref.apply(w[i], dt)), i
            assert np.array_equal(m.bias, ref.bias), i


@pytest.mark.parametrize("block", [1, 5, 1024])
def test_laser_readings_are_the_per_scan_noise(block: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sensors._Normals.__init__, "__defaults__", (block,))
    p = LaserNoise()
    ranges = RNG(8).uniform(-1.0, 3.0, (1500, 5))
    m, rng = LaserModel(p, RNG(4)), RNG(4)
    bias = p.bias_std * float(rng.standard_normal()) + p.beam_bias_std * rng.standard_normal(5)
    z = sensors._Normals(rng, 5)
    for r in ranges:
        want = np.round((r + bias + p.std * z.draw()) / p.resolution) * p.resolution
        want[r <= 0] = -1.0
        assert np.array_equal(m.apply(r), np.maximum(want, -1.0))


@pytest.mark.parametrize("block", [1, 3, 1024])
@pytest.mark.parametrize("slip_std", [0.02, 0.0])
def test_odometry_is_the_per_step_integration(
    block: int, slip_std: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sensors._Normals.__init__, "__defaults__", (block,))
    p = OdometryNoise(slip_std=slip_std)
    v = RNG(7).uniform(-0.3, 0.3, (2200, 3)).tolist()
    yaw = RNG(6).uniform(-3.0, 3.0, 2200).tolist()
    m, ref = OdometryModel(p, RNG(5)), _OdoRef(p, RNG(5))
    for i, dt in enumerate(_dts(len(v))):
        m.step(v[i], yaw[i], dt)
        ref.step(v[i], yaw[i], dt)
        assert m.pose == ref.pose, i
        assert list(m.slip) == ref.slip, i


def test_giving_back_more_than_was_drawn_is_an_error() -> None:
    z = sensors._Normals(RNG(0), 2, block=4)
    rest = z.take()
    z.give_back(len(rest) - 1)
    with pytest.raises(ValueError, match="not drawn"):
        z.give_back(2)


def test_the_camera_normals_are_standard_normal() -> None:
    rng = RNG(11)
    x = np.concatenate([gaussian_f32(rng, 400_001).astype(np.float64) for _ in range(10)])
    n = x.size
    assert abs(x.mean()) < 5 / math.sqrt(n)
    assert x.var() == pytest.approx(1.0, abs=5 * math.sqrt(2 / n))
    assert (x**4).mean() == pytest.approx(3.0, abs=5 * math.sqrt(96 / n))  # the kurtosis of a normal
    for t in (-2.5, -1.0, 0.0, 0.5, 2.0):
        p = 0.5 * (1.0 + math.erf(t / math.sqrt(2.0)))
        assert (x < t).mean() == pytest.approx(p, abs=5 * math.sqrt(p * (1 - p) / n) + 1e-9)
    half = n // 2  # the cosine and sine halves of the pairs are independent
    assert abs(np.corrcoef(x[:half] ** 2, x[half : 2 * half] ** 2)[0, 1]) < 5 / math.sqrt(half)
    assert gaussian_f32(rng, 0).shape == (0,) and gaussian_f32(rng, 3).dtype == np.float32
    with pytest.raises(ValueError, match="n must be >= 0"):
        gaussian_f32(rng, -1)
