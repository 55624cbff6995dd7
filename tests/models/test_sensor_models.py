"""Sensor models (models/sensors.py): their statistics match their parameters, they are
seeded, and the ideal suite (and a zero-parameter one) reproduces the true readings."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from examples.door.world import World
from models.robot import external_wrench, laser_ranges
from models.scene import build_scene, sample_scene
from models.sensors import (
    CameraModel,
    CameraNoise,
    FTModel,
    FTNoise,
    LaserModel,
    LaserNoise,
    OdometryModel,
    OdometryNoise,
    SensorSuite,
)

RNG = np.random.default_rng


def test_ft_noise_and_bias_have_the_parameters_statistics() -> None:
    p = FTNoise(drift_force=0.0, drift_torque=0.0)
    m = FTModel(p, RNG(1))
    w = np.array([1.0, -2.0, 3.0, 0.1, 0.0, -0.1])
    xs = np.array([m.apply(w, 0.002) for _ in range(5000)])
    assert xs.mean(axis=0) == pytest.approx(w + m.bias, abs=0.006)
    assert xs[:, :3].std(axis=0) == pytest.approx([p.force_std] * 3, rel=0.05)
    assert xs[:, 3:].std(axis=0) == pytest.approx([p.torque_std] * 3, rel=0.05)
    # The residual bias across episodes (seeds) has the tare's spread.
    biases = np.array([FTModel(p, RNG(s)).bias for s in range(1000)])
    assert biases[:, :3].std() == pytest.approx(p.bias_force_std, rel=0.08)
    assert np.abs(biases.mean(axis=0)[:3]).max() < 0.04


def test_ft_bias_drifts_as_a_random_walk() -> None:
    p = FTNoise(force_std=0.0, torque_std=0.0, drift_force=0.05)
    ends = []
    for s in range(200):
        m = FTModel(p, RNG(s))
        b0 = m.bias.copy()
        for _ in range(250):  # 0.5 s at 500 Hz
            m.apply(np.zeros(6), 0.002)
        ends.append(m.bias[:3] - b0[:3])
    assert np.std(ends) == pytest.approx(0.05 * np.sqrt(0.5), rel=0.12)  # sigma sqrt(t)


def test_camera_read_and_shot_noise_and_exposure() -> None:
    p = CameraNoise(exposure_range=(1.0, 1.0), flicker_std=0.0, light_range=(1.0, 1.0))
    m = CameraModel(p, RNG(2))
    grey = np.full((200, 200, 3), 100, dtype=np.uint8)
    out = m.apply(grey).astype(float)
    assert out.mean() == pytest.approx(100.0, abs=0.1)
    assert out.std() == pytest.approx(np.sqrt(p.read_std**2 + p.shot_gain * 100.0), rel=0.03)
    # Exposure: a per-episode gain drawn from its range; flicker: per-frame.
    gains = [CameraModel(CameraNoise(), RNG(s)).exposure for s in range(500)]
    assert (
        min(gains) >= 0.8 and max(gains) <= 1.2 and np.std(gains) == pytest.approx(0.4 / np.sqrt(12), rel=0.1)
    )
    q = CameraNoise(read_std=0.0, shot_gain=0.0, exposure_range=(1.0, 1.0), flicker_std=0.05)
    mf = CameraModel(q, RNG(3))
    small = grey[:8, :8]
    means = [mf.apply(small).mean() for _ in range(400)]
    assert np.std(means) == pytest.approx(5.0, rel=0.12)


def test_laser_noise_bias_quantisation_and_no_hit() -> None:
    p = LaserNoise()
    m = LaserModel(p, RNG(4))
    r = np.array([1.0, -1.0, 0.5, 2.0, 0.8])
    xs = np.array([m.apply(r) for _ in range(20000)])
    assert (xs[:, 1] == -1.0).all()
    hit = xs[:, [0, 2, 3, 4]]
    assert hit.std(axis=0) == pytest.approx([p.std] * 4, rel=0.05)
    assert m.bias is not None
    assert hit.mean(axis=0) == pytest.approx(r[[0, 2, 3, 4]] + m.bias[[0, 2, 3, 4]], abs=0.001)
    assert np.allclose(np.round(hit / p.resolution) * p.resolution, hit)
    # The systematic part: mostly common to all beams (one emitter), a little per beam.
    q = LaserNoise(std=0.0, resolution=0.0)
    bias = np.array([LaserModel(q, RNG(s)).apply(np.ones(5)) for s in range(2000)]) - 1.0
    common = bias.mean(axis=1)
    assert np.std(bias - common[:, None]) == pytest.approx(np.sqrt(0.8) * q.beam_bias_std, rel=0.1)
    assert np.std(common) == pytest.approx(np.hypot(q.bias_std, q.beam_bias_std / np.sqrt(5)), rel=0.1)


def _drive(m: OdometryModel, v_world: np.ndarray, seconds: float, dt: float = 0.001) -> np.ndarray:
    """Integrate a constant world velocity with the true pose alongside; return the truth."""
    truth = np.zeros(3)
    for _ in range(round(seconds / dt)):
        truth = truth + v_world * dt
        m.step(v_world, float(truth[2]), dt)
    return truth


def test_odometry_without_errors_integrates_the_wheel_motion_exactly() -> None:
    m = OdometryModel(OdometryNoise(0.0, 0.0, 0.5, 0.0), RNG(5))
    truth = _drive(m, np.array([0.2, -0.1, 0.3]), 2.0)
    assert np.allclose(m.pose, truth, atol=1e-9)


def test_odometry_scale_error_and_heading_drift_have_their_spread() -> None:
    p = OdometryNoise(scale_std=0.01, slip_std=0.0, yaw_drift_std=0.002)
    ends, yaws = [], []
    for s in range(300):
        m = OdometryModel(p, RNG(s))
        _drive(m, np.array([0.2, 0.0, 0.0]), 1.0, dt=0.01)
        ends.append(m.pose[0] - 0.2)
        yaws.append(m.pose[2])
    assert np.std(ends) == pytest.approx(0.01 * 0.2, rel=0.12)  # 1 % of 0.2 m
    assert np.std(yaws) == pytest.approx(0.002, rel=0.12)  # bias 0.002 rad/s over 1 s


def test_odometry_slip_is_a_coloured_relative_error() -> None:
    p = OdometryNoise(scale_std=0.0, slip_std=0.02, slip_tau=0.5, yaw_drift_std=0.0)
    m = OdometryModel(p, RNG(6))
    slips = []
    for _ in range(20000):
        m.step(np.array([0.1, 0.0, 0.0]), 0.0, 0.001)
        slips.append(m.slip[0])
    s = np.array(slips[2000:])
    assert s.std() == pytest.approx(0.02, rel=0.3)  # stationary spread (a few correlation times)
    lag = 100  # 0.1 s: correlation exp(-0.2) = 0.82
    assert np.corrcoef(s[:-lag], s[lag:])[0, 1] == pytest.approx(np.exp(-0.2), abs=0.1)


def test_the_suite_is_seeded_and_validated() -> None:
    a, b, c = (SensorSuite.realistic(s).models() for s in (7, 7, 8))
    assert a.ft is not None and b.ft is not None and c.ft is not None
    assert np.array_equal(a.ft.bias, b.ft.bias) and not np.array_equal(a.ft.bias, c.ft.bias)
    assert SensorSuite.ideal().is_ideal and not SensorSuite.realistic().is_ideal
    with pytest.raises(ValueError, match="latency_ticks"):
        SensorSuite(latency_ticks=-1)


def _world(sensors: SensorSuite | None) -> World:
    return World(build_scene(sample_scene(2)), sensors=sensors)


def _step(w: World, n: int) -> None:
    w.command_base(np.array([0.15, 0.05, 0.1]))
    w.command_arm(np.array([0.1, -0.1, 0.1, 0.2, -0.2, 0.3]))
    for _ in range(n):
        mujoco.mj_step(w.model, w.data)
        w.step_sensors()


def test_the_ideal_suite_reads_the_true_signals_exactly() -> None:
    w = _world(SensorSuite.ideal())
    try:
        for _ in range(5):
            _step(w, 7)
            assert np.array_equal(w.base_pose(), w.data.qpos[w.ix.base_qpos])
            assert np.array_equal(w.arm_joints(), w.data.qpos[w.ix.arm_qpos])
            assert np.array_equal(w.wrench(), external_wrench(w.model, w.data, w.ix, "world"))
            assert np.array_equal(w.laser(), laser_ranges(w.data, w.ix))
    finally:
        w.close()


def test_zero_parameter_models_without_latency_reproduce_the_ideal_readings() -> None:
    zero = SensorSuite(
        FTNoise(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        CameraNoise(0.0, 0.0, (1.0, 1.0), 0.0, (1.0, 1.0)),
        LaserNoise(0.0, 0.0, 0.0, 0.0),
        OdometryNoise(0.0, 0.0, 0.5, 0.0),
    )
    ideal, modelled = _world(None), _world(zero)
    try:
        for _ in range(4):
            _step(ideal, 10)
            _step(modelled, 10)
            assert np.array_equal(modelled.arm_joints(), ideal.arm_joints())
            assert np.array_equal(modelled.wrench(), ideal.wrench())
            assert np.array_equal(modelled.laser(), ideal.laser())
            assert np.allclose(modelled.base_pose(), ideal.base_pose(), atol=1e-9)  # integrated
        assert np.array_equal(modelled.render(), ideal.render())
    finally:
        ideal.close()
        modelled.close()


def test_one_tick_of_latency_delays_every_reading_by_one_control_tick() -> None:
    truth, late = _world(None), _world(SensorSuite(latency_ticks=1, laser_period=0.002))
    try:
        _step(truth, 8)
        past_readings = (truth.arm_joints(), truth.wrench(), truth.laser())
        # After mj_step MuJoCo's geometry is one physics step behind qpos; the delayed
        # camera images the state of its sample time, so the reference is rendered so too.
        mujoco.mj_kinematics(truth.model, truth.data)
        mujoco.mj_camlight(truth.model, truth.data)
        past = (*past_readings, truth.render())
        _step(truth, 2)  # one control tick = two physics steps
        _step(late, 10)
        assert np.array_equal(late.arm_joints(), past[0])
        assert np.array_equal(late.wrench(), past[1])
        assert np.array_equal(late.laser(), past[2])
        assert np.array_equal(late.render(), past[3])
        assert not np.array_equal(truth.arm_joints(), past[0])
        assert np.array_equal(late.true_wrench(), truth.true_wrench())  # the same physics
    finally:
        truth.close()
        late.close()
