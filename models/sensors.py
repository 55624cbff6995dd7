"""Sensor models: what the robot's sensors add to the true signals (noise, bias, drift, slip).

The scene's MuJoCo sensors are perfect; a real robot's are not. This module describes
each sensor class's imperfections with a frozen parameter dataclass (the numbers are the
order of magnitude a typical data sheet of that class gives, see each class) and applies
them with a seeded state object, so an episode's sensor errors are reproducible from one
seed. :class:`SensorSuite` bundles them with the latency (whole control ticks) the
device layer (``examples/door/world.py``) applies to every sensor. A field set to
``None`` means that sensor is ideal: :meth:`SensorSuite.ideal` gives today's perfect
readings exactly.

Contract: the models never read anything but the true signal they corrupt (and, for the
odometry, the true wheel motion); they never see the door or the task.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = [
    "CameraModel",
    "CameraNoise",
    "FTModel",
    "FTNoise",
    "LaserModel",
    "LaserNoise",
    "OdometryModel",
    "OdometryNoise",
    "SensorSuite",
]

FloatArray = npt.NDArray[np.float64]
ImageArray = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class FTNoise:
    """Six-axis wrist F/T sensor: white noise, a residual bias after taring, bias drift.

    Typical of the ATI Mini45 / Gamma class (silicon strain gauges, 16-bit DAQ at 500 Hz
    to 7 kHz): a resolution of 1/16 N to 1/8 N in force and 1/752 to 1/376 N m in torque
    (the data sheet's "resolution" is about the noise's standard deviation), so
    ``force_std`` 0.06 N and ``torque_std`` 0.0015 N m per sample. After a tare the
    offset is not zero (temperature, cable and mounting load): a few tenths of a newton
    (``bias_force_std``) and it drifts as a random walk (``drift_force``, N per square
    root of a second: about 0.1 N over a 20 s episode).
    """

    force_std: float = 0.06
    torque_std: float = 0.0015
    bias_force_std: float = 0.3
    bias_torque_std: float = 0.005
    drift_force: float = 0.02
    drift_torque: float = 0.0004


@dataclass(frozen=True)
class CameraNoise:
    """A CMOS wrist camera (8-bit output): read noise, shot noise, exposure and light.

    Typical of small global/rolling-shutter CMOS modules (e.g. the OV/IMX class behind a
    USB wrist camera): read noise of a few electrons, about 1-3 DN at 8 bits
    (``read_std`` 2 DN); shot noise with variance proportional to the signal
    (``shot_gain`` DN per DN: sigma = sqrt(shot_gain * I), 7 DN at I = 200 for 0.25).
    Auto exposure settles off target: a per-episode gain in ``exposure_range``, and
    mains-lighting flicker a per-frame gain with ``flicker_std``. The scene's light
    intensity varies per episode (``light_range``, applied to the model's lights by the
    device layer, so shading changes, not just the image gain).
    """

    read_std: float = 2.0
    shot_gain: float = 0.25
    exposure_range: tuple[float, float] = (0.8, 1.2)
    flicker_std: float = 0.03
    light_range: tuple[float, float] = (0.7, 1.2)


@dataclass(frozen=True)
class LaserNoise:
    """A planar laser scanner's range errors (SICK TiM/LMS1xx, Hokuyo URG/UTM class).

    Data sheets give a statistical error (1 sigma) of 10-20 mm and a systematic error
    of +-30 mm at short range (Hokuyo UTM-30LX: +-30 mm, repeatability sigma < 10 mm;
    SICK TiM571: statistical 20 mm, systematic +-60 mm); ``std`` 0.012 m per reading.
    A scanner has one emitter and one receiver behind a turning mirror, so its
    systematic error is mostly common to all beams: a per-episode offset with
    ``bias_std`` 0.01 m, plus a small per-beam part (``beam_bias_std`` 2 mm: mirror
    facets, incidence angle). Readings are quantised to ``resolution`` (1 mm). A beam
    that hits nothing still reads -1.
    """

    std: float = 0.012
    bias_std: float = 0.01
    beam_bias_std: float = 0.002
    resolution: float = 0.001


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel odometry of a holonomic base: integrated wheel motion with slip and drift.

    The pose is integrated from the wheels' motion (the base's body-frame velocity as
    the wheel encoders see it), never read from the true pose. Errors: a per-episode
    scale error per axis (wheel radius, tyre wear: ``scale_std`` 1 % is typical of
    calibrated wheel odometry), slip as a coloured relative velocity error (first-order
    Gauss-Markov, ``slip_std`` 2 %, correlation time ``slip_tau``), and a heading drift
    (``yaw_drift_std`` rad/s, per-episode bias: 0.1 deg/s, the order of differential
    wheel odometry or a MEMS gyro's bias instability). Typical mobile-base figures
    (e.g. Borenstein's UMBmark results: 1-5 % of distance travelled before calibration).
    """

    scale_std: float = 0.01
    slip_std: float = 0.02
    slip_tau: float = 0.5
    yaw_drift_std: float = 0.0017


