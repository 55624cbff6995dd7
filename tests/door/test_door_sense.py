"""The sensing path's fast forms give what the plain forms give: the integer colour test of
:func:`handle_mask` against the single-precision one for every 8-bit colour, the run-based
blob statistics of :func:`detect_handle` against a pixel-by-pixel reference, and the
device layer's readings (``World.q``, ``World.door_angle``) against the samples they
come from."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from examples.door.perception import MIN_ELONGATION, HandleDetection, blobs, detect_handle, handle_mask
from examples.door.world import World
from models.scene import build_scene, sample_scene
from models.sensors import SensorSuite

ORANGE = (230, 120, 20)  # passes the colour test


def _mask_f32(image: np.ndarray) -> np.ndarray:
    """The colour test as the module docs state it, in single precision."""
    rgb = image[..., :3].astype(np.float32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 90) & (r - b > 0.55 * r) & (g - b > 0.12 * r) & (r - g > 0.3 * r)


def test_the_integer_colour_test_agrees_with_single_precision_for_every_colour() -> None:
    g, b = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    passed = 0
    for r in range(256):  # 65 536 colours a red level: all 2^24
        image = np.stack([np.full_like(g, r), g, b], axis=-1).astype(np.uint8)
        fast, ref = handle_mask(image), _mask_f32(image)
        assert np.array_equal(fast, ref), f"red {r}: {np.argwhere(fast != ref)[:3].tolist()} differ"
        passed += int(ref.sum())
    assert passed > 100_000  # the test is not vacuous: many colours pass


def test_the_colour_test_asks_for_8_bit_pixels() -> None:
    with pytest.raises(ValueError, match="uint8"):
        handle_mask(np.zeros((4, 4, 3), dtype=np.float32))


def _detect_by_pixels(image: np.ndarray, min_pixels: int) -> HandleDetection | None:
    """The detection from each blob's pixel arrays (what detect_handle computes from runs)."""
    h, w = image.shape[:2]
    best: tuple[bool, int, np.ndarray, np.ndarray] | None = None
    for vs, us in blobs(handle_mask(image)):
        if us.size < max(min_pixels, 3):
            continue
        if int(us.max() - us.min()) + 1 < MIN_ELONGATION * (int(vs.max() - vs.min()) + 1):
            continue
        inside = bool(us.min() > 0 and vs.min() > 0 and us.max() < w - 1 and vs.max() < h - 1)
        if best is None or (inside, int(us.size)) > best[:2]:
            best = (inside, int(us.size), vs, us)
    if best is None:
        return None
    _, n, vs, us = best
    return HandleDetection(
        float(us.mean()),
        float(vs.mean()),
        n,
        int(us.min()),
        int(us.max()),
        int(vs.min()),
        int(vs.max()),
        w,
        h,
    )


@pytest.mark.parametrize("seed", range(6))
def test_run_based_detection_equals_the_pixel_based_one(seed: int) -> None:
    rng = np.random.default_rng(seed)
    found = 0
    for _ in range(60):
        h, w = (int(x) for x in rng.integers(3, 70, 2))
        density = rng.uniform(0.05, 0.8)
        image = np.zeros((h, w, 3), dtype=np.uint8)
        image[rng.random((h, w)) < density] = ORANGE
        for min_pixels in (1, 3, 12, 40):
            got, want = detect_handle(image, min_pixels), _detect_by_pixels(image, min_pixels)
            assert got == want, (h, w, density, min_pixels)
            found += got is not None
    assert found > 20


def test_ties_go_to_the_first_blob_and_blobs_inside_beat_cut_ones() -> None:
    image = np.zeros((20, 40, 3), dtype=np.uint8)
    image[2:4, 2:10] = ORANGE  # 16 pixels, inside
    image[8:10, 2:10] = ORANGE  # 16 pixels, inside: a tie, the first (upper) wins
    image[14:20, 0:39] = ORANGE  # larger, elongated, but cut by the border
    det = detect_handle(image)
    assert det is not None and (det.v_min, det.v_max, det.pixels) == (2, 3, 16)
    assert detect_handle(np.zeros((8, 8, 3), dtype=np.uint8)) is None


def _step(w: World, n: int) -> None:
    for _ in range(n):
        mujoco.mj_step(w.model, w.data)
        w.step_sensors()


@pytest.mark.parametrize("sensors", [None, SensorSuite.realistic(3)], ids=["ideal", "realistic"])
def test_the_configuration_and_the_door_angle_are_the_readings_they_stand_for(
    sensors: SensorSuite | None,
) -> None:
    w = World(build_scene(sample_scene(2)), sensors=sensors)
    w.command_base(np.array([0.05, -0.02, 0.1]))
    w.command_arm(np.full(6, 0.05))
    for _ in range(5):
        _step(w, 7)
        q = w.q()
        assert np.array_equal(q, np.concatenate([w.base_pose(), w.arm_joints()]))
        q[:] = 0.0  # a new array: changing it changes no reading
        assert not np.array_equal(w.q(), q)
        assert w.door_angle() == float(w.data.qpos[w.ix.door_hinge_qpos])
        assert np.array_equal(w.data.ctrl[w.ix.base_actuators], w.base_cmd)
        assert np.array_equal(w.data.ctrl[w.ix.arm_actuators], w.arm_cmd)
    w.close()
