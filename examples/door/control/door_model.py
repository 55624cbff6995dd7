"""The door's kinematic model: what perception estimated about the door, a hinge axis, the pull.

Nothing here is read from the door's description: :class:`DoorBelief` holds what the
robot's sensors told it (the door plane from the laser, the lever's point and its
spindle end from the wrist camera, the hinge side from the lever's direction), and the
one number nobody sensed yet -- the spindle-to-hinge distance -- starts as a typical
door's (``spindle_to_hinge_guess``) and is measured from the arc once the door moves.

From the grasp at the start of the pull, :meth:`DoorModel.from_grasp` puts the hinge on
the door plane, ``spindle_to_hinge_guess`` from the spindle towards the hinge side. As the
door swings, :meth:`DoorModel.observe` refits the hinge from the arc the grasp point
draws: its place along the door and its depth behind the face (the pin sits in the
leaf's thickness or the frame's rebate, not on the face), two unknowns of a linear fit
(each sample p satisfies ``c . (p - p0) = (|p|^2 - |p0|^2) / 2`` for the centre ``c``),
each bounded around the first estimate. :meth:`pull_twist` is the model-based command: the tangential
velocity of a door turning at ``rate`` about the estimated axis, a radial correction
toward the estimated radius, and the door's own rotation for the tool.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def ray_plane(
    origin: FloatArray, direction: FloatArray, point: FloatArray, normal: FloatArray
) -> FloatArray | None:
    """Where the ray ``origin + s direction`` (s > 0) meets the plane through ``point``; None if never."""
    denom = float(direction @ normal)
    if abs(denom) < 1e-6:
        return None
    s = float((point - origin) @ normal) / denom
    return None if s <= 0 else origin + s * direction


@dataclass
class DoorBelief:
    """What the robot's perception has estimated about the door (world frame; ``None``: not yet).

    Written by the controllers that perceive (the approach locates the lever), read by
    those that act on it (the press, the door model); one object per robot host, the
    way a perception module keeps its last estimate.
    """

    face_point: FloatArray | None = None  #: a point on the door's face (laser)
    normal: FloatArray | None = None  #: unit, horizontal, into the door
    lever: FloatArray | None = None  #: the lever point the approach aims at (blob centroid)
    spindle_ray: tuple[FloatArray, FloatArray] | None = None  #: camera ray through the spindle end
    hinge_dir: FloatArray | None = None  #: unit, along the door from the spindle towards the hinge
    lever_length: float | None = None  #: spindle axis to tip (m)
    standoff: float | None = None  #: door face to lever axis (m), measured at the grasp

    @property
    def complete(self) -> bool:
        """Everything the press and the pull need is known."""
        return (
            self.face_point is not None
            and self.normal is not None
            and self.spindle_ray is not None
            and self.hinge_dir is not None
        )

    def spindle_near(self, p: FloatArray) -> FloatArray | None:
        """The spindle axis where it crosses the plane through ``p`` parallel to the door."""
        if self.spindle_ray is None or self.normal is None:
            return None
        return ray_plane(self.spindle_ray[0], self.spindle_ray[1], p, self.normal)

    def depth_of(self, p: FloatArray) -> float:
        """How far ``p`` is in front of the door's face (m)."""
        assert self.face_point is not None and self.normal is not None
        return float((self.face_point - p) @ self.normal)


