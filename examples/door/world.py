"""The simulated hardware the controllers talk to: one MuJoCo scene, its sensors and actuators.

:class:`World` is the robot's device layer: controllers read sensors (joint encoders,
odometry, the wrist F/T, the laser, the cameras) and write actuator commands through it,
as the paper's controllers talk to their hardware. It holds no control logic and makes
no decisions; data between controllers flows through the runtime's connections.
It also records the signals the report plots (:class:`Recorder`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from models.kinematics import Kinematics
from models.robot import (
    CameraRenderer,
    SceneIndex,
    camera_intrinsics,
    command_gripper,
    external_wrench,
    laser_ranges,
    reset_home,
)

FloatArray = npt.NDArray[np.float64]


@dataclass
class Recorder:
    """Signals sampled by the loop for the report (lists of floats / arrays)."""

    t: list[float] = field(default_factory=list)
    door_angle: list[float] = field(default_factory=list)
    handle_angle: list[float] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    base_vel: list[FloatArray] = field(default_factory=list)
    arm_vel: list[FloatArray] = field(default_factory=list)


class World:
    """The device layer over one MuJoCo model and data (see the module docs)."""

    def __init__(self, model: mujoco.MjModel, *, render_size: tuple[int, int] = (160, 120)) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.ix = SceneIndex.from_model(model)
        reset_home(model, self.data, self.ix)
        self.kin = Kinematics()
        self.render_size = render_size
        self._renderer: CameraRenderer | None = None
        self._view: mujoco.Renderer | None = None
        self._view_cam: mujoco.MjvCamera | None = None
        self._view_opt: mujoco.MjvOption | None = None
        self.recorder = Recorder()
        self._wrench = np.zeros(6)
        self._wrench_time = -1.0
        self.renders = 0
        self.base_cmd = np.zeros(3)
        self.arm_cmd = np.zeros(6)

    # ------------------------------------------------------------ sensors
    def arm_joints(self) -> FloatArray:
        return np.array(self.data.qpos[self.ix.arm_qpos], dtype=float)

    def base_pose(self) -> FloatArray:
        """Odometry: (x, y, yaw) of the base in the world (the start pose is the origin)."""
        return np.array(self.data.qpos[self.ix.base_qpos], dtype=float)

    def q(self) -> FloatArray:
        return np.concatenate([self.base_pose(), self.arm_joints()])

    def tool_pose(self, frame: str = "tcp") -> pin.SE3:
        """The tool pose from the encoders and odometry through the kinematic model."""
        return self.kin.fk(self.q(), frame)

    def wrench(self) -> FloatArray:
        """Wrist F/T reading, tool weight removed, world axes (environment on the gripper).

        Computed once per physics step (every reader at that step gets the same sample)."""
        if self._wrench_time != self.data.time:
            self._wrench = external_wrench(self.model, self.data, self.ix, "world")
            self._wrench_time = self.data.time
        return self._wrench.copy()

    def laser(self) -> FloatArray:
        return laser_ranges(self.data, self.ix)

    def finger_opening(self) -> float:
        return float(self.data.qpos[self.ix.finger_qpos][0])

    def render(self, camera: str = "wrist_cam") -> npt.NDArray[np.uint8]:
        if self._renderer is None:
            self._renderer = CameraRenderer(self.model, *self.render_size)
        self.renders += 1
        cam = self.ix.wrist_cam if camera == "wrist_cam" else self.ix.base_cam
        return self._renderer.render(self.data, cam)

    def render_view(self, size: tuple[int, int] = (200, 150)) -> npt.NDArray[np.uint8]:
        """A third-person view of robot and door (for the report's GIF, not for control)."""
        if self._view is None:
            if self._renderer is None:  # it sets up the headless OpenGL platform first
                self._renderer = CameraRenderer(self.model, *self.render_size)
            self._view = mujoco.Renderer(self.model, size[1], size[0])
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = (0.9, -0.1, 0.8)
            cam.distance, cam.azimuth, cam.elevation = 3.4, 35.0, -20.0
            self._view_cam = cam
            self._view_opt = mujoco.MjvOption()
            self._view_opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self._view.update_scene(self.data, camera=self._view_cam, scene_option=self._view_opt)
        return np.array(self._view.render())

    def camera_matrix(self, camera: str = "wrist_cam") -> FloatArray:
        cam = self.ix.wrist_cam if camera == "wrist_cam" else self.ix.base_cam
        return camera_intrinsics(self.model, cam, *self.render_size)

    # ------------------------------------------------------------ actuators
    def command_base(self, v_world: FloatArray) -> None:
        self.base_cmd = np.asarray(v_world, dtype=float)
        self.data.ctrl[self.ix.base_actuators] = self.base_cmd

    def command_arm(self, qd: FloatArray) -> None:
        self.arm_cmd = np.asarray(qd, dtype=float)
        self.data.ctrl[self.ix.arm_actuators] = self.arm_cmd

    def command_gripper(self, opening: float) -> None:
        command_gripper(self.data, self.ix, opening)

    # ------------------------------------------------------------ ground truth (task and report only)
    def door_angle(self) -> float:
        """Hinge angle (rad): for the task's success metric and the report, never for control."""
        return float(self.data.qpos[self.ix.door_hinge_qpos])

    def handle_angle(self) -> float:
        return float(self.data.qpos[self.ix.handle_qpos])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._view is not None:
            self._view.close()
            self._view = None
