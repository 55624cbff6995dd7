"""The failure detectors of ``examples/door/safety.py`` on scripted signals (no physics)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from dcagen.build import deployment_of
from dcagen.runtime import Controller, InstanceDecl, Output, Runtime, SimClock
from examples.door.safety import Deadline, GraspMonitor, JamMonitor, RetryBudget, level
from semantics.frontend import load_text


class FakeWorld:
    """The device layer the detectors read: a tool moving at ``speed`` along x and turning
    at ``turn`` rad/s about z (one step of 10 ms per reading), scripted finger openings."""

    def __init__(self, speed: float = 0.0, fingers: list[float] | None = None, turn: float = 0.0) -> None:
        self.speed, self.turn, self.fingers, self.k, self.f = speed, turn, fingers or [0.011], 0, 0

    def tool_pose(self) -> pin.SE3:
        self.k += 1
        r = pin.exp3(np.array([0.0, 0.0, self.turn * 0.01 * self.k]))
        return pin.SE3(r, np.array([self.speed * 0.01 * self.k, 0.0, 0.0]))

    def finger_opening(self) -> float:
        x = self.fingers[min(self.f, len(self.fingers) - 1)]
        self.f += 1
        return x


class Wrench(Controller):
    Out = Output()
    period = 0.002
    force: ClassVar[float] = 0.0

    def calc(self) -> None:
        self.Out.write(np.r_[self.force, 0.0, 0.0, 0.0, 0.0, 0.0])


class Quick(Controller):
    """Ends ✗ on its first tick (a failed attempt)."""

    period = 0.01

    def calc(self) -> None:
        self.fail("attempt failed")


def _run(text: str, table: dict[str, Callable[[InstanceDecl], Controller]], until: float) -> list[Any]:
    res = load_text(text)
    assert res.ok and res.model is not None, [d.message for d in res.diagnostics]
    rt = Runtime(deployment_of(res.model), table, clock=SimClock())
    rt.run(until=until)
    return list(rt.recorder.events)


def test_the_retry_budget_allows_its_attempts_then_ends_the_recurrence() -> None:
    spec = """
controller RetryBudget(host, attempts) { terminates; may fail; }
controller Quick(host) { terminates; may fail; }
process main() {
    instantiated_processes { tries instof RetryBudget("h", 3); attempt instof Quick("h"); }
    internal_event_actions { tries :; attempt }
}
"""
    events = _run(spec, {"RetryBudget": lambda _i: RetryBudget(None), "Quick": lambda _i: Quick()}, 1.0)
    labels = [e.label for e in events]
    assert labels.count("done(main.tries)") == 3 and labels.count("fail(main.attempt)") == 3
    gave_up = [e for e in events if e.label == "fail(main.tries)"]
    assert gave_up and gave_up[0].reason == "gave up after 3 failed attempts"
    assert labels[-1] == "fail(main)"


GRASP = """
controller GraspMonitor(host) { runs forever; may fail; }
process main() {
    instantiated_processes { g instof GraspMonitor("h"); }
    internal_event_actions { g }
}
"""


def _grasp(fingers: list[float]) -> list[Any]:
    world = FakeWorld(fingers=fingers)
    return [
        e
        for e in _run(GRASP, {"GraspMonitor": lambda _i: GraspMonitor(world)}, 0.3)
        if e.kind.value == "fail"
    ]


def test_the_grasp_monitor_tells_an_empty_grasp_a_lost_one_and_a_good_one_apart() -> None:
    assert "closed on nothing" in _grasp([0.001])[0].reason
    lost = _grasp([0.011] * 5 + [0.04])
    assert lost and "went from 11.0 to 40.0 mm" in lost[0].reason
    slipped = _grasp([0.011] * 5 + [0.002])
    assert slipped and "went from 11.0 to 2.0 mm" in slipped[0].reason
    # A pressed lever that turns back in the fingers under the pull spreads them (13 mm
    # more near 70 deg against the stiffest closers): still a grasp.
    assert _grasp([0.011, 0.012, 0.016, 0.024, 0.020]) == []


JAM = """
controller Wrench(host) { outputs Out; runs forever; }
controller JamMonitor(host) { inputs In; runs forever; may fail; }
process main() {
    instantiated_processes { w instof Wrench("h"); jam instof JamMonitor("h"); }
    internal_connections(w, lbl1) { w, Out -> jam, In; }
    internal_event_actions { w[lbl1] # jam }
}
"""


def _jam(force: float, speed: float, turn: float = 0.0) -> list[Any]:
    Wrench.force = force
    world = FakeWorld(speed=speed, turn=turn)
    table = {"Wrench": lambda _i: Wrench(), "JamMonitor": lambda _i: JamMonitor(world)}
    return [e for e in _run(JAM, table, 1.0) if e.label == "fail(main.jam)"]


def test_the_jam_monitor_fires_on_force_without_motion_only() -> None:
    assert _jam(70.0, 0.0) and "door jammed: 70 N" in _jam(70.0, 0.0)[0].reason
    assert _jam(70.0, 0.05) == []  # a door that moves under the same force
    assert _jam(30.0, 0.0) == []  # a gentle push on a still door


def test_a_tool_that_turns_is_not_standing_still() -> None:
    """The press turns the tool about the lever's spindle at 0.25 rad/s, moving it by less
    than the travel bound against a stiff lever spring: not a jam. A wrist that yields by
    a fraction of that while the pull has stalled still is one."""
    assert _jam(70.0, 0.0, turn=0.25) == []
    assert _jam(70.0, 0.0, turn=0.05)


DEADLINE = """
controller Deadline(host, seconds) { runs forever; may fail; }
process main() {
    instantiated_processes { budget instof Deadline("h", 0.5); }
    internal_event_actions { budget }
}
"""


def test_the_deadline_fails_once_its_time_is_used_up() -> None:
    events = _run(DEADLINE, {"Deadline": lambda _i: Deadline(None)}, 2.0)
    failed = [e for e in events if e.label == "fail(main.budget)"]
    assert failed and failed[0].reason == "time budget used up: the task has run 0 s"
    assert 0.5 <= failed[0].time < 0.52


def test_a_deadline_that_is_not_a_positive_number_is_a_clear_error() -> None:
    for arg, message in (('"soon"', "must be a number, got 'soon'"), ("0", "must be > 0, got 0.0")):
        res = load_text(DEADLINE.replace("0.5", arg))
        assert res.ok and res.model is not None
        rt = Runtime(deployment_of(res.model), {"Deadline": lambda _i: Deadline(None)}, clock=SimClock())
        ready = rt.init()
        assert not ready.ok and f"Deadline: seconds {message}" in ready.reason


def test_level_undoes_the_press_turn_and_keeps_the_approach_axis() -> None:
    n = np.array([1.0, 0.0, 0.0])
    approach = np.column_stack([np.cross([0.0, 0.0, 1.0], n), [0.0, 0.0, 1.0], n])
    pressed = approach @ pin.exp3(np.array([0.0, 0.0, 0.66]))
    np.testing.assert_allclose(level(pressed), approach, atol=1e-12)
    np.testing.assert_allclose(level(pressed)[:, 2], pressed[:, 2])
