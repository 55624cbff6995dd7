"""Robot sensors and commands: laser, wrist F/T, camera, velocity servos, gripper."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import math

import mujoco
import numpy as np
import pytest

from models.params import DOOR, HOME_GRIPPER_OPENING, LASER
from models.robot import (
    CameraRenderer,
    ModelMismatchError,
    SceneIndex,
    base_velocity_in_world,
    command_gripper,
    command_velocities,
    external_wrench,
    laser_ranges,
    project_to_pixels,
    reset_home,
    wrist_wrench,
)
from models.scene import SceneParams, build_scene, sample_scene


def _setup(params: SceneParams | None = None) -> tuple[mujoco.MjModel, mujoco.MjData, SceneIndex]:
    model = build_scene(params)
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    return model, data, ix


def _expected_wall_distance(data: mujoco.MjData, ix: SceneIndex, params: SceneParams, k: int) -> float:
    """Ray from laser k to the plane of the wall's robot-side face (door leaf flush with it)."""
    site = mujoco.mj_name2id(data.model, mujoco.mjtObj.mjOBJ_SITE, f"robot/laser_{k}")
    origin = data.site_xpos[site]
    direction = data.site_xmat[site].reshape(3, 3)[:, 2]
    x, y, yaw = params.door_pose
    normal = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    return float(normal @ (np.array([x, y, 0.0]) - origin) / (normal @ direction))


@pytest.mark.parametrize("seed", [None, 1, 2, 3])
def test_laser_reads_the_distance_to_the_wall_and_door(seed: int | None) -> None:
    params = SceneParams() if seed is None else sample_scene(seed)
    _, data, ix = _setup(params)
    ranges = laser_ranges(data, ix)
    assert ranges.shape == (len(LASER.angles),)
    for k, r in enumerate(ranges):
        # The frame trim stands 10 mm proud of the wall face.
        assert r == pytest.approx(_expected_wall_distance(data, ix, params, k), abs=0.011)


def test_laser_reads_minus_one_when_nothing_is_in_range() -> None:
    model, data, ix = _setup()
    data.qpos[ix.base_qpos] = [0.0, 0.0, math.pi]  # face away from the door, to an empty floor
    mujoco.mj_forward(model, data)
    assert np.all(laser_ranges(data, ix) == -1.0)


def test_laser_follows_the_base_when_it_drives_towards_the_door() -> None:
    model, data, ix = _setup()
    before = laser_ranges(data, ix)[len(LASER.angles) // 2]
    for _ in range(1500):
        command_velocities(data, ix, base=[0.4, 0.0, 0.0], arm=np.zeros(6))
        mujoco.mj_step(model, data)
    moved = float(data.qpos[ix.base_qpos][0])
    assert 0.4 < moved < 0.6  # 0.4 m/s for 1.5 s, less the servo's lag
    after = laser_ranges(data, ix)[len(LASER.angles) // 2]
    # (The arm's reaction makes the y and yaw servos give a little: hence 2 mm.)
    assert after == pytest.approx(before - moved, abs=2e-3)


def test_velocity_servos_track_commands_and_hold_still_at_zero() -> None:
    model, data, ix = _setup()
    q0 = data.qpos[ix.robot_qpos].copy()
    for _ in range(500):
        mujoco.mj_step(model, data)
    # Gravity compensation: a zero command holds the arm where it is.
    np.testing.assert_allclose(data.qpos[ix.robot_qpos], q0, atol=1e-6)
    cmd = np.array([0.1, -0.1, 0.2, 0.2, -0.2, 0.2, 0.5, -0.5, 0.5])
    for _ in range(400):
        command_velocities(data, ix, base=cmd[:3], arm=cmd[3:])
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qvel[ix.robot_qvel], cmd, rtol=0.1, atol=0.01)


def test_body_frame_base_command_moves_the_base_along_its_heading() -> None:
    model, data, ix = _setup()
    yaw = 0.7
    data.qpos[ix.base_qpos] = [0.0, 0.0, yaw]
    mujoco.mj_forward(model, data)
    for _ in range(1000):
        command_velocities(data, ix, base=base_velocity_in_world(yaw, [0.3, 0.0, 0.0]), arm=np.zeros(6))
        mujoco.mj_step(model, data)
    x, y, _ = data.qpos[ix.base_qpos]
    assert math.atan2(y, x) == pytest.approx(yaw, abs=0.01)
    turned = base_velocity_in_world(math.pi / 2, [1.0, 0.0, 0.5])
    np.testing.assert_allclose(turned, [0.0, 1.0, 0.5], atol=1e-12)


def test_gripper_closes_to_the_commanded_opening() -> None:
    model, data, ix = _setup()
    assert data.qpos[ix.finger_qpos] == pytest.approx([HOME_GRIPPER_OPENING] * 2)
    command_gripper(data, ix, 0.01)
    for _ in range(500):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos[ix.finger_qpos], [0.01, 0.01], atol=1e-3)


