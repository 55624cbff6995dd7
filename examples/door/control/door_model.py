"""The door's kinematic model: a vertical hinge axis, estimated, and the pull it implies.

The prior (a door model a real system would hold): the lever is grasped ``grip_to_spindle``
from its spindle, the spindle is ``spindle_to_hinge`` from the hinge along the door and
``face_offset`` in front of the door face, and the hinge is on the robot's right. From the
tool pose at the start of the pull (tool z along the door normal) this gives a first
hinge estimate; as the door swings, :meth:`DoorModel.observe` refits the hinge as the
centre of the circle the grasp point draws (algebraic least squares, Kåsa's fit), so
model errors shrink as the door opens. :meth:`pull_twist` is the model-based command:
the tangential velocity of a door turning at ``rate`` about the estimated axis, a radial
correction toward the estimated radius, and the door's own rotation for the tool.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from models.params import DOOR

FloatArray = npt.NDArray[np.float64]

#: Prior geometry of the handle and door (from the door model, not measured).
#: The grasp is at the lever blob's centroid, about mid-lever (lever 0.13 m; measured 0.05).
GRIP_TO_SPINDLE = 0.055
SPINDLE_TO_HINGE = DOOR.handle_spindle_y
FACE_OFFSET = DOOR.handle_standoff


def fit_circle(xy: FloatArray) -> tuple[FloatArray, float]:
    """Least-squares circle through points ``xy`` (N x 2): (centre, radius). Kåsa's algebraic fit."""
    a = np.column_stack([2.0 * xy[:, 0], 2.0 * xy[:, 1], np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:2]
    r = float(np.sqrt(max(sol[2] + c @ c, 0.0)))
    return c, r


@dataclass
class DoorModel:
    """Hinge estimate and pull law (see the module docs)."""

    hinge: FloatArray  #: (x, y) of the vertical hinge axis, world
    radius: float
    start_xy: FloatArray
    sign: float  #: +1: the door opens turning counter-clockwise seen from above
    samples: list[FloatArray] = field(default_factory=list)

    @staticmethod
    def from_grasp(p_tcp: FloatArray, r_tool: FloatArray, spindle_in_tool: FloatArray) -> DoorModel:
        """First estimate from the tool pose at the start of the pull."""
        n = r_tool[:, 2].copy()
        n[2] = 0.0
        n /= np.linalg.norm(n)  # into the door
        hinge_dir = np.cross(n, np.array([0.0, 0.0, 1.0]))  # along the door, toward the hinge (robot's right)
        spindle = p_tcp + r_tool @ spindle_in_tool
        hinge = spindle + FACE_OFFSET * n + SPINDLE_TO_HINGE * hinge_dir
        rel = p_tcp[:2] - hinge[:2]
        tangent = np.array([-rel[1], rel[0]])
        sign = 1.0 if float(tangent @ (-n[:2])) > 0 else -1.0
        return DoorModel(hinge[:2].copy(), float(np.linalg.norm(rel)), p_tcp[:2].copy(), sign)

    def angle(self, p_tcp: FloatArray) -> float:
        """Door angle (rad) the model infers from the grasp point's position."""
        a = self.start_xy - self.hinge
        b = p_tcp[:2] - self.hinge
        ang = np.arctan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        return float(self.sign * ang)

    def observe(self, p_tcp: FloatArray, min_angle: float = 0.5) -> None:
        """Add a grasp-point sample; refit the hinge once the arc is long enough."""
        if not self.samples or np.linalg.norm(p_tcp[:2] - self.samples[-1]) > 0.01:
            self.samples.append(p_tcp[:2].copy())
        if len(self.samples) >= 8 and self.angle(p_tcp) > min_angle:
            c, r = fit_circle(np.array(self.samples))
            # Trust the fit only where it is plausible (a door is 0.6-1.2 m wide).
            if 0.5 < r < 1.3 and np.linalg.norm(c - self.hinge) < 0.1:
                self.hinge, self.radius = c, r

    def pull_twist(self, p_tcp: FloatArray, rate: float, k_radial: float = 2.0) -> FloatArray:
        """World twist (linear; angular) of a door turning at ``rate`` rad/s about the hinge."""
        rel = p_tcp[:2] - self.hinge
        dist = float(np.linalg.norm(rel))
        radial = rel / max(dist, 1e-6)
        tangent = self.sign * np.array([-rel[1], rel[0]])
        lin = rate * tangent + k_radial * (self.radius - dist) * radial
        return np.array([lin[0], lin[1], 0.0, 0.0, 0.0, self.sign * rate])