@dataclass
class DoorModel:
    """Hinge estimate and pull law (see the module docs).

    :meth:`observe` keeps the arc fit's normal equations as running sums over the samples
    (O(1) a tick, where a batch least-squares fit over every sample grew with the pull);
    :meth:`batch_fit` is that batch fit, for comparison. The sums are in the frame of
    ``start_xy``, ``along`` and ``first``, which stay as :meth:`from_grasp` set them."""

    hinge: FloatArray  #: (x, y) of the vertical hinge axis, world
    radius: float
    start_xy: FloatArray
    sign: float  #: +1: the door opens turning counter-clockwise seen from above
    along: FloatArray = field(default_factory=lambda: np.zeros(2))  #: unit (x, y) along the door to the hinge
    first: FloatArray = field(default_factory=lambda: np.zeros(2))  #: the first hinge estimate
    samples: list[FloatArray] = field(default_factory=list)
    #: The fit's normal equations: sums of a a^T (aa, ab, bb) and of a e (ae, be) over the
    #: samples, a = (d . along, d . across), d = sample - start_xy (see :meth:`observe`).
    sums: list[float] = field(default_factory=lambda: [0.0] * 5)
    #: (samples, max_shift, max_depth) of the latest refit: :meth:`observe` refits once each.
    refitted: tuple[int, float, float] | None = field(default=None, repr=False)

    @staticmethod
    def from_grasp(p_tcp: FloatArray, belief: DoorBelief, spindle_to_hinge: float) -> DoorModel:
        """First estimate from the grasp point at the start of the pull and the belief
        (which must be :attr:`~DoorBelief.complete`)."""
        assert belief.complete and belief.hinge_dir is not None and belief.normal is not None
        spindle = belief.spindle_near(p_tcp)
        if spindle is None:
            spindle = p_tcp
        n = belief.normal
        on_face = spindle + belief.depth_of(spindle) * n
        hinge = on_face + spindle_to_hinge * belief.hinge_dir
        rel = p_tcp[:2] - hinge[:2]
        tangent = np.array([-rel[1], rel[0]])
        sign = 1.0 if float(tangent @ (-n[:2])) > 0 else -1.0
        along = belief.hinge_dir[:2] / np.linalg.norm(belief.hinge_dir[:2])
        return DoorModel(
            hinge[:2].copy(), float(np.linalg.norm(rel)), p_tcp[:2].copy(), sign, along, hinge[:2].copy()
        )

    def angle(self, p_tcp: FloatArray) -> float:
        """Door angle (rad) the model infers from the grasp point's position."""
        # Plain floats: a handful of numpy calls on 2-vectors cost more than the arithmetic.
        hx, hy = self.hinge.tolist()
        sx, sy = self.start_xy.tolist()
        ax, ay = sx - hx, sy - hy
        bx, by = float(p_tcp[0]) - hx, float(p_tcp[1]) - hy
        return self.sign * math.atan2(ax * by - ay * bx, ax * bx + ay * by)

    def _add_sample(self, x: float, y: float) -> None:
        """Append a sample and add its row to the normal equations' sums."""
        self.samples.append(np.array([x, y]))
        sx, sy = self.start_xy.tolist()
        lx, ly = self.along.tolist()
        fx, fy = self.first.tolist()
        dx, dy = x - sx, y - sy
        a, b = dx * lx + dy * ly, dx * -ly + dy * lx  # across = (-along_y, along_x)
        # The fit's right-hand side (|p|^2 - |p0|^2) / 2 - d . first, as d . (p0 - first) +
        # |d|^2 / 2: the same number without the cancellation of two squared positions.
        e = dx * (sx - fx) + dy * (sy - fy) + 0.5 * (dx * dx + dy * dy)
        s = self.sums
        s[0] += a * a
        s[1] += a * b
        s[2] += b * b
        s[3] += a * e
        s[4] += b * e

    def fit(self) -> tuple[float, float] | None:
        """The arc fit (t along the door, u across it, from ``first``) from the running sums;
        None when the samples do not determine it (all on one line through the start)."""
        aa, ab, bb, ae, be = self.sums
        det = aa * bb - ab * ab
        if not det > 1e-12 * max(aa * bb, 1e-300):
            return None
        return (bb * ae - ab * be) / det, (aa * be - ab * ae) / det

    def batch_fit(self) -> tuple[float, float]:
        """The same fit by least squares over every sample (what :meth:`fit` keeps O(1))."""
        d = np.array(self.samples) - self.start_xy
        across = np.array([-self.along[1], self.along[0]])
        a = np.column_stack((d @ self.along, d @ across))
        e = 0.5 * ((np.array(self.samples) ** 2).sum(axis=1) - self.start_xy @ self.start_xy) - d @ self.first
        (t, u), *_ = np.linalg.lstsq(a, e, rcond=None)
        return float(t), float(u)

    def observe(
        self,
        p_tcp: FloatArray,
        min_angle: float = 0.25,
        max_shift: float = 0.25,
        max_depth: float = 0.08,
    ) -> None:
        """Add a grasp-point sample; refit the hinge once the arc is long enough
        (``min_angle``): its place along the door within ``max_shift`` of the first
        estimate and its depth behind the door's face within ``max_depth`` of it. Both are
        fitted: the hinge pin is not on the face (it sits in the leaf's thickness, a
        frame's rebate, a few cm), and a centre held on the face line by a 2 cm error
        would bend a 0.25 rad arc's fit by 0.1-0.15 m along the door (the arc's first
        metres run along the door normal, which fixes the depth far better than the
        distance). Each sample p satisfies ``c . (p - p0) = (|p|^2 - |p0|^2) / 2`` for
        the centre ``c = first + t along + u across``: linear in (t, u), solved from the
        normal equations' running sums (:meth:`fit`)."""
        x, y = float(p_tcp[0]), float(p_tcp[1])
        if not self.samples:
            self._add_sample(x, y)
        else:
            lx, ly = self.samples[-1].tolist()
            if math.hypot(x - lx, y - ly) > 0.005:
                self._add_sample(x, y)
        if len(self.samples) < 8 or self.angle(p_tcp) < min_angle:
            return
        # Once per set of samples: a refit on the same samples and bounds would set the
        # same hinge again (the grasp point adds one every 5 mm, ~12 ticks at 0.2 m/s).
        key = (len(self.samples), max_shift, max_depth)
        if key == self.refitted:
            return
        self.refitted = key
        tu = self.fit()
        if tu is None:
            return
        t, u = tu
        if abs(t) < max_shift and abs(u) < max_depth:
            fx, fy = self.first.tolist()
            lx, ly = self.along.tolist()
            hx, hy = fx + t * lx - u * ly, fy + t * ly + u * lx
            self.hinge = np.array([hx, hy])
            sx, sy = self.start_xy.tolist()
            self.radius = math.hypot(sx - hx, sy - hy)

    def pull_twist(self, p_tcp: FloatArray, rate: float, k_radial: float = 2.0) -> FloatArray:
        """World twist (linear; angular) of a door turning at ``rate`` rad/s about the hinge."""
        hx, hy = self.hinge.tolist()
        rx, ry = float(p_tcp[0]) - hx, float(p_tcp[1]) - hy
        dist = math.hypot(rx, ry)
        inv = 1.0 / max(dist, 1e-6)
        radial = k_radial * (self.radius - dist) * inv
        tangent = rate * self.sign
        return np.array(
            [-tangent * ry + radial * rx, tangent * rx + radial * ry, 0.0, 0.0, 0.0, self.sign * rate]
        )


