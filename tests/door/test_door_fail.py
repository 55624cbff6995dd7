"""Failure paths that end safely (slow tier): each fault ends through door_opening_robust.dca.

Each episode runs with ideal sensors (the fault, not the noise, is under test) and must
end as :attr:`~examples.door.task.Outcome.ENDED_SAFELY`: the root fails through the
spec's safe stop (the gripper opened, the tool backed off, ``halt`` seeing the robot at
rest), every controller stopped, the wrist force under the limit. The trace shows the
path the spec took.
"""

from __future__ import annotations

import pytest

from examples.door.loop import DoorLoop, EpisodeResult
from examples.door.report import lifetimes
from examples.door.task import ROBUST_SPEC, DoorTask, Faults, Outcome
from models.scene import SceneParams

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]
G = "main.dooropensyst"


def _labels(res: EpisodeResult) -> list[str]:
    return [e.label for e in res.trace]


def _ended_through_the_safe_stop(res: EpisodeResult, task: DoorTask) -> None:
    assert res.verdict is not None
    assert res.verdict.outcome is Outcome.ENDED_SAFELY, (res.verdict, res.ended_by)
    assert res.peak_force < task.force_limit
    assert res.at_rest and res.still_running == []
    assert [p for p, _, _, how in lifetimes(res.trace, res.sim_time) if how == "running"] == []
    labels = _labels(res)
    # The safe stop, in the spec's order, is how the root ended.
    tail = [f"done({G}.settle)", f"done({G}.letgo)", f"done({G}.retract)", f"fail({G}.halt)"]
    assert [labels.index(x) for x in tail] == sorted(labels.index(x) for x in tail)
    assert labels[-1] == "fail(main)"
    assert "robot at rest" in res.ended_by


def test_a_jammed_latch_is_retried_once_then_given_up_safely() -> None:
    task = DoorTask(SceneParams(jammed_latch=True))
    res = DoorLoop(task, ROBUST_SPEC).run()
    _ended_through_the_safe_stop(res, task)
    assert res.verdict is not None and res.verdict.cause == "latch not released"
    assert abs(res.door_angle) < 0.02
    # Each attempt pressed the handle, pulled, and was ended by the latch monitor (a
    # re-grasp and a second press is what frees a lever that slipped in the fingers);
    # the budget then refused a third.
    assert [inst for _, inst, _ in res.failures] == [
        f"{G}.latchmon.monitor",
        f"{G}.latchmon.monitor",
        f"{G}.tries",
        f"{G}.halt",
    ]
    labels = _labels(res)
    assert labels.count(f"done({G}.presshandle)") == 2
    assert labels.index(f"done({G}.presshandle)") < labels.index(f"fail({G}.latchmon)")


def test_the_handle_out_of_view_ends_at_the_visual_servo_and_never_approaches() -> None:
    task = DoorTask(SceneParams(door_dy=1.2))
    res = DoorLoop(task, ROBUST_SPEC).run()
    _ended_through_the_safe_stop(res, task)
    assert res.verdict is not None and res.verdict.cause == "handle not found"
    assert res.failures[0][1] == f"{G}.visualserv"
    assert "not in the camera's view" in res.failures[0][2]
    # `:` kept the attempt (and its retry budget) from starting.
    assert not any(e.instance in (f"{G}.tries", f"{G}.approach") for e in res.trace)


def test_a_gripper_that_keeps_letting_go_is_retried_then_given_up_safely() -> None:
    task = DoorTask(faults=Faults(grasp_drops=99))
    res = DoorLoop(task, ROBUST_SPEC).run()
    _ended_through_the_safe_stop(res, task)
    assert res.verdict is not None and res.verdict.cause == "lost grasp"
    assert res.failures[0][1] == f"{G}.graspmon.monitor"
    labels = _labels(res)
    # The bounded retry: the failed attempt is recovered from (gripper opened, tool backed
    # off), the budget allows a second attempt, and refuses a third.
    first_fail = labels.index(f"fail({G}.graspmon)")
    assert labels.index(f"done({G}.release)", first_fail) < labels.index(f"done({G}.backoff)", first_fail)
    assert labels.count(f"done({G}.tries)") == 2
    assert f"fail({G}.tries)" in labels
    assert labels.index(f"fail({G}.tries)") < labels.index(f"start({G}.letgo)")


def test_a_grasp_lost_once_is_retried_and_the_door_opens() -> None:
    task = DoorTask(faults=Faults(grasp_drops=1))
    res = DoorLoop(task, ROBUST_SPEC).run()
    assert res.verdict is not None and res.verdict.outcome is Outcome.OPENED, (res.verdict, res.failures)
    assert res.peak_force < task.force_limit
    assert [inst for _, inst, _ in res.failures] == [f"{G}.graspmon.monitor"]
    labels = _labels(res)
    assert labels.count(f"done({G}.tries)") == 2  # the second attempt opened the door
    assert labels.index(f"done({G}.backoff)") < labels.index(f"start({G}.dooropen)")
