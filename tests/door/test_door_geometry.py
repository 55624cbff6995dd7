"""Unknown geometry: no controller reads the door's description, and what they sense instead works.

The scan walks the syntax tree of every control and perception module: importing the
scene (``models.scene``), the door's parameters (``DOOR``, ``DoorParams``,
``DISTRACTORS`` of ``models.params``), or touching the world's ground truth (the
simulator's model and data, ``true_*``, the door and handle angles) would let a
controller use what a real robot does not know.
"""

from __future__ import annotations

import ast
from pathlib import Path

import mujoco
import numpy as np
import pytest

from examples.door.perception import detect_handle, lever_length, spindle_end
from models.robot import CameraRenderer, SceneIndex, camera_intrinsics
from models.scene import SceneParams, build_scene, build_scene_spec, sample_scene
from models.sensors import CameraModel, CameraNoise

ROOT = Path(__file__).resolve().parents[2]
CONTROL_MODULES = sorted(
    [ROOT / "examples/door/controllers.py", ROOT / "examples/door/perception.py",
     ROOT / "examples/door/motion.py", ROOT / "examples/door/base.py",
     ROOT / "examples/door/devices.py", ROOT / "examples/door/safety.py",
     *(ROOT / "examples/door/control").glob("*.py")]
)
FORBIDDEN_MODULES = {"models.scene", "models.mjcf_gen"}
FORBIDDEN_PARAMS = {"DOOR", "DoorParams", "DISTRACTORS", "Distractor"}
#: World (device layer) attributes that are ground truth, for the task and the report only.
GROUND_TRUTH = {"true_wrench", "true_base_pose", "door_angle", "handle_angle", "data", "ix", "recorder"}


def door_reads(source: str) -> list[str]:
    """Every place in ``source`` that reads the door's description or the ground truth."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module is not None:
            if node.module in FORBIDDEN_MODULES:
                found.append(f"line {node.lineno}: from {node.module} import ...")
            if node.module == "models.params":
                found += [f"line {node.lineno}: {a.name}" for a in node.names if a.name in FORBIDDEN_PARAMS]
        elif isinstance(node, ast.Import):
            found += [f"line {node.lineno}: import {a.name}" for a in node.names
                      if a.name in FORBIDDEN_MODULES or a.name == "models.params"]
        elif isinstance(node, ast.Attribute):
            if node.attr in FORBIDDEN_PARAMS or node.attr in GROUND_TRUTH:
                found.append(f"line {node.lineno}: .{node.attr}")
            if node.attr == "model" and isinstance(node.value, ast.Attribute) and node.value.attr == "world":
                found.append(f"line {node.lineno}: world.model")
    return found


@pytest.mark.parametrize("path", CONTROL_MODULES, ids=lambda p: p.name)
def test_no_controller_reads_the_door_description_or_ground_truth(path: Path) -> None:
    assert door_reads(path.read_text(encoding="utf-8")) == []


def test_the_scan_finds_each_kind_of_door_read() -> None:
    """The scan is not vacuous: each forbidden read is found."""
    bad = (
        "from models.params import DOOR, LASER\n"
        "from models.scene import SceneParams\n"
        "import models.params\n"
        "x = self.world.door_angle()\n"
        "y = self.world.model.body_pos\n"
        "z = params.DOOR.handle_length\n"
    )
    found = door_reads(bad)
    assert len(found) == 6, found
    assert door_reads("from models.params import HOME_ARM_Q, LASER\nx = self.world.laser()\n") == []


# ---------------------------------------------------------------- sensing the geometry
def _close_up(params: SceneParams, dist: float, lateral: float = 0.0) -> tuple[np.ndarray, float, float]:
    """An image of the handle from a 70-degree, 320 x 240 camera ``dist`` in front of it,
    facing the door, image up = world up; with the true spindle's column (ground truth,
    for the test only) and the camera's focal length in pixels."""
    model = build_scene(params)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    grip = data.site_xpos[SceneIndex.from_model(model).handle_grip_site].copy()
    yaw = params.door_pose[2]
    n = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    along = np.array([-n[1], n[0], 0.0])
    spec = build_scene_spec(params)
    up = np.array([0.0, 0.0, 1.0])
    cam = spec.worldbody.add_camera(name="probe", pos=(grip - dist * n + lateral * along).tolist(), fovy=70.0)
    cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    cam.alt.xyaxes = np.r_[np.cross(up, -n), up].tolist()
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ix = SceneIndex.from_model(model)
    cid = model.camera("probe").id
    with CameraRenderer(model, 320, 240) as r:
        image = r.render(data, cid)
    k = camera_intrinsics(model, cid, 320, 240)
    rot = data.cam_xmat[cid].reshape(3, 3)
    spindle = rot.T @ (data.site_xpos[ix.handle_spindle_site] - data.cam_xpos[cid])
    u_spindle = k[0, 0] * spindle[0] / -spindle[2] + k[0, 2]
    return image, float(u_spindle), float(k[0, 0])


@pytest.mark.parametrize("seed", [0, 1, 6, 9])
def test_the_spindle_end_and_the_lever_length_are_seen(seed: int) -> None:
    """Either hinge side, any lever of the standard family, with camera noise: the rose
    tells the spindle end, and the blob's width at a known depth the lever's length."""
    params = sample_scene(seed, family="standard")
    noise = CameraModel(CameraNoise(), np.random.default_rng(seed))
    for dist, lateral in ((0.35, 0.0), (0.22, 0.03)):
        image, u_spindle, focal = _close_up(params, dist, lateral)
        noisy = noise.apply(image)
        det = detect_handle(noisy)
        assert det is not None
        truth = -1 if abs(u_spindle - det.u_min) < abs(u_spindle - det.u_max) else 1
        assert spindle_end(noisy, det) == truth, (params.hinge_side, dist)
        assert lever_length(det, focal, dist) == pytest.approx(params.handle_length, abs=0.012)


def test_a_lever_that_looks_the_same_at_both_ends_is_undecided() -> None:
    image = np.full((120, 160, 3), (140, 105, 75), dtype=np.uint8)  # the door's brown
    image[55:65, 40:120] = (255, 90, 0)  # a bare orange bar: no rose at either end
    det = detect_handle(image)
    assert det is not None and spindle_end(image, det) == 0
    image[45:55, 40:50] = image[65:75, 40:50] = (235, 235, 235)  # a rose at the left end
    assert spindle_end(image, detect_handle(image)) == -1  # type: ignore[arg-type]
