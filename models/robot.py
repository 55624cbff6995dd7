"""Named access to the scene model: indices, commands, sensors, cameras.

Controllers should use :class:`SceneIndex` instead of spelling MuJoCo names:

    model = build_scene(sample_scene(3))
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    command_velocities(data, ix, base=[0.1, 0, 0], arm=np.zeros(6))
    f_world = external_wrench(model, data, ix, frame="world")

Conventions (see also ``models/README.md``):
  * robot configuration ``q`` (9) = base (x, y, yaw in the world) then PUMA joints
    1..6; ``v`` (9) = their rates. These are ``data.qpos[ix.robot_qpos]`` and
    ``data.qvel[ix.robot_qvel]`` and map 1:1 onto the Pinocchio model.
  * actuators ``ix.robot_actuators`` (9) are velocity servos: ctrl = desired joint
    rate (m/s for the base slides, rad/s otherwise), in the same order as ``v``.
    The base slides are world-frame x and y, not body-frame.
  * ``ix.gripper_actuator``: ctrl = desired opening of each finger (m, 0 closed,
    0.045 open).
  * wrenches are (force, torque) 6-vectors; torques are about the F/T sensor origin
    (site ``robot/wrist_ft``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
import numpy.typing as npt

from models.params import ARM, HOME_ARM_Q, HOME_GRIPPER_OPENING
from models.scene import DOOR_PREFIX, ROBOT_PREFIX

__all__ = [
    "ARM_JOINTS",
    "BASE_JOINTS",
    "FINGER_JOINTS",
    "CameraRenderer",
    "ExternalWrench",
    "ModelMismatchError",
    "SceneIndex",
    "base_velocity_in_world",
    "camera_intrinsics",
    "command_gripper",
    "command_velocities",
    "external_wrench",
    "home_qpos",
    "laser_ranges",
    "project_to_pixels",
    "reset_home",
    "wrist_wrench",
]

FloatArray = npt.NDArray[np.float64]

#: Base joint names, in qpos order (world x slide, world y slide, yaw hinge).
BASE_JOINTS: tuple[str, ...] = ("base_x", "base_y", "base_yaw")
#: PUMA joint names, in qpos order.
ARM_JOINTS: tuple[str, ...] = tuple(link.name for link in ARM)
#: Finger joint names (each reads its finger's opening in metres).
FINGER_JOINTS: tuple[str, ...] = ("finger_left", "finger_right")


class ModelMismatchError(ValueError):
    """The model lacks an element these accessors need, or has it in an unexpected layout."""


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """3-vector cross product (numpy.cross costs ~50 us per call; this is on the hot path,
    and plain floats are faster than numpy scalars)."""
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = int(mujoco.mj_name2id(model, obj, name))
    if i < 0:
        kind = str(obj).split(".")[-1].removeprefix("mjOBJ_").lower()
        raise ModelMismatchError(
            f"the model has no {kind} named {name!r}: build it with models.scene.build_scene()"
        )
    return i


def _contiguous(addresses: Sequence[int], what: str) -> slice:
    start = addresses[0]
    if list(addresses) != list(range(start, start + len(addresses))):
        raise ModelMismatchError(f"{what} are not contiguous in the model (addresses {list(addresses)})")
    return slice(start, start + len(addresses))


@dataclass(frozen=True)
class SceneIndex:
    """Indices of everything a controller touches, resolved once from a compiled scene.

    Slices index ``data.qpos`` / ``data.qvel`` / ``data.ctrl`` / ``data.sensordata``;
    ints are MuJoCo ids (sites, bodies, cameras) or scalar addresses.
    """

    base_qpos: slice
    base_qvel: slice
    arm_qpos: slice
    arm_qvel: slice
    robot_qpos: slice
    robot_qvel: slice
    finger_qpos: slice
    finger_qvel: slice
    door_hinge_qpos: int
    door_hinge_qvel: int
    handle_qpos: int
    handle_qvel: int
    latch_qpos: int
    latch_qvel: int
    base_actuators: slice
    arm_actuators: slice
    robot_actuators: slice
    gripper_actuator: int
    wrist_force: slice
    wrist_torque: slice
    laser: slice
    flange_site: int
    wrist_ft_site: int
    tcp_site: int
    handle_grip_site: int
    handle_spindle_site: int
    base_body: int
    gripper_body: int
    door_frame_body: int
    door_leaf_body: int
    handle_body: int
    base_cam: int
    wrist_cam: int
    handle_geoms: tuple[int, ...]
    latch_follower_tendon: int
    latch_jam_eq: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> SceneIndex:
        """Resolve every index; raise :class:`ModelMismatchError` naming what is missing."""
        J, A, S = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_SENSOR

        def joints(names: Sequence[str], prefix: str) -> list[int]:
            return [_id(model, J, prefix + n) for n in names]

        base_j = joints(BASE_JOINTS, ROBOT_PREFIX)
        arm_j = joints(ARM_JOINTS, ROBOT_PREFIX)
        fing_j = joints(FINGER_JOINTS, ROBOT_PREFIX)
        qadr = [int(model.jnt_qposadr[j]) for j in base_j + arm_j]
        vadr = [int(model.jnt_dofadr[j]) for j in base_j + arm_j]
        robot_qpos = _contiguous(qadr, "robot base+arm joint positions")
        robot_qvel = _contiguous(vadr, "robot base+arm joint velocities")
        act = [_id(model, A, ROBOT_PREFIX + n) for n in BASE_JOINTS + ARM_JOINTS]
        robot_act = _contiguous(act, "robot velocity actuators")

        def sensor(name: str) -> slice:
            i = _id(model, S, name)
            adr = int(model.sensor_adr[i])
            return slice(adr, adr + int(model.sensor_dim[i]))

        lasers = []
        k = 0
        while mujoco.mj_name2id(model, S, f"{ROBOT_PREFIX}laser_{k}") >= 0:
            lasers.append(sensor(f"{ROBOT_PREFIX}laser_{k}").start)
            k += 1
        if not lasers:
            raise ModelMismatchError("the model has no laser rangefinders (robot/laser_0 ...)")
        hinge = _id(model, J, DOOR_PREFIX + "hinge")
        handle = _id(model, J, DOOR_PREFIX + "handle")
        latch = _id(model, J, DOOR_PREFIX + "latch")
        handle_body = _id(model, mujoco.mjtObj.mjOBJ_BODY, DOOR_PREFIX + "handle")
        handle_geoms = tuple(int(g) for g in np.flatnonzero(model.geom_bodyid == handle_body))
        E = mujoco.mjtObj.mjOBJ_EQUALITY
        return cls(
            base_qpos=slice(qadr[0], qadr[0] + 3),
            base_qvel=slice(vadr[0], vadr[0] + 3),
            arm_qpos=slice(qadr[3], qadr[3] + 6),
            arm_qvel=slice(vadr[3], vadr[3] + 6),
            robot_qpos=robot_qpos,
            robot_qvel=robot_qvel,
            finger_qpos=_contiguous([int(model.jnt_qposadr[j]) for j in fing_j], "finger joints"),
            finger_qvel=_contiguous([int(model.jnt_dofadr[j]) for j in fing_j], "finger dofs"),
            door_hinge_qpos=int(model.jnt_qposadr[hinge]),
            door_hinge_qvel=int(model.jnt_dofadr[hinge]),
            handle_qpos=int(model.jnt_qposadr[handle]),
            handle_qvel=int(model.jnt_dofadr[handle]),
            latch_qpos=int(model.jnt_qposadr[latch]),
            latch_qvel=int(model.jnt_dofadr[latch]),
            base_actuators=slice(act[0], act[0] + 3),
            arm_actuators=slice(act[3], act[3] + 6),
            robot_actuators=robot_act,
            gripper_actuator=_id(model, A, ROBOT_PREFIX + "gripper"),
            wrist_force=sensor(ROBOT_PREFIX + "wrist_force"),
            wrist_torque=sensor(ROBOT_PREFIX + "wrist_torque"),
            laser=_contiguous(lasers, "laser rangefinders"),
            flange_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, ROBOT_PREFIX + "flange"),
            wrist_ft_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, ROBOT_PREFIX + "wrist_ft"),
            tcp_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, ROBOT_PREFIX + "tcp"),
            handle_grip_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, DOOR_PREFIX + "handle_grip"),
            handle_spindle_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, DOOR_PREFIX + "handle_spindle"),
            base_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_PREFIX + "base"),
            gripper_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_PREFIX + "gripper"),
            door_frame_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, DOOR_PREFIX + "frame"),
            door_leaf_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, DOOR_PREFIX + "leaf"),
            handle_body=handle_body,
            base_cam=_id(model, mujoco.mjtObj.mjOBJ_CAMERA, ROBOT_PREFIX + "base_cam"),
            wrist_cam=_id(model, mujoco.mjtObj.mjOBJ_CAMERA, ROBOT_PREFIX + "wrist_cam"),
            handle_geoms=handle_geoms,
            latch_follower_tendon=_id(model, mujoco.mjtObj.mjOBJ_TENDON, DOOR_PREFIX + "latch_follower"),
            latch_jam_eq=_id(model, E, DOOR_PREFIX + "latch_jam"),
        )


def home_qpos(base: Sequence[float] = (0.0, 0.0, 0.0)) -> FloatArray:
    """Robot configuration (9: base x, y, yaw, then the PUMA joints) of the home pose."""
    if len(base) != 3:
        raise ValueError(f"home_qpos: base must be (x, y, yaw), got {len(base)} values")
    return np.concatenate([np.asarray(base, dtype=float), np.asarray(HOME_ARM_Q, dtype=float)])


def reset_home(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    ix: SceneIndex,
    base: Sequence[float] = (0.0, 0.0, 0.0),
) -> None:
    """Reset ``data`` and put the robot in its home pose, at rest, gripper open, door shut."""
    mujoco.mj_resetData(model, data)
    data.qpos[ix.robot_qpos] = home_qpos(base)
    data.qpos[ix.finger_qpos] = HOME_GRIPPER_OPENING
    data.ctrl[:] = 0.0
    data.ctrl[ix.gripper_actuator] = HOME_GRIPPER_OPENING
    mujoco.mj_forward(model, data)


def command_velocities(
    data: mujoco.MjData,
    ix: SceneIndex,
    base: Sequence[float] | FloatArray,
    arm: Sequence[float] | FloatArray,
) -> None:
    """Set the velocity servo commands.

    ``base`` = (ẋ, ẏ in the world frame, m/s; yaw rate, rad/s); ``arm`` = six joint
    rates (rad/s). MuJoCo clips each to its actuator's ``ctrlrange`` (the joint
    velocity limits in :mod:`models.params`).
    """
    b = np.asarray(base, dtype=float)
    a = np.asarray(arm, dtype=float)
    if b.shape != (3,) or a.shape != (6,):
        raise ValueError(f"command_velocities: need base (3,) and arm (6,), got {b.shape} and {a.shape}")
    data.ctrl[ix.base_actuators] = b
    data.ctrl[ix.arm_actuators] = a


def base_velocity_in_world(yaw: float, body_velocity: Sequence[float] | FloatArray) -> FloatArray:
    """Convert a base velocity in the base's own frame (forward, left, yaw rate) into the
    world-frame (ẋ, ẏ, yaw rate) the base actuators take, at base heading ``yaw``."""
    v = np.asarray(body_velocity, dtype=float)
    if v.shape != (3,):
        raise ValueError(f"base_velocity_in_world: need (forward, left, yaw rate), got shape {v.shape}")
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def command_gripper(data: mujoco.MjData, ix: SceneIndex, opening: float) -> None:
    """Command each finger's opening (m; 0 = closed, 0.045 = fully open)."""
    data.ctrl[ix.gripper_actuator] = float(opening)


