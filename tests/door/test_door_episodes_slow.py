"""End to end: the door task run from the spec by the DCA runtime in MuJoCo (slow tier).

Success: the door reaches 70 degrees within 60 s of simulated time with a peak wrist
force under the task's 60 N limit (why 60 N: see :class:`examples.door.task.DoorTask`).
Faults: a jammed latch ends through the safe spec's force-limit preemption, the handle
out of view through visual servoing's failure; in both every controller is stopped.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from examples.door.loop import DoorLoop, EpisodeResult
from examples.door.report import lifetimes, write_report
from examples.door.task import SAFE_SPEC, DoorTask
from models.scene import SceneParams

pytestmark = pytest.mark.slow


def _all_ended(res: EpisodeResult) -> None:
    assert res.still_running == []
    assert [p for p, _, _, how in lifetimes(res.trace, res.sim_time) if how == "running"] == []


@pytest.mark.parametrize("seed", [0, 3])
def test_randomised_scenarios_open_the_door(seed: int, tmp_path: Path) -> None:
    task = DoorTask.from_seed(seed)
    res = DoorLoop(task, frame_every=2.0 if seed == 0 else None).run()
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


def test_jammed_latch_ends_through_the_force_limit_with_every_controller_stopped() -> None:
    task = DoorTask(SceneParams(jammed_latch=True))
    res = DoorLoop(task, SAFE_SPEC).run()
    assert not res.success
    assert res.ended_by.startswith("root ended: fail") and "limit" in res.ended_by
    assert res.sim_time < 20.0
    fails = [e for e in res.trace if e.kind.value == "fail"]
    assert fails[0].instance == "main.dooropensyst.forcelimit.limit"
    assert res.trace[-1].label == "fail(main)"
    assert abs(res.door_angle) < 0.01
    _all_ended(res)


def test_handle_out_of_view_ends_as_the_safe_spec_says() -> None:
    task = DoorTask(SceneParams(door_dy=1.2))
    res = DoorLoop(task, SAFE_SPEC).run()
    fails = [e for e in res.trace if e.kind.value == "fail"]
    assert fails[0].instance == "main.dooropensyst.visualserv"
    assert "not in the camera's view" in fails[0].reason
    assert res.trace[-1].label == "fail(main)"
    assert not any(e.instance.endswith("approach") for e in res.trace)  # `:` kept the rest from starting
    _all_ended(res)