def _streams(seed: int, n: int) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


class _Normals:
    """Standard normal draws, ``width`` a sample, drawn from ``rng`` in blocks of ``block``
    samples: one Generator call a block, where one a sample would cost more than the
    physics step it runs beside. The sequence is the same whatever the block size (a
    block is ``block`` consecutive samples of the same stream).

    :meth:`take` hands out the unread rest of the current block, so a model can turn a
    whole block of draws into its noise with a few numpy calls (and then read it one
    sample at a time, no numpy call a sample)."""

    def __init__(self, rng: np.random.Generator, width: int, block: int = 1024) -> None:
        if block < 1:
            raise ValueError(f"_Normals: block must be >= 1, got {block}")
        self.rng, self.width, self.block = rng, width, block
        self._rows: FloatArray = np.zeros((0, width))
        self._i = 0

    def draw(self) -> FloatArray:
        """The next sample (a row view of the block: read it before the next draw)."""
        if self._i >= len(self._rows):
            self._rows = self.rng.standard_normal((self.block, self.width))
            self._i = 0
        self._i += 1
        return self._rows[self._i - 1]

    def take(self) -> FloatArray:
        """Every sample left in the current block (a new block when none is left), all
        counted as drawn: the caller uses them in order, and calls again for more."""
        if self._i >= len(self._rows):
            self._rows = self.rng.standard_normal((self.block, self.width))
            self._i = 0
        rest = self._rows[self._i :]
        self._i = len(self._rows)
        return rest

    def give_back(self, n: int) -> None:
        """Un-draw the last ``n`` samples of :meth:`take` (unused, e.g. the time step changed):
        the next draws return them again."""
        if not 0 <= n <= self._i:
            raise ValueError(f"_Normals.give_back: {n} samples were not drawn from this block")
        self._i -= n


@dataclass(frozen=True)
class SensorSuite:
    """All the robot's sensor models, their seed and the sensors' latency.

    ``latency_ticks`` control ticks (``tick`` seconds each) of latency for every
    sensor: a reading at time t is the sample taken at t - latency_ticks * tick. The
    laser scans every ``laser_period`` seconds (a scanner's rate; 100 Hz, the rate the
    laser's controller reads it), every other sensor every tick.
    """

    ft: FTNoise | None = None
    camera: CameraNoise | None = None
    laser: LaserNoise | None = None
    odometry: OdometryNoise | None = None
    latency_ticks: int = 0
    tick: float = 0.002
    seed: int = 0
    laser_period: float = 0.01

    def __post_init__(self) -> None:
        if isinstance(self.latency_ticks, bool) or not isinstance(self.latency_ticks, int):
            raise ValueError(f"SensorSuite.latency_ticks must be an int, got {self.latency_ticks!r}")
        if self.latency_ticks < 0:
            raise ValueError(f"SensorSuite.latency_ticks must be >= 0, got {self.latency_ticks}")
        if not self.tick > 0:
            raise ValueError(f"SensorSuite.tick must be > 0, got {self.tick!r}")
        if not self.laser_period >= self.tick:
            raise ValueError(f"SensorSuite.laser_period must be >= tick, got {self.laser_period!r}")

    @property
    def is_ideal(self) -> bool:
        """No model and no latency: the device layer passes the true signals through."""
        return (
            self.ft is None
            and self.camera is None
            and self.laser is None
            and self.odometry is None
            and self.latency_ticks == 0
        )

    @staticmethod
    def ideal() -> SensorSuite:
        return SensorSuite()

    @staticmethod
    def realistic(seed: int = 0) -> SensorSuite:
        """Every model at its typical parameters and one control tick of latency."""
        return SensorSuite(FTNoise(), CameraNoise(), LaserNoise(), OdometryNoise(), 1, 0.002, seed, 0.01)

    def models(self) -> SensorModels:
        """Fresh seeded state for one episode."""
        r = _streams(self.seed, 4)
        return SensorModels(
            None if self.ft is None else FTModel(self.ft, r[0]),
            None if self.camera is None else CameraModel(self.camera, r[1]),
            None if self.laser is None else LaserModel(self.laser, r[2]),
            None if self.odometry is None else OdometryModel(self.odometry, r[3]),
        )


