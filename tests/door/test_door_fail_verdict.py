"""The task's judgement of an episode (opened / ended safely / unsafe) and its fault set-up."""

from __future__ import annotations

import pytest

from examples.door.task import CAUSES, DoorTask, Faults, Outcome, cause_of, judge

TASK = DoorTask()
OK = {"peak_force": 30.0, "root_failed": False, "at_rest": True, "first_failure": None}


def test_an_opened_door_under_the_limit_is_opened() -> None:
    assert judge(TASK, opened=True, **OK).outcome is Outcome.OPENED  # type: ignore[arg-type]


def test_a_force_over_the_limit_is_unsafe_even_if_the_door_opened() -> None:
    v = judge(TASK, opened=True, **{**OK, "peak_force": TASK.force_limit + 1.0})  # type: ignore[arg-type]
    assert (v.outcome, v.cause) == (Outcome.UNSAFE, "force over the limit")


def test_a_spec_failure_with_the_robot_at_rest_ended_safely_with_its_cause() -> None:
    v = judge(
        TASK,
        opened=False,
        peak_force=20.0,
        root_failed=True,
        at_rest=True,
        first_failure=("main.dooropensyst.graspmon.monitor", "lost grasp: ..."),
    )
    assert (v.outcome, v.cause, v.detail) == (Outcome.ENDED_SAFELY, "lost grasp", "lost grasp: ...")


def test_a_robot_still_moving_or_a_time_limit_or_an_exception_is_unsafe() -> None:
    moving = judge(TASK, opened=False, **{**OK, "root_failed": True, "at_rest": False})  # type: ignore[arg-type]
    assert (moving.outcome, moving.cause) == (Outcome.UNSAFE, "robot not at rest")
    timeout = judge(TASK, opened=False, **OK)  # type: ignore[arg-type]
    assert (timeout.outcome, timeout.cause) == (Outcome.UNSAFE, "time limit")
    crash = judge(TASK, opened=False, **OK, error="ValueError: x")  # type: ignore[arg-type]
    assert (crash.outcome, crash.cause) == (Outcome.UNSAFE, "exception")


def test_every_cause_names_an_instance_of_the_robust_spec() -> None:
    from examples.door.loop import load_deployment
    from examples.door.task import ROBUST_SPEC

    dep = load_deployment(ROBUST_SPEC)
    paths = {i.path for i in dep.instances}
    for suffix in CAUSES:
        assert f"main.dooropensyst.{suffix}" in paths, suffix
    assert cause_of("main.dooropensyst.watch.jam") == "door jammed"
    assert cause_of("main.elsewhere") == "main.elsewhere"


def test_a_stuck_door_limits_the_hinge_and_bad_faults_are_rejected() -> None:
    model = DoorTask(faults=Faults(door_stuck_at=0.5)).build()
    j = model.joint("door/hinge").id
    assert bool(model.jnt_limited[j]) and model.jnt_range[j][1] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="door_stuck_at"):
        Faults(door_stuck_at=3.0)
    with pytest.raises(ValueError, match="grasp_drops"):
        Faults(grasp_drops=-1)


def test_every_controller_type_of_the_robust_spec_has_a_registered_class() -> None:
    from examples.door.controllers import ALL_TYPES
    from examples.door.loop import load_deployment
    from examples.door.safety import SAFETY_TYPES
    from examples.door.task import ROBUST_SPEC

    names = {c.__name__ for c in ALL_TYPES}
    assert {c.__name__ for c in SAFETY_TYPES} <= names
    assert {c.name for c in load_deployment(ROBUST_SPEC).controller_types} <= names