def laser_ranges(data: mujoco.MjData, ix: SceneIndex) -> FloatArray:
    """Distances (m) read by the laser beams, in the order of ``params.LASER.angles``; -1 = no hit."""
    return np.array(data.sensordata[ix.laser], dtype=float)


def wrist_wrench(
    data: mujoco.MjData, ix: SceneIndex, frame: Literal["sensor", "world"] = "sensor"
) -> FloatArray:
    """The raw F/T reading (force, torque), as MuJoCo's force/torque sensors define it.

    It is the wrench the arm (parent side) exerts on the gripper (child side) at the
    sensor origin, so it includes the gripper's weight and inertia. ``frame``
    chooses the axes: the sensor's own or the world's (the point stays the sensor
    origin).
    """
    w = np.concatenate([data.sensordata[ix.wrist_force], data.sensordata[ix.wrist_torque]])
    if frame == "sensor":
        return w
    if frame == "world":
        r = data.site_xmat[ix.wrist_ft_site].reshape(3, 3)
        return np.concatenate([r @ w[:3], r @ w[3:]])
    raise ValueError(f"wrist_wrench: frame must be 'sensor' or 'world', got {frame!r}")


def external_wrench(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    ix: SceneIndex,
    frame: Literal["sensor", "world"] = "world",
) -> FloatArray:
    """The wrench the environment applies to the gripper, from the F/T reading.

    Tool-weight compensated the way a real F/T sensor is used: the static load of
    everything beyond the sensor (mass and current centre of mass, fingers
    included) is removed and the sign flipped, so pushing the gripper against the
    door reads as a force pointing back at the robot. Quasi-static: the gripper's
    own acceleration appears as a (small) apparent contact wrench, as on real
    hardware. Torque about the sensor origin; axes per ``frame``. Requires
    ``mj_forward`` / ``mj_step`` to have run (sensors and subtree COMs current).
    A loop that reads it every step should hold an :class:`ExternalWrench`.
    """
    if frame not in ("sensor", "world"):
        raise ValueError(f"external_wrench: frame must be 'sensor' or 'world', got {frame!r}")
    return ExternalWrench(model, data, ix).read(frame)