class FTModel:
    """Applies :class:`FTNoise` to true wrenches sampled every ``dt`` seconds.

    The noise of a block of samples (:class:`_Normals`) is computed at once: the white
    noise and the bias's random walk (a cumulative sum, the same additions in the same
    order as one sample at a time), so :meth:`apply` is two additions. :attr:`bias` is
    the residual bias at the last sample (at construction: after the tare)."""

    def __init__(self, p: FTNoise, rng: np.random.Generator) -> None:
        self.p = p
        self.rng = rng
        self.std = np.array([p.force_std] * 3 + [p.torque_std] * 3)
        self.walk = np.array([p.drift_force] * 3 + [p.drift_torque] * 3)
        self.bias: FloatArray = rng.standard_normal(6) * np.array(
            [p.bias_force_std] * 3 + [p.bias_torque_std] * 3
        )
        self._z = _Normals(rng, 12)
        # The current block's per-sample white noise and bias, for the time step _dt.
        self._white: FloatArray = np.zeros((0, 6))
        self._path: FloatArray = np.zeros((0, 6))
        self._k = 0
        self._dt = math.nan

    def _prepare(self, dt: float) -> None:
        self._z.give_back(len(self._path) - self._k)  # unused samples of a block for another dt
        z = self._z.take()
        self._white = self.std * z[:, :6]
        steps = self.walk * math.sqrt(dt) * z[:, 6:]
        steps[0] += self.bias
        self._path = np.cumsum(steps, axis=0)  # bias after each sample: sequential sums
        self._k, self._dt = 0, dt

    def apply(self, wrench: FloatArray, dt: float) -> FloatArray:
        k = self._k
        if k >= len(self._path) or dt != self._dt:
            self._prepare(dt)
            k = 0
        self._k = k + 1
        self.bias = bias = self._path[k]
        return np.asarray(wrench, dtype=float) + bias + self._white[k]


class CameraModel:
    """Applies :class:`CameraNoise` to rendered 8-bit RGB images.

    A frame's normal draws (one a channel of a pixel, 230 400 for 320 x 240) are most of
    its cost: they come from :func:`gaussian_f32` (Box-Muller), about half the cost of
    the Generator's own normals."""

    def __init__(self, p: CameraNoise, rng: np.random.Generator) -> None:
        self.p = p
        self.rng = rng
        self.exposure = float(rng.uniform(*p.exposure_range))
        self.light_scale = float(rng.uniform(*p.light_range))

    def apply(self, image: ImageArray) -> ImageArray:
        p = self.p
        gain = self.exposure * (1.0 + p.flicker_std * float(self.rng.standard_normal()))
        # Single precision throughout (8-bit pixels need no more) and in place: a frame's
        # temporaries are the cost here:
        # clip(rint(signal + sqrt(read² + shot·max(signal, 0))·N(0, 1))).
        signal = image.astype(np.float32)
        signal *= np.float32(gain)
        sigma = np.maximum(signal, 0.0)
        sigma *= np.float32(p.shot_gain)
        sigma += np.float32(p.read_std**2)
        np.sqrt(sigma, out=sigma)
        noisy = gaussian_f32(self.rng, image.size).reshape(image.shape)
        noisy *= sigma
        noisy += signal
        np.rint(noisy, out=noisy)
        np.clip(noisy, 0, 255, out=noisy)
        return noisy.astype(np.uint8)


def gaussian_f32(rng: np.random.Generator, n: int) -> npt.NDArray[np.float32]:
    """``n`` independent standard normal draws in single precision, by the Box-Muller
    transform of ``n / 2`` pairs of uniform draws: r = sqrt(-2 ln(1 - u)), theta = 2 pi v
    give the normals r cos(theta) and r sin(theta) (exactly normal and independent; the
    24-bit uniforms cut the tails at 5.77 sigma, a probability of 8e-9 a draw). Vectorised
    single-precision log, sqrt, sin and cos cost about half of ``rng.standard_normal(n,
    dtype=np.float32)`` (its ziggurat takes a branch a draw)."""
    if n < 0:
        raise ValueError(f"gaussian_f32: n must be >= 0, got {n}")
    half = (n + 1) // 2
    radius = rng.random(half, dtype=np.float32)
    angle = rng.random(half, dtype=np.float32)
    np.subtract(np.float32(1.0), radius, out=radius)  # (0, 1]: the log is finite
    np.log(radius, out=radius)
    radius *= np.float32(-2.0)
    np.sqrt(radius, out=radius)
    angle *= np.float32(2.0 * math.pi)
    out = np.empty(n, dtype=np.float32)
    first, second = out[:half], out[half:]
    np.cos(angle, out=first)
    first *= radius
    rest = n - half
    np.sin(angle[:rest], out=second)
    second *= radius[:rest]
    return out


