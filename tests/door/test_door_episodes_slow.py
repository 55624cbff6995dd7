"""End to end: the door task run from the spec by the DCA runtime in MuJoCo (slow tier).

Success: the door reaches 70 degrees within 60 s of simulated time with a peak wrist
force under the task's 60 N limit (why 60 N: see :class:`examples.door.task.DoorTask`).
Faults: a jammed latch ends through the safe spec's force-limit preemption, the handle
out of view through visual servoing's failure; in both every controller is stopped.
Every episode runs with ideal sensors and with the sensor models on
(:meth:`models.sensors.SensorSuite.realistic`).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from examples.door.loop import DoorLoop, EpisodeResult
from examples.door.report import lifetimes, write_report
from examples.door.task import SAFE_SPEC, DoorTask
from models.scene import SceneParams
from models.sensors import SensorSuite

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]
SENSORS = pytest.mark.parametrize("sensors", [False, True], ids=["ideal", "sensor-models"])


def _suite(on: bool, seed: int) -> SensorSuite | None:
    return SensorSuite.realistic(seed) if on else None


def _all_ended(res: EpisodeResult) -> None:
    assert res.still_running == []
    assert [p for p, _, _, how in lifetimes(res.trace, res.sim_time) if how == "running"] == []


@SENSORS
@pytest.mark.parametrize("seed", [0, 3])
def test_randomised_scenarios_open_the_door(seed: int, sensors: bool, tmp_path: Path) -> None:
    task = DoorTask.from_seed(seed)
    res = DoorLoop(task, frame_every=2.0 if seed == 0 else None, sensors=_suite(sensors, seed)).run()
    assert res.success, res.ended_by
    assert res.max_door_angle >= task.success_angle
    assert res.time_to_open is not None and res.time_to_open < task.time_limit
    assert res.peak_force < task.force_limit
    _all_ended(res)
    labels = [e.label for e in res.trace]
    # The order the spec prescribes: servo, approach until the hit, grasp, press, pull.
    order = [
        "done(main.dooropensyst.distdetect)",
        "done(main.dooropensyst.hit)",
        "done(main.dooropensyst.closegrip)",
        "done(main.dooropensyst.presshandle)",
        "start(main.dooropensyst.dooropen)",
    ]
    assert [labels.index(x) for x in order] == sorted(labels.index(x) for x in order)
    if seed == 0:
        m = write_report(res, task, tmp_path)
        assert m["handle_pressed_before_pull"] is True
        assert set(m["phases"]) == {
            "visual servoing",
            "approach",
            "close gripper",
            "press handle",
            "door opening",
        }
        assert json.loads((tmp_path / "metrics.json").read_text())["success"] is True
        for name in ("signals.png", "timeline.png", "trace.jsonl", "episode.gif"):
            assert (tmp_path / name).stat().st_size > 0


@SENSORS
def test_jammed_latch_ends_through_the_force_watchdog_with_every_controller_stopped(sensors: bool) -> None:
    # The force-saturated pull stalls under the force limit, so the watchdog's stall
    # detector (force high, tool still) is what ends it, below the limit.
    task = DoorTask(SceneParams(jammed_latch=True))
    res = DoorLoop(task, SAFE_SPEC, sensors=_suite(sensors, 1)).run()
    assert not res.success
    assert res.ended_by.startswith("root ended: fail") and "jammed" in res.ended_by
    assert res.sim_time < 20.0
    assert res.peak_force < task.force_limit
    fails = [e for e in res.trace if e.kind.value == "fail"]
    assert fails[0].instance == "main.dooropensyst.forcelimit.jam"
    assert res.trace[-1].label == "fail(main)"
    assert abs(res.door_angle) < 0.01
    _all_ended(res)


@SENSORS
def test_handle_out_of_view_ends_as_the_safe_spec_says(sensors: bool) -> None:
    task = DoorTask(SceneParams(door_dy=1.2))
    res = DoorLoop(task, SAFE_SPEC, sensors=_suite(sensors, 2)).run()
    fails = [e for e in res.trace if e.kind.value == "fail"]
    assert fails[0].instance == "main.dooropensyst.visualserv"
    assert "not in the camera's view" in fails[0].reason
    assert res.trace[-1].label == "fail(main)"
    assert not any(e.instance.endswith("approach") for e in res.trace)  # `:` kept the rest from starting
    _all_ended(res)