def test_raw_wrench_at_rest_is_the_gripper_weight() -> None:
    model, data, ix = _setup()
    mass = model.body_subtreemass[ix.gripper_body]
    raw = wrist_wrench(data, ix, "world")
    np.testing.assert_allclose(raw[:3], [0.0, 0.0, mass * 9.81], atol=1e-6)  # the arm holds it up
    np.testing.assert_allclose(external_wrench(model, data, ix), np.zeros(6), atol=1e-9)
    sensor = wrist_wrench(data, ix, "sensor")
    rot = data.site_xmat[ix.wrist_ft_site].reshape(3, 3)
    np.testing.assert_allclose(rot @ sensor[:3], raw[:3], atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_external_wrench_recovers_an_applied_wrench(seed: int) -> None:
    """Apply a wrench on the gripper and cancel its effect on every joint, so nothing
    accelerates: the compensated F/T reading must then be exactly that wrench."""
    model, data, ix = _setup()
    rng = np.random.default_rng(seed)
    force, torque = rng.normal(0.0, 20.0, 3), rng.normal(0.0, 2.0, 3)
    body = ix.gripper_body
    data.xfrc_applied[body, :3] = force
    data.xfrc_applied[body, 3:] = torque
    mujoco.mj_forward(model, data)
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    mujoco.mj_jacBodyCom(model, data, jacp, jacr, body)
    data.qfrc_applied[:] = -(jacp.T @ force + jacr.T @ torque)
    mujoco.mj_forward(model, data)
    robot_dofs = np.r_[np.arange(model.nv)[ix.robot_qvel], np.arange(model.nv)[ix.finger_qvel]]
    assert np.abs(data.qacc[robot_dofs]).max() < 1e-8
    origin = data.site_xpos[ix.wrist_ft_site]
    expected = np.concatenate([force, torque + np.cross(data.xipos[body] - origin, force)])
    np.testing.assert_allclose(external_wrench(model, data, ix, "world"), expected, atol=1e-8)
    rot = data.site_xmat[ix.wrist_ft_site].reshape(3, 3)
    in_sensor = external_wrench(model, data, ix, "sensor")
    np.testing.assert_allclose(rot @ in_sensor[:3], expected[:3], atol=1e-8)
    np.testing.assert_allclose(rot @ in_sensor[3:], expected[3:], atol=1e-8)


def _handle_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the handle's saturated orange (the door, wall and floor are desaturated)."""
    rgb = img.astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 170) & (b < 70) & (r - g > 60) & (g - b > 30)


def _handle_pixels(img: np.ndarray) -> int:
    return int(np.count_nonzero(_handle_mask(img)))


def test_camera_sees_the_handle_when_the_robot_faces_the_door() -> None:
    assert DOOR.handle_rgba[:3] == (1.0, 0.35, 0.0)  # the colour this test segments
    model, data, ix = _setup(sample_scene(4))
    with CameraRenderer(model) as cam:
        base = cam.render(data, ix.base_cam)
        wrist = cam.render(data, "robot/wrist_cam")
        assert base.shape == (240, 320, 3) and base.dtype == np.uint8
        assert _handle_pixels(base) > 20
        assert _handle_pixels(wrist) > 20
        data.qpos[ix.base_qpos] = [0.0, 0.0, math.pi]
        mujoco.mj_forward(model, data)
        assert _handle_pixels(cam.render(data, ix.base_cam)) == 0


def test_a_door_shifted_far_sideways_hides_the_handle_from_both_cameras() -> None:
    """The 'handle out of view' fault the README documents: door_dy = 1.2."""
    model, data, ix = _setup(SceneParams(door_dy=1.2))
    with CameraRenderer(model) as cam:
        assert _handle_pixels(cam.render(data, ix.base_cam)) == 0
        assert _handle_pixels(cam.render(data, ix.wrist_cam)) == 0


def test_handle_pixels_are_the_handle_geoms() -> None:
    model, data, ix = _setup()
    with CameraRenderer(model) as cam:
        rgb = cam.render(data, ix.base_cam)
        seg = cam.segmentation(data, ix.base_cam)
        again = cam.render(data, ix.base_cam)
    np.testing.assert_array_equal(rgb, again)  # segmentation mode was switched off again
    assert seg.shape == rgb.shape[:2]
    orange = _handle_mask(rgb)
    geoms = seg[orange]
    assert orange.sum() > 20
    # Antialiased rendering blends a few edge pixels; segmentation does not. The only other
    # geom of the handle's colour is the distractor sign (models.params.DISTRACTORS).
    sign = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "door/distractor_sign")
    assert np.isin(geoms, (*ix.handle_geoms, sign)).mean() > 0.9
    assert np.isin(geoms, ix.handle_geoms).any()
    handle_px = np.isin(seg, ix.handle_geoms)
    assert orange[handle_px].mean() > 0.5  # most of the handle shows its colour


@pytest.mark.parametrize("seed", [4, 5])
def test_the_handle_projects_onto_its_pixels(seed: int) -> None:
    """camera_intrinsics/project_to_pixels agree with the renderer: the lever's grasp point
    lands on the orange blob in both cameras (what image-based servoing relies on)."""
    model, data, ix = _setup(sample_scene(seed))
    with CameraRenderer(model) as cam:
        for camera in (ix.base_cam, ix.wrist_cam):
            mask = _handle_mask(cam.render(data, camera))
            grip = data.site_xpos[ix.handle_grip_site]
            u, v, depth = project_to_pixels(model, data, camera, grip, 320, 240)
            assert depth > 0.3
            rows, cols = np.nonzero(mask)
            dist = np.hypot(cols + 0.5 - u, rows + 0.5 - v)
            assert dist.min() < 2.0  # on the blob (it is a few pixels thick)


def test_renderer_rejects_images_larger_than_the_offscreen_buffer() -> None:
    model = build_scene()
    with pytest.raises(ValueError, match="offscreen buffer"):
        CameraRenderer(model, width=4000, height=3000)


def test_index_reports_a_model_that_is_not_the_scene() -> None:
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ModelMismatchError, match="build_scene"):
        SceneIndex.from_model(model)
