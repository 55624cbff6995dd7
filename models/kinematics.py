"""Pinocchio model of the base + PUMA 560, built from :mod:`models.params`.

The same numbers as the MJCF (both are generated from ``models.params``), with the
same frames, so kinematics and rigid-body dynamics agree with MuJoCo
(``tests/models/test_kinematics_agree.py`` checks FK, frame Jacobians and the
joint-space inertia matrix).

Configuration and velocity (nq = nv = 9, no quaternions or angle wrapping):
``q = (x, y, yaw, q1 .. q6)``: base prismatic x, prismatic y (world axes), revolute
z, then the PUMA joints. This is exactly MuJoCo's ``qpos[ix.robot_qpos]``, and
``v = qvel[ix.robot_qvel]``: see :func:`q_from_mujoco`.

Operational frames (all ``pinocchio.FrameType.OP_FRAME`` on joint ``j6`` unless
said otherwise), identical to the MuJoCo sites/cameras of the same name:
  * ``flange``: the PUMA tool flange, 56.25 mm along z6 from the wrist centre;
  * ``wrist_ft``: F/T sensor measurement frame (site ``robot/wrist_ft``);
  * ``tcp``: tool centre point between the fingers (site ``robot/tcp``); z is the
    approach direction, the fingers close along y;
  * ``wrist_cam`` / ``base_cam`` (on joint ``base_yaw``): camera frames in MuJoCo's
    convention (the camera looks along its -z, image y up).

Jacobians are 6 x 9, rows (linear; angular). ``reference="world"`` gives
``LOCAL_WORLD_ALIGNED`` (velocity of the frame origin and angular velocity, both
in world axes: what ``mj_jacSite`` returns); ``reference="local"`` gives both in
the frame's own axes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from models.params import ARM, BASE, CAMERAS, FT_SENSOR, GRIPPER, HOME_GRIPPER_OPENING

__all__ = [
    "NQ",
    "OPERATIONAL_FRAMES",
    "TOOL_FRAME",
    "Kinematics",
    "build_model",
    "default_kinematics",
    "fk",
    "jacobian",
    "q_from_mujoco",
    "q_to_mujoco",
    "v_from_mujoco",
]

FloatArray = npt.NDArray[np.float64]

#: Size of q and v (base 3 + arm 6).
NQ = 9
#: The tool frame used by default.
TOOL_FRAME = "tcp"
#: Operational frames the model carries.
OPERATIONAL_FRAMES: tuple[str, ...] = ("flange", "wrist_ft", "tcp", "wrist_cam", "base_cam")


def _rot_x(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _camera_rotation(xyaxes: Sequence[float]) -> FloatArray:
    """MJCF ``xyaxes`` -> rotation matrix (columns x, y, z), as MuJoCo orthonormalises it."""
    x = np.asarray(xyaxes[:3], dtype=float)
    y = np.asarray(xyaxes[3:], dtype=float)
    x = x / np.linalg.norm(x)
    y = y - x * float(x @ y)
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _box_inertia(mass: float, half: Sequence[float], pos: Sequence[float]) -> pin.Inertia:
    sx, sy, sz = (2.0 * h for h in half)
    return pin.Inertia(
        mass,
        np.asarray(pos, dtype=float),
        np.diag([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2]) * (mass / 12.0),
    )


def build_model(gripper_opening: float = HOME_GRIPPER_OPENING) -> pin.Model:
    """The Pinocchio model of base + arm (+ F/T sensor and gripper as a rigid load on j6).

    ``gripper_opening`` (m per finger) places the finger masses; it only affects
    dynamics, never kinematics. Joint limits (position, velocity, effort) and
    armature are those of the MJCF; base velocity/effort limits are the base servo's.
    """
    if not 0.0 <= gripper_opening <= GRIPPER.max_opening:
        raise ValueError(
            f"build_model: gripper_opening must be in [0, {GRIPPER.max_opening}] m, got {gripper_opening!r}"
        )
    model = pin.Model()
    model.name = "xr4000_puma560"
    inf = 1e10
    b = BASE

    def add(parent: int, jm: object, placement: pin.SE3, name: str,
            effort: float, velocity: float, lo: float, hi: float) -> int:
        jid = int(model.addJoint(parent, jm, placement, name,
                                 np.array([effort]), np.array([velocity]), np.array([lo]), np.array([hi])))
        model.addJointFrame(jid)
        return jid

    eye = pin.SE3.Identity()
    jx = add(0, pin.JointModelPX(), eye, "base_x", b.force_limit_xy, b.velocity_limit_xy, -inf, inf)
    jy = add(jx, pin.JointModelPY(), eye, "base_y", b.force_limit_xy, b.velocity_limit_xy, -inf, inf)
    jyaw = add(jy, pin.JointModelRZ(), eye, "base_yaw", b.torque_limit_yaw, b.velocity_limit_yaw, -inf, inf)
    base_inertia = pin.Inertia(b.mass, np.array(b.com), np.diag(b.inertia))
    model.appendBodyToJoint(jyaw, base_inertia, eye)

    parent = jyaw
    placement = pin.SE3(np.eye(3), np.array(b.arm_mount, dtype=float))
    for link in ARM:
        jid = add(parent, pin.JointModelRZ(), placement, link.name,
                  link.torque_limit, link.velocity_limit, link.qlim[0], link.qlim[1])
        rot = _rot_x(link.alpha)
        dh_origin = np.array([link.a, 0.0, link.d])
        com = dh_origin + rot @ np.asarray(link.com)
        inertia = rot @ np.diag(link.inertia) @ rot.T
        model.appendBodyToJoint(jid, pin.Inertia(link.mass, com, inertia), pin.SE3.Identity())
        model.armature[model.joints[jid].idx_v] = link.armature
        placement = pin.SE3(rot, dh_origin)
        parent = jid
    j6 = parent
    # ``placement`` is now DH frame 6 in joint-6 coordinates.
    flange = placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, FT_SENSOR.flange_offset]))
    gripper = flange * pin.SE3(np.eye(3), np.array([0.0, 0.0, FT_SENSOR.thickness]))

    # Rigid loads beyond the wrist, exactly as the MJCF geoms define them.
    ft = FT_SENSOR
    r, h = ft.radius, ft.thickness
    sensor_inertia = pin.Inertia(
        ft.mass, np.array([0.0, 0.0, h / 2.0]),
        np.diag([ft.mass * (3 * r * r + h * h) / 12.0] * 2 + [ft.mass * r * r / 2.0]),
    )
    model.appendBodyToJoint(j6, sensor_inertia, flange)
    px, py, pz = GRIPPER.palm_half_size
    fx, fy, fz = GRIPPER.finger_half_size
    model.appendBodyToJoint(j6, _box_inertia(GRIPPER.palm_mass, (px, py, pz), (0.0, 0.0, pz)), gripper)
    finger_z = 2.0 * pz + fz
    for side in (1.0, -1.0):
        y = side * (gripper_opening + fy)
        finger = _box_inertia(GRIPPER.finger_mass, (fx, fy, fz), (0.0, y, finger_z))
        model.appendBodyToJoint(j6, finger, gripper)
        lip_y = side * (gripper_opening - GRIPPER.lip_depth / 2.0)
        lip_z = finger_z + fz - GRIPPER.lip_length / 2.0
        lip_half = (fx, GRIPPER.lip_depth / 2.0, GRIPPER.lip_length / 2.0)
        model.appendBodyToJoint(j6, _box_inertia(GRIPPER.lip_mass, lip_half, (0.0, lip_y, lip_z)), gripper)

    op = pin.FrameType.OP_FRAME
    j6_frame = model.getFrameId("j6")
    model.addFrame(pin.Frame("flange", j6, j6_frame, flange, op), False)
    model.addFrame(pin.Frame("wrist_ft", j6, j6_frame, gripper, op), False)
    tcp = gripper * pin.SE3(np.eye(3), np.array([0.0, 0.0, GRIPPER.tcp_z]))
    model.addFrame(pin.Frame("tcp", j6, j6_frame, tcp, op), False)
    for cam in CAMERAS:
        local = pin.SE3(_camera_rotation(cam.xyaxes), np.asarray(cam.pos, dtype=float))
        if cam.body == "gripper":
            model.addFrame(pin.Frame(cam.name, j6, j6_frame, gripper * local, op), False)
        elif cam.body == "base":
            model.addFrame(pin.Frame(cam.name, jyaw, model.getFrameId("base_yaw"), local, op), False)
        else:  # pragma: no cover - params are fixed
            raise ValueError(f"camera {cam.name}: unknown body {cam.body!r}")
    return model


class Kinematics:
    """Forward kinematics and Jacobians on one Pinocchio model, with its own ``pin.Data``.

    Not thread-safe (it reuses its Data); make one per thread.
    """

    def __init__(self, model: pin.Model | None = None) -> None:
        self.model: pin.Model = build_model() if model is None else model
        self.data: pin.Data = self.model.createData()
        self._frame_ids = {f.name: i for i, f in enumerate(self.model.frames)}

    def frame_id(self, name: str) -> int:
        """Id of a frame; ``KeyError`` naming the frames there are if unknown."""
        try:
            return self._frame_ids[name]
        except KeyError:
            known = ", ".join(OPERATIONAL_FRAMES)
            raise KeyError(f"no frame {name!r}; operational frames: {known}") from None

    def _q(self, q: Sequence[float] | FloatArray) -> FloatArray:
        arr = np.asarray(q, dtype=float)
        if arr.shape != (NQ,):
            raise ValueError(f"q must have shape ({NQ},) (base x, y, yaw, q1..q6), got {arr.shape}")
        return arr

    def fk(self, q: Sequence[float] | FloatArray, frame: str = TOOL_FRAME) -> pin.SE3:
        """World pose of ``frame`` at configuration ``q``."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self._q(q))
        return pin.updateFramePlacement(self.model, self.data, fid).copy()

    def jacobian(
        self,
        q: Sequence[float] | FloatArray,
        frame: str = TOOL_FRAME,
        reference: Literal["world", "local"] = "world",
    ) -> FloatArray:
        """6 x 9 frame Jacobian (linear rows first). ``world``: LOCAL_WORLD_ALIGNED; ``local``: LOCAL."""
        if reference == "world":
            rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        elif reference == "local":
            rf = pin.ReferenceFrame.LOCAL
        else:
            raise ValueError(f"reference must be 'world' or 'local', got {reference!r}")
        return np.array(pin.computeFrameJacobian(self.model, self.data, self._q(q), self.frame_id(frame), rf))

    def mass_matrix(self, q: Sequence[float] | FloatArray) -> FloatArray:
        """9 x 9 joint-space inertia matrix (armature included), symmetric."""
        m = pin.crba(self.model, self.data, self._q(q))
        m = np.triu(m) + np.triu(m, 1).T
        return np.asarray(m)