@dataclass
class PullPace:
    """Keeps the pull at the door rate the model asks for, under load.

    The tool lags the pull by more the harder the door pulls back: the compliant
    controller yields ``(|F| - 2 N) / 400 N s/m`` along the force, and the velocity servos
    droop under the load (about 0.07 m/s at 60 N). Against a stiff closer that alone
    halves the pull near 70 deg and stalls it at ~60 N. :meth:`speed` measures the grasp
    point's speed over ``window`` s (encoders and odometry) and integrates the shortfall
    against the target (gain ``gain``, 1/s) into a boost of the commanded speed, capped
    at ``cap`` (the pull's top speed, where the force-saturated admittance stalls the
    pull under the force limit): a stiff door is pulled harder, a jammed one no harder
    than the cap allows.
    """

    cap: float  #: m/s, the commanded speed's ceiling
    window: float = 0.1  #: s
    gain: float = 3.0  #: 1/s
    boost: float = 0.0  #: m/s, added to the target
    #: (time, x, y, z) of the grasp point over the last ``window`` (plain floats: cheaper
    #: at 500 Hz than a copied array and a norm).
    history: deque[tuple[float, float, float, float]] = field(default_factory=deque)

    def speed(self, now: float, p_tcp: FloatArray, target: float, dt: float) -> float:
        """The speed (m/s) to command for a ``target`` speed, given the grasp point now."""
        x, y, z = p_tcp.tolist()
        self.history.append((now, x, y, z))
        while self.history and now - self.history[0][0] > self.window + 1e-9:
            self.history.popleft()
        t0, x0, y0, z0 = self.history[0]
        if now - t0 < 0.5 * self.window:
            return min(target, self.cap)
        measured = math.hypot(x - x0, y - y0, z - z0) / (now - t0)
        room = max(0.0, self.cap - target)
        self.boost = min(max(self.boost + self.gain * (target - measured) * dt, 0.0), room)
        return min(target + self.boost, self.cap)