class LaserModel:
    """Applies :class:`LaserNoise` to the beams' true ranges (-1: no hit stays -1).

    The per-episode bias is drawn at the first scan (the beam count is known then); the
    statistical error of a block of scans is scaled at once (:class:`_Normals`)."""

    def __init__(self, p: LaserNoise, rng: np.random.Generator) -> None:
        self.p = p
        self.rng = rng
        self.bias: FloatArray | None = None
        self._z: _Normals | None = None
        self._noise: FloatArray = np.zeros((0, 0))
        self._k = 0

    def apply(self, ranges: FloatArray) -> FloatArray:
        r = np.asarray(ranges, dtype=float)
        if self.bias is None or self._z is None:
            common = self.p.bias_std * float(self.rng.standard_normal())
            self.bias = common + self.p.beam_bias_std * self.rng.standard_normal(r.shape)
            self._z = _Normals(self.rng, r.size)
        k = self._k
        if k >= len(self._noise):
            self._noise = self.p.std * self._z.take()
            k = 0
        self._k = k + 1
        noisy = r + self.bias
        noisy += self._noise[k]
        res = self.p.resolution
        if res > 0:
            noisy /= res
            np.round(noisy, out=noisy)
            noisy *= res
        noisy[r <= 0] = -1.0  # no hit stays no hit
        return np.maximum(noisy, -1.0, out=noisy)


@dataclass
class OdometryModel:
    """Integrates the base pose (x, y, yaw) from the wheels' motion with :class:`OdometryNoise`.

    :meth:`step` takes the base's true world-frame velocity and true heading (what the
    wheel encoders turn into body-frame wheel motion) over ``dt``; :attr:`pose` is the
    odometry's estimate, starting at ``start``. The slip of a block of steps (the
    Gauss-Markov recursion over a block of draws, :class:`_Normals`) and each step's
    wheel factors ``1 + scale + slip`` are computed at once, so a step is plain float
    arithmetic (it runs every physics step); :attr:`slip` is the slip of the last step."""

    p: OdometryNoise
    rng: np.random.Generator
    pose: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def __post_init__(self) -> None:
        self.scale: list[float] = (self.p.scale_std * self.rng.standard_normal(3)).tolist()
        self.yaw_bias = self.p.yaw_drift_std * float(self.rng.standard_normal())
        self._z = _Normals(self.rng, 3)
        self._taken = 0  # draws taken for the current block (none without slip)
        self._slip0 = (0.0, 0.0, 0.0)  # the slip before the current block
        self._slips: list[tuple[float, float, float]] = []  # after each step of the block
        self._factors: list[tuple[float, float, float]] = []
        self._k = 0
        self._dt = math.nan

    @property
    def slip(self) -> tuple[float, float, float]:
        """The relative velocity error of the slip after the last step (per body axis)."""
        return self._slips[self._k - 1] if self._k else self._slip0

    def reset(self, start: FloatArray) -> None:
        self.pose = [float(start[0]), float(start[1]), float(start[2])]

    def _prepare(self, dt: float) -> None:
        p = self.p
        s0, s1, s2 = self.slip
        self._z.give_back(self._taken - self._k if self._taken else 0)  # unused draws, another dt
        self._slip0 = (s0, s1, s2)
        k0, k1, k2 = (1.0 + k for k in self.scale)
        slips: list[tuple[float, float, float]] = []
        if p.slip_std > 0:
            a = dt / p.slip_tau
            b = 1.0 - a
            for g0, g1, g2 in (p.slip_std * math.sqrt(2.0 * a) * self._z.take()).tolist():
                s0, s1, s2 = s0 * b + g0, s1 * b + g1, s2 * b + g2
                slips.append((s0, s1, s2))
            self._taken = len(slips)
        else:  # no slip: no draws, the factors are the scale's alone
            slips = [(s0, s1, s2)] * self._z.block
            self._taken = 0
        self._slips = slips
        self._factors = [(k0 + x, k1 + y, k2 + z) for x, y, z in slips]
        self._k, self._dt = 0, dt

    def step(self, v_world: Sequence[float], yaw_true: float, dt: float) -> None:
        # Plain floats: this runs every physics step, where numpy's per-call cost dominates.
        k = self._k
        if k >= len(self._factors) or dt != self._dt:
            self._prepare(dt)
            k = 0
        self._k = k + 1
        f0, f1, f2 = self._factors[k]
        c, s = math.cos(yaw_true), math.sin(yaw_true)
        vx, vy, w = v_world[0], v_world[1], v_world[2]
        fwd, left = (c * vx + s * vy) * f0, (-s * vx + c * vy) * f1  # what the wheels turn through
        w = w * f2 + self.yaw_bias
        x, y, yaw = self.pose
        yaw += w * dt
        ce, se = math.cos(yaw), math.sin(yaw)
        self.pose = [x + (ce * fwd - se * left) * dt, y + (se * fwd + ce * left) * dt, yaw]


@dataclass(frozen=True)
class SensorModels:
    """One episode's seeded sensor-model states (``None``: that sensor is ideal)."""

    ft: FTModel | None
    camera: CameraModel | None
    laser: LaserModel | None
    odometry: OdometryModel | None
