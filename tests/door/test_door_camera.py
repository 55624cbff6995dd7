"""The robot's camera as the device layer runs it: one sample a pixel (``CAMERA_MSAA``),
opened before the episode, and rendered only when, and as often as, its reader asks.

The perception must still find the handle where the scenarios put it: the far doors
(2.5 m, the top of the standard family's range) with the sensor models on, checked
against MuJoCo's ground-truth segmentation.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dcagen.runtime.controller import LifeCycle
from examples.door.controllers import TUNING, LinearTrajectory, VisualServoing
from examples.door.loop import DoorLoop
from examples.door.perception import MIN_PIXELS, detect_handle
from examples.door.scenarios import Scenario
from examples.door.world import CAMERA_MSAA, World
from models.scene import NOMINAL_DOOR_POSE, SceneParams, build_scene
from models.sensors import CameraNoise, SensorSuite

#: The standard family's farthest door: 2.5 m ahead of the robot (``STANDARD_RANGES``).
FAR = 2.5 - NOMINAL_DOOR_POSE[0]
DARK = CameraNoise(exposure_range=(0.8, 0.8), light_range=(0.7, 0.7))


def test_the_camera_is_opened_once_without_multisampling_and_the_view_keeps_the_models() -> None:
    model = build_scene(SceneParams())
    samples = model.vis.quality.offsamples
    assert samples > 0  # the MJCF asks for multisampling: the third-person view keeps it
    world = World(model, sensors=SensorSuite.realistic(0))
    try:
        cam = world.open_camera()
        assert world.open_camera() is cam and world.renders == 0  # the warm-up frame is not a reading
        assert cam._renderer._mjr_context.offSamples == CAMERA_MSAA == 0
        assert model.vis.quality.offsamples == samples
        world.render_view((64, 48))
        assert world._view is not None and world._view._mjr_context.offSamples == samples
        image = world.render()
        assert image.shape == (world.render_size[1], world.render_size[0], 3) and world.renders == 1
    finally:
        world.close()


FAR_DOORS = [
    SceneParams(door_dx=FAR, handle_length=0.11, handle_height=0.85, door_dy=-0.15),
    SceneParams(door_dx=FAR, handle_length=0.11, handle_height=1.15, door_dy=0.15, hinge_side="left"),
    SceneParams(door_dx=FAR, handle_length=0.13, door_yaw=float(np.deg2rad(10.0))),
    SceneParams(door_dx=FAR, handle_length=0.15, door_yaw=float(np.deg2rad(-10.0)), hinge_side="left"),
]


@pytest.mark.parametrize("noise", [CameraNoise(), DARK], ids=["typical", "dark"])
@pytest.mark.parametrize("params", FAR_DOORS, ids=["short-low", "short-high-left", "yaw+", "yaw-left"])
def test_the_handle_of_a_door_2_5_m_away_is_found_where_the_segmentation_has_it(
    params: SceneParams, noise: CameraNoise
) -> None:
    world = World(build_scene(params), sensors=SensorSuite(camera=noise, latency_ticks=1, seed=7))
    try:
        image = world.render()
        seg = world.open_camera().segmentation(world.data, world.ix.wrist_cam)
    finally:
        world.close()
    vs, us = np.nonzero(np.isin(seg, np.asarray(world.ix.handle_geoms)))
    assert us.size >= MIN_PIXELS  # the lever is in view, large enough to count
    det = detect_handle(image)
    assert det is not None
    assert abs(det.u - us.mean()) < 1.5 and abs(det.v - vs.mean()) < 1.5
    assert det.pixels >= 0.6 * us.size  # most of the lever, not a fragment of it


@pytest.mark.timeout(240)
def test_the_camera_renders_only_for_its_readers_at_the_visual_servos_rate() -> None:
    sc = Scenario(3)
    task = dataclasses.replace(sc.task(), time_limit=8.0)  # servoing, then the approach's look
    loop = DoorLoop(task, sensors=SensorSuite.realistic(sc.seed))
    world, rt = loop.world, loop.runtime
    readers = {VisualServoing.__name__, LinearTrajectory.__name__}
    seen: list[tuple[float, frozenset[str]]] = []
    render = world.render

    def recording(camera: str = "wrist_cam") -> np.ndarray:
        running = frozenset(
            type(c.impl).__name__ for c in rt.controllers.values() if c.state is LifeCycle.RUNNING
        )
        seen.append((float(world.data.time), running & readers))
        return render(camera)

    world.render = recording  # type: ignore[method-assign]
    loop.run()
    assert seen and world.renders == len(seen)
    assert all(who for _, who in seen), "a frame rendered while no controller reads the camera"
    servo = [t for t, who in seen if VisualServoing.__name__ in who]
    assert len(servo) >= 10
    gaps = np.diff(servo)
    assert np.allclose(gaps, TUNING.vs_period, atol=1.5e-3), gaps  # one frame a servo period (10 Hz)
    assert any(LinearTrajectory.__name__ in who for _, who in seen)  # the approach looked too
