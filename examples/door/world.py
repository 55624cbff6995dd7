"""The simulated hardware the controllers talk to: one MuJoCo scene, its sensors and actuators.

:class:`World` is the robot's device layer: controllers read sensors (joint encoders,
odometry, the wrist F/T, the laser, the cameras) and write actuator commands through it,
as the paper's controllers talk to their hardware. It holds no control logic and makes
no decisions; data between controllers flows through the runtime's connections.
It also records the signals the report plots (:class:`Recorder`).

Sensor models (:class:`models.sensors.SensorSuite`): with the ideal suite (the default)
every reading is the true signal, read at the moment it is asked for. Otherwise the
loop calls :meth:`World.step_sensors` after every physics step: the odometry integrates
the wheels' motion each step, and at every control tick (``suite.tick``) one sample of
every sensor is taken (F/T, laser and odometry through their models, the joint
encoders, the state the camera images) into a buffer; a reading returns the sample
``suite.latency_ticks`` ticks old. The task and the report read ground truth through
the ``true_*`` / ``door_angle`` accessors only.

The wrist camera is a triggered camera: it renders a frame when a controller asks for
one (:meth:`World.render`), so frames come at the rate their reader runs -- the visual
servo's 10 Hz (``Tuning.vs_period``), and the approach's one frame each time it looks --
and never while no controller reads it. A frame shows the state of the sample it is
due with (the same latency as every sensor), one sample a pixel (:data:`CAMERA_MSAA`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import mujoco
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from models.kinematics import Kinematics
from models.params import CAMERAS
from models.robot import (
    CameraRenderer,
    ExternalWrench,
    SceneIndex,
    camera_intrinsics,
    command_gripper,
    laser_ranges,
    reset_home,
)
from models.sensors import SensorSuite

FloatArray = npt.NDArray[np.float64]

#: Image size the cameras are rendered at: the wrist camera's (320 x 240; at 160 x 120 a
#: lever 1.8 m away is under 12 pixels, see examples/door/README.md, "Sensing").
WRIST_IMAGE_SIZE: tuple[int, int] = next((c.width, c.height) for c in CAMERAS if c.name == "wrist_cam")

#: Multisample anti-aliasing of the robot's camera renderer (MSAA samples a pixel; 0:
#: one sample a pixel). The scene's MJCF asks for 4, which the third-person view of the
#: report keeps; on the CPU (llvmpipe) renderer the 4 samples cost three times the
#: rendering of one (about 17 against 5 ms a 320 x 240 frame), and the handle is found
#: as well without them across the scenario distribution, the far doors included
#: (``tests/door/test_door_camera.py``).
CAMERA_MSAA = 0


@dataclass
class Recorder:
    """Signals sampled by the loop for the report (lists of floats / arrays)."""

    t: list[float] = field(default_factory=list)
    door_angle: list[float] = field(default_factory=list)
    handle_angle: list[float] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    base_vel: list[FloatArray] = field(default_factory=list)
    arm_vel: list[FloatArray] = field(default_factory=list)


class SensorSample(NamedTuple):
    """Every sensor's reading at one control tick (as the sensor models report it).

    A named tuple, immutable like a frozen dataclass: one is made every control tick,
    and a frozen dataclass's ``__init__`` (``object.__setattr__`` a field) costs several
    times a tuple's."""

    time: float
    arm: FloatArray
    base: FloatArray
    wrench: FloatArray
    laser: FloatArray
    qpos: FloatArray  #: the state the camera images at this tick