@lru_cache(maxsize=1)
def default_kinematics() -> Kinematics:
    """A shared :class:`Kinematics` on the default model (for scripts; controllers should own one)."""
    return Kinematics()


def fk(q: Sequence[float] | FloatArray, frame: str = TOOL_FRAME) -> pin.SE3:
    """World pose of ``frame`` (default the tool centre point) at ``q``."""
    return default_kinematics().fk(q, frame)


def jacobian(
    q: Sequence[float] | FloatArray, frame: str = TOOL_FRAME, reference: Literal["world", "local"] = "world"
) -> FloatArray:
    """6 x 9 Jacobian of ``frame`` at ``q`` (see :meth:`Kinematics.jacobian`)."""
    return default_kinematics().jacobian(q, frame, reference)


def q_from_mujoco(qpos: FloatArray, robot_qpos: slice) -> FloatArray:
    """Pinocchio q from a MuJoCo qpos (``robot_qpos`` = ``SceneIndex.robot_qpos``): a copy, same order."""
    return np.array(qpos[robot_qpos], dtype=float)


def v_from_mujoco(qvel: FloatArray, robot_qvel: slice) -> FloatArray:
    """Pinocchio v from a MuJoCo qvel (``robot_qvel`` = ``SceneIndex.robot_qvel``): a copy, same order."""
    return np.array(qvel[robot_qvel], dtype=float)


def q_to_mujoco(q: Sequence[float] | FloatArray, qpos: FloatArray, robot_qpos: slice) -> None:
    """Write Pinocchio q into a MuJoCo qpos in place."""
    arr = np.asarray(q, dtype=float)
    if arr.shape != (NQ,):
        raise ValueError(f"q must have shape ({NQ},), got {arr.shape}")
    qpos[robot_qpos] = arr