class ExternalWrench:
    """:func:`external_wrench` of one ``(model, data)``, with its views into the data
    resolved once (the device layer reads it every physics step). The gripper's mass
    and gravity are read at construction: they are model constants."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, ix: SceneIndex) -> None:
        body = ix.gripper_body
        self._rot = data.site_xmat[ix.wrist_ft_site].reshape(3, 3)  # views: current after each step
        self._force = data.sensordata[ix.wrist_force]
        self._torque = data.sensordata[ix.wrist_torque]
        self._com = data.subtree_com[body]
        self._origin = data.site_xpos[ix.wrist_ft_site]
        self._weight = model.body_subtreemass[body] * model.opt.gravity

    def force(self) -> FloatArray:
        """The force part of :meth:`read` (world axes), without the torque."""
        return -(self._rot @ self._force) - self._weight

    def read(self, frame: Literal["sensor", "world"] = "world") -> FloatArray:
        """The wrench now, in ``frame`` axes (see :func:`external_wrench`)."""
        r, weight = self._rot, self._weight
        ext_f = -(r @ self._force) - weight
        ext_t = -(r @ self._torque) - _cross(self._com - self._origin, weight)
        if frame == "world":
            return np.concatenate((ext_f, ext_t))
        if frame == "sensor":
            return np.concatenate((r.T @ ext_f, r.T @ ext_t))
        raise ValueError(f"external_wrench: frame must be 'sensor' or 'world', got {frame!r}")


def camera_intrinsics(model: mujoco.MjModel, camera: int, width: int, height: int) -> FloatArray:
    """3 x 3 pinhole matrix K of a MuJoCo camera rendered at ``width`` x ``height``.

    Pixel (u right, v down) of a point at ``p_c`` in the camera frame (MuJoCo axes:
    x right, y up, looking along -z): ``u = K[0,0] x/(-z) + K[0,2]``,
    ``v = -K[1,1] y/(-z) + K[1,2]``; see :func:`project_to_pixels`.
    """
    fovy = math.radians(float(model.cam_fovy[camera]))
    f = 0.5 * height / math.tan(0.5 * fovy)
    return np.array([[f, 0.0, 0.5 * width], [0.0, f, 0.5 * height], [0.0, 0.0, 1.0]])


def project_to_pixels(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: int,
    point_world: Sequence[float] | FloatArray,
    width: int,
    height: int,
) -> tuple[float, float, float]:
    """(u, v, depth) of a world point in the image of ``camera`` (depth > 0: in front)."""
    r = data.cam_xmat[camera].reshape(3, 3)
    p = r.T @ (np.asarray(point_world, dtype=float) - data.cam_xpos[camera])
    k = camera_intrinsics(model, camera, width, height)
    depth = -float(p[2])
    return (k[0, 0] * p[0] / depth + k[0, 2], -k[1, 1] * p[1] / depth + k[1, 2], depth)


def _ensure_headless_gl() -> None:
    """Use EGL when MuJoCo was imported without MUJOCO_GL and there is no X display.

    MuJoCo chooses its OpenGL backend at import time (GLFW by default), and GLFW
    cannot open a context on a headless machine; EGL can. ``models/__init__.py``
    sets MUJOCO_GL=egl, but a caller may have imported mujoco first.
    """
    import sys

    from mujoco.rendering.classic import gl_context

    current = getattr(gl_context, "GLContext", None)
    module = getattr(current, "__module__", "") or ""
    headless = sys.platform.startswith("linux") and not os.environ.get("DISPLAY")
    if headless and module.startswith("mujoco.glfw"):
        from mujoco.egl import GLContext as EglContext

        gl_context.GLContext = EglContext


class CameraRenderer:
    """Offscreen RGB images from the robot's cameras (EGL by default, CPU-side).

    Renders what a real camera would see: laser rays and site markers are hidden.
    About 20-35 ms for 320 x 240 on this machine's software (llvmpipe) OpenGL.

    One OpenGL context per instance: create it once and reuse it; call
    :meth:`close` (or use it as a context manager) when done.
    """

    def __init__(self, model: mujoco.MjModel, width: int = 320, height: int = 240) -> None:
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(
                f"CameraRenderer: {width}x{height} exceeds the model's offscreen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight} "
                "(raise <visual><global offwidth=... offheight=...> in models/mjcf_gen.py)"
            )
        self._model = model
        _ensure_headless_gl()
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        # What a real camera sees: no laser rays, no site markers.
        self._option = mujoco.MjvOption()
        self._option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self._option.sitegroup[:] = 0

    def render(self, data: mujoco.MjData, camera: int | str) -> npt.NDArray[np.uint8]:
        """An (height, width, 3) uint8 image from ``camera`` (id or full name, e.g. 'robot/wrist_cam')."""
        self._renderer.update_scene(data, camera=camera, scene_option=self._option)
        return np.asarray(self._renderer.render(), dtype=np.uint8).copy()

    def segmentation(self, data: mujoco.MjData, camera: int | str) -> npt.NDArray[np.int32]:
        """(height, width) ids of the geom seen at each pixel (-1: none). Ground truth, for
        checking a perception pipeline, never for feeding a controller."""
        self._renderer.enable_segmentation_rendering()
        try:
            self._renderer.update_scene(data, camera=camera, scene_option=self._option)
            seg = np.asarray(self._renderer.render())
        finally:
            self._renderer.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        """Release the OpenGL context."""
        self._renderer.close()

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
