"""Forward kinematics and frame Jacobians of base + arm in CasADi, from the Pinocchio model.

The PyPI ``pin`` wheel has no CasADi bindings, so the kinematic chain is rebuilt here
symbolically from the Pinocchio :class:`pinocchio.Model`'s own data: each joint's
placement in its parent (``model.jointPlacements``), its type (prismatic / revolute
about x, y or z) and each operational frame's placement on its joint. The result is a
CasADi ``Function`` ``fk(q) -> (p[3], R[3x3])`` and ``jac(q) -> J[6x9]`` (rows linear;
angular, ``LOCAL_WORLD_ALIGNED`` like :meth:`models.kinematics.Kinematics.jacobian`).
Agreement with Pinocchio is tested to 1e-9 (``tests/door/test_casadi_kinematics.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from models.kinematics import build_model

FloatArray = npt.NDArray[np.float64]

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _const(m: FloatArray) -> ca.SX:
    return ca.SX(ca.DM(np.asarray(m, dtype=float)))


def _rot(axis: int, angle: ca.SX) -> ca.SX:
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == 0:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == 1:
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


@dataclass(frozen=True)
class CasadiKinematics:
    """CasADi functions of one frame of the chain: ``fk(q) -> (p, R)``, ``jac(q) -> J``."""

    frame: str
    nq: int
    fk: ca.Function
    jac: ca.Function

    def position(self, q: FloatArray) -> FloatArray:
        return np.asarray(self.fk(q)[0], dtype=float).reshape(3)

    def rotation(self, q: FloatArray) -> FloatArray:
        return np.asarray(self.fk(q)[1], dtype=float)

    def jacobian(self, q: FloatArray) -> FloatArray:
        return np.asarray(self.jac(q), dtype=float)


def symbolic_chain(model: pin.Model, frame: str, q: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(p, R, J) of ``frame`` as CasADi expressions of ``q`` (one DOF per joint, a serial chain).

    Raises ``ValueError`` naming the joint when the model holds a joint type this
    translation does not know (only 1-DOF prismatic and revolute axes are supported).
    """
    if not model.existFrame(frame):
        raise ValueError(f"the Pinocchio model has no frame {frame!r}")
    placements: list[tuple[ca.SX, ca.SX]] = [(_const(np.zeros(3)), _const(np.eye(3)))]
    axes_world: list[tuple[str, ca.SX, ca.SX]] = []  # (kind, axis in world, origin in world) per joint
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        short = jm.shortname()
        if (
            jm.nq != 1
            or jm.nv != 1
            or not (short.startswith("JointModelP") or short.startswith("JointModelR"))
        ):
            raise ValueError(
                f"joint {model.names[jid]!r} ({short}) is not a 1-DOF prismatic or revolute joint"
            )
        kind, axis_name = short[len("JointModel")], short[-1]
        if axis_name not in _AXES:
            raise ValueError(f"joint {model.names[jid]!r} ({short}): unsupported axis")
        axis = _AXES[axis_name]
        parent = model.parents[jid]
        p_par, r_par = placements[parent]
        plc = model.jointPlacements[jid]
        p_j = p_par + r_par @ _const(plc.translation)
        r_j = r_par @ _const(plc.rotation)
        qi = q[jm.idx_q]
        e = np.zeros(3)
        e[axis] = 1.0
        a_world = r_j @ _const(e)
        axes_world.append((kind, a_world, p_j))
        if kind == "P":
            p_j = p_j + a_world * qi
        else:
            r_j = r_j @ _rot(axis, qi)
        placements.append((p_j, r_j))
    f = model.frames[model.getFrameId(frame)]
    p_par, r_par = placements[f.parentJoint]
    p = p_par + r_par @ _const(f.placement.translation)
    r = r_par @ _const(f.placement.rotation)
    # Columns only for the joints on the frame's path to the root.
    on_path = set()
    j = f.parentJoint
    while j > 0:
        on_path.add(j)
        j = model.parents[j]
    cols = []
    for jid in range(1, model.njoints):
        kind, a, o = axes_world[jid - 1]
        if jid not in on_path:
            cols.append(ca.SX.zeros(6, 1))
        elif kind == "P":
            cols.append(ca.vertcat(a, ca.SX.zeros(3, 1)))
        else:
            cols.append(ca.vertcat(ca.cross(a, p - o), a))
    return p, r, ca.horzcat(*cols)


@lru_cache(maxsize=8)
def casadi_kinematics(frame: str = "tcp") -> CasadiKinematics:
    """CasADi FK and Jacobian of ``frame`` on the default base + arm model (cached)."""
    model = build_model()
    q = ca.SX.sym("q", model.nq)
    p, r, jac = symbolic_chain(model, frame, q)
    return CasadiKinematics(
        frame,
        model.nq,
        ca.Function(f"fk_{frame}", [q], [p, r], ["q"], ["p", "R"]),
        ca.Function(f"jac_{frame}", [q], [jac], ["q"], ["J"]),
    )
