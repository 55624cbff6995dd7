"""Handle detection on rendered images, checked against MuJoCo's ground-truth segmentation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from examples.door.perception import blobs, depth_from_width, detect_handle, handle_mask, image_error
from models.robot import CameraRenderer, SceneIndex, camera_intrinsics, reset_home
from models.scene import SceneParams, build_scene, sample_scene


def _render(params: SceneParams, size: tuple[int, int] = (160, 120)) -> tuple[np.ndarray, np.ndarray, float]:
    model = build_scene(params)
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    with CameraRenderer(model, *size) as cam:
        image = cam.render(data, ix.wrist_cam)
        seg = cam.segmentation(data, ix.wrist_cam)
    truth = np.isin(seg, np.asarray(ix.handle_geoms))
    f = camera_intrinsics(model, ix.wrist_cam, *size)[0, 0]
    depth = float(np.linalg.norm(data.site_xpos[ix.handle_grip_site] - data.cam_xpos[ix.wrist_cam]))
    return image, truth, depth if f else 0.0


@pytest.mark.parametrize(
    "params", [SceneParams(), sample_scene(3), sample_scene(11)], ids=["nominal", "s3", "s11"]
)
def test_detection_matches_the_ground_truth_segmentation(params: SceneParams) -> None:
    image, truth, _ = _render(params)
    det = detect_handle(image)
    assert det is not None
    mask = np.zeros_like(truth)
    box = (slice(det.v_min, det.v_max + 1), slice(det.u_min, det.u_max + 1))
    mask[box] = handle_mask(image)[box]
    iou = (mask & truth).sum() / max((mask | truth).sum(), 1)
    assert iou > 0.7
    vs, us = np.nonzero(truth)
    assert abs(det.u - us.mean()) < 1.5 and abs(det.v - vs.mean()) < 1.5


def test_the_same_orange_sign_is_seen_but_not_taken_for_the_handle() -> None:
    model = build_scene(SceneParams())
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    with CameraRenderer(model, 160, 120) as cam:
        image = cam.render(data, ix.wrist_cam)
        seg = cam.segmentation(data, ix.wrist_cam)
    sign = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "door/distractor_sign")
    on_sign = seg == sign
    assert on_sign.sum() > 30 and handle_mask(image)[on_sign].mean() > 0.9  # it passes the colour test
    det = detect_handle(image)
    assert det is not None and not on_sign[round(det.v), round(det.u)]
    us = np.nonzero(np.isin(seg, np.asarray(ix.handle_geoms)))[1]
    assert abs(det.u - us.mean()) < 1.5


@pytest.mark.parametrize("seed", [0, 3, 11])
def test_detection_holds_under_camera_noise_exposure_and_lighting(seed: int) -> None:
    from examples.door.world import World
    from models.sensors import CameraNoise, SensorSuite

    dark = CameraNoise(exposure_range=(0.8, 0.8), light_range=(0.7, 0.7))
    for noise in (CameraNoise(), dark):
        world = World(build_scene(sample_scene(seed)), sensors=SensorSuite(camera=noise, seed=seed))
        try:
            image = world.render()
            seg = world._renderer.segmentation(world.data, world.ix.wrist_cam)  # type: ignore[union-attr]
        finally:
            world.close()
        det = detect_handle(image)
        assert det is not None
        vs, us = np.nonzero(np.isin(seg, np.asarray(world.ix.handle_geoms)))
        assert abs(det.u - us.mean()) < 2.0 and abs(det.v - vs.mean()) < 2.0


def test_depth_from_the_lever_width_is_roughly_right() -> None:
    image, _, depth = _render(SceneParams())
    det = detect_handle(image)
    assert det is not None
    f = 0.5 * 120 / np.tan(np.deg2rad(35.0))
    est = depth_from_width(det, f, 0.13)
    assert 0.6 * depth < est < 1.5 * depth


def test_handle_out_of_view_gives_no_detection() -> None:
    image, truth, _ = _render(SceneParams(door_dy=1.2))
    assert truth.sum() == 0
    assert detect_handle(image) is None


def test_blank_and_bad_images() -> None:
    assert detect_handle(np.zeros((120, 160, 3), dtype=np.uint8)) is None
    with pytest.raises(ValueError, match="RGB image"):
        handle_mask(np.zeros((120, 160), dtype=np.uint8))


def test_image_error_is_centroid_minus_target() -> None:
    img = np.zeros((120, 160, 3), dtype=np.uint8)
    img[50:54, 70:90] = (255, 90, 0)
    img[10:20, 10:20] = (255, 90, 0)  # a larger square of the same colour: not a lever
    det = detect_handle(img)
    assert det is not None
    assert image_error(det, 80.0, 60.0) == pytest.approx((-0.5, -8.5))
    assert det.blob_width == 20 and not det.touches_border


def _flood_fill_components(mask: np.ndarray) -> set[frozenset[tuple[int, int]]]:
    """The reference: 4-connected components by a pixel-by-pixel flood fill."""
    todo = set(zip(*(a.tolist() for a in np.nonzero(mask)), strict=True))
    out = set()
    while todo:
        stack = [todo.pop()]
        comp = set(stack)
        while stack:
            v, u = stack.pop()
            for n in ((v - 1, u), (v + 1, u), (v, u - 1), (v, u + 1)):
                if n in todo:
                    todo.remove(n)
                    stack.append(n)
                    comp.add(n)
        out.add(frozenset(comp))
    return out


def test_run_based_components_equal_a_flood_fill() -> None:
    rng = np.random.default_rng(0)
    for _ in range(100):
        shape = (int(rng.integers(1, 25)), int(rng.integers(1, 25)))
        mask = rng.random(shape) < rng.uniform(0.1, 0.7)
        got = {frozenset(zip(v.tolist(), u.tolist(), strict=True)) for v, u in blobs(mask)}
        assert got == _flood_fill_components(mask)