class World:
    """The device layer over one MuJoCo model and data (see the module docs)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        render_size: tuple[int, int] = WRIST_IMAGE_SIZE,
        sensors: SensorSuite | None = None,
    ) -> None:
        self.model = model
        self.sensors = SensorSuite.ideal() if sensors is None else sensors
        self._models = self.sensors.models()
        if self._models.camera is not None:  # this episode's lighting
            scale = self._models.camera.light_scale
            model.light_diffuse[:] *= scale
            model.vis.headlight.diffuse[:] = np.asarray(model.vis.headlight.diffuse) * scale
            model.vis.headlight.ambient[:] = np.asarray(model.vis.headlight.ambient) * scale
        self.data = mujoco.MjData(model)
        self.ix = SceneIndex.from_model(model)
        reset_home(model, self.data, self.ix)
        self._external = ExternalWrench(model, self.data, self.ix)
        self.kin = Kinematics()
        self.render_size = render_size
        self._renderer: CameraRenderer | None = None
        self._view: mujoco.Renderer | None = None
        self._view_cam: mujoco.MjvCamera | None = None
        self._view_opt: mujoco.MjvOption | None = None
        self._view_size: tuple[int, int] = (0, 0)
        self.recorder = Recorder()
        self._wrench = np.zeros(6)
        self._wrench_time = -1.0
        self.renders = 0
        self.base_cmd = np.zeros(3)
        self.arm_cmd = np.zeros(6)
        self._ideal = self.sensors.is_ideal
        self._samples: deque[SensorSample] = deque(maxlen=self.sensors.latency_ticks + 1)
        self._dt = float(model.opt.timestep)
        # The next sample is due at the next tick (less a quarter step of rounding slack).
        self._next_tick = self.sensors.tick - 0.25 * self._dt
        # Views into the data, resolved once (every physics step reads them).
        self._qpos = self.data.qpos
        self._base_ctrl = self.data.ctrl[self.ix.base_actuators]
        self._arm_ctrl = self.data.ctrl[self.ix.arm_actuators]
        self._tick = self.sensors.tick
        self._hinge = self.ix.door_hinge_qpos
        self._base_vel = self.data.qvel[self.ix.base_qvel]
        self._base_yaw = self.data.qpos[self.ix.base_qpos][2:3]
        self._arm_q = self.data.qpos[self.ix.arm_qpos]
        self._next_scan = 0.0
        self._scratch: mujoco.MjData | None = None
        if self._models.odometry is not None:
            self._models.odometry.reset(self.true_base_pose())
        if not self._ideal:
            first = self._sample()
            self._samples.extend([first] * self._samples.maxlen)  # type: ignore[operator]

    # ------------------------------------------------------------ sensor models
    def _sample(self) -> SensorSample:
        m = self._models
        d = self.data
        t = float(d.time)
        if self._samples and t < self._next_scan:  # the scanner has no new scan yet
            laser = self._samples[-1].laser
        else:
            self._next_scan = t + self.sensors.laser_period - 0.25 * self._dt
            laser = laser_ranges(d, self.ix)
            laser = laser if m.laser is None else m.laser.apply(laser)
        odo = m.odometry
        if self._wrench_time != t:  # the cached true wrench, brought up to date (not copied)
            self._wrench = self._external.read("world")
            self._wrench_time = t
        return SensorSample(
            t,
            self._arm_q.copy(),
            self.true_base_pose() if odo is None else np.array(odo.pose),
            self._wrench.copy() if m.ft is None else m.ft.apply(self._wrench, self._tick),
            laser,
            self._qpos.copy(),
        )

    def step_sensors(self) -> None:
        """After each physics step: integrate the odometry; sample every sensor on a tick."""
        if self._ideal:
            return
        odo = self._models.odometry
        if odo is not None:
            odo.step(self._base_vel.tolist(), self._base_yaw.item(), self._dt)
        if self.data.time >= self._next_tick:
            self._next_tick += self.sensors.tick
            self._samples.append(self._sample())

    def _reading(self) -> SensorSample:
        return self._samples[0]

    # ------------------------------------------------------------ sensors
    def arm_joints(self) -> FloatArray:
        if not self._ideal:
            return self._samples[0].arm.copy()
        return np.array(self.data.qpos[self.ix.arm_qpos], dtype=float)

    def base_pose(self) -> FloatArray:
        """Odometry: (x, y, yaw) of the base in the world (the start pose is the origin)."""
        if not self._ideal:
            return self._samples[0].base.copy()
        return self.true_base_pose()

    def q(self) -> FloatArray:
        """(base pose, arm joints): :meth:`base_pose` and :meth:`arm_joints` in one new array."""
        if not self._ideal:
            s = self._samples[0]
            return np.concatenate((s.base, s.arm))
        return np.concatenate((self.true_base_pose(), self._arm_q))

    def tool_pose(self, frame: str = "tcp") -> pin.SE3:
        """The tool pose from the encoders and odometry through the kinematic model."""
        return self.kin.fk(self.q(), frame)

    def wrench(self) -> FloatArray:
        """Wrist F/T reading, tool weight removed, world axes (environment on the gripper)."""
        if not self._ideal:
            return self._samples[0].wrench.copy()
        return self.true_wrench()

    def laser(self) -> FloatArray:
        if not self._ideal:
            return self._samples[0].laser.copy()
        return laser_ranges(self.data, self.ix)

    def finger_opening(self) -> float:
        return float(self.data.qpos[self.ix.finger_qpos][0])

    def open_camera(self) -> CameraRenderer:
        """The robot's camera renderer, created on first use (an OpenGL context, the
        scene's meshes and textures uploaded, the shaders compiled by a first frame:
        about 0.4 s on the CPU renderer). The loop opens it before the episode's clock
        starts, as a robot opens its camera before the task; :meth:`render` opens it
        when nobody did."""
        if self._renderer is None:
            model = self.model
            samples = model.vis.quality.offsamples
            model.vis.quality.offsamples = CAMERA_MSAA  # read when the context is made
            try:
                self._renderer = CameraRenderer(model, *self.render_size)
            finally:
                model.vis.quality.offsamples = samples
            self._renderer.render(self.data, self.ix.wrist_cam)  # compiles the shaders
        return self._renderer

    def render(self, camera: str = "wrist_cam") -> npt.NDArray[np.uint8]:
        renderer = self.open_camera()
        self.renders += 1
        cam = self.ix.wrist_cam if camera == "wrist_cam" else self.ix.base_cam
        if self._ideal:
            return renderer.render(self.data, cam)
        data = self.data
        if self.sensors.latency_ticks > 0:  # the frame exposed latency_ticks ago
            if self._scratch is None:
                self._scratch = mujoco.MjData(self.model)
            data = self._scratch
            data.qpos[:] = self._reading().qpos
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_camlight(self.model, data)
        image = renderer.render(data, cam)
        cm = self._models.camera
        return image if cm is None else cm.apply(image)

    def render_view(self, size: tuple[int, int] = (200, 150)) -> npt.NDArray[np.uint8]:
        """A third-person view of robot and door (for the report's video, not for control)."""
        if self._view is None or self._view_size != size:
            self.open_camera()  # it sets up the headless OpenGL platform first
            if self._view is not None:
                self._view.close()
            self._view = mujoco.Renderer(self.model, size[1], size[0])
            self._view_size = size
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
        self._base_ctrl[:] = self.base_cmd

    def command_arm(self, qd: FloatArray) -> None:
        self.arm_cmd = np.asarray(qd, dtype=float)
        self._arm_ctrl[:] = self.arm_cmd

    def command_gripper(self, opening: float) -> None:
        command_gripper(self.data, self.ix, opening)

    # ------------------------------------------------------------ ground truth (task and report only)
    def true_wrench(self) -> FloatArray:
        """The true external wrench (world axes), computed once per physics step."""
        if self._wrench_time != self.data.time:
            self._wrench = self._external.read("world")
            self._wrench_time = self.data.time
        return self._wrench.copy()

    def true_force(self) -> float:
        """|F| of :meth:`true_wrench` (N), without computing the torque when it is not cached."""
        # The loop asks every control tick: a dot product, not np.linalg.norm's ~4 us.
        f = self._wrench[:3] if self._wrench_time == self.data.time else self._external.force()
        return float(f @ f) ** 0.5

    def true_base_pose(self) -> FloatArray:
        return np.array(self.data.qpos[self.ix.base_qpos], dtype=float)

    def door_angle(self) -> float:
        """Hinge angle (rad): for the task's success metric and the report, never for control."""
        return self._qpos.item(self._hinge)  # (the loop asks every physics step)

    def handle_angle(self) -> float:
        return float(self.data.qpos[self.ix.handle_qpos])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._view is not None:
            self._view.close()
            self._view = None
