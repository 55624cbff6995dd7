"""The failure detectors of ``examples/door/safety.py`` on scripted signals (no physics)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from dcagen.build import deployment_of
from dcagen.runtime import Controller, InstanceDecl, Output, Runtime, SimClock
from examples.door.safety import GraspMonitor, JamMonitor, RetryBudget, level
from semantics.frontend import load_text


class FakeWorld:
    """The device layer the detectors read: a tool moving at ``speed`` along x (one step of
    10 ms per reading) and scripted finger openings."""

    def __init__(self, speed: float = 0.0, fingers: list[float] | None = None) -> None:
        self.speed, self.fingers, self.k, self.f = speed, fingers or [0.011], 0, 0

    def tool_pose(self) -> pin.SE3:
        self.k += 1
        return pin.SE3(np.eye(3), np.array([self.speed * 0.01 * self.k, 0.0, 0.0]))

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
    lost = _grasp([0.011] * 5 + [0.03])
    assert lost and "went from 11.0 to 30.0 mm" in lost[0].reason
    assert _grasp([0.011, 0.012, 0.016, 0.011]) == []  # a lever that turns spreads the fingers a little


JAM = """
controller Wrench(host) { outputs Out; runs forever; }
controller JamMonitor(host) { inputs In; runs forever; may fail; }
process main() {
    instantiated_processes { w instof Wrench("h"); jam instof JamMonitor("h"); }
    internal_connections(w, lbl1) { w, Out -> jam, In; }
    internal_event_actions { w[lbl1] # jam }
}
"""


def _jam(force: float, speed: float) -> list[Any]:
    Wrench.force = force
    world = FakeWorld(speed=speed)
    table = {"Wrench": lambda _i: Wrench(), "JamMonitor": lambda _i: JamMonitor(world)}
    return [e for e in _run(JAM, table, 1.0) if e.label == "fail(main.jam)"]


def test_the_jam_monitor_fires_on_force_without_motion_only() -> None:
    assert _jam(70.0, 0.0) and "door jammed: 70 N" in _jam(70.0, 0.0)[0].reason
    assert _jam(70.0, 0.05) == []  # a door that moves under the same force
    assert _jam(30.0, 0.0) == []  # a gentle push on a still door


def test_level_undoes_the_press_turn_and_keeps_the_approach_axis() -> None:
    n = np.array([1.0, 0.0, 0.0])
    approach = np.column_stack([np.cross([0.0, 0.0, 1.0], n), [0.0, 0.0, 1.0], n])
    pressed = approach @ pin.exp3(np.array([0.0, 0.0, 0.66]))
    np.testing.assert_allclose(level(pressed), approach, atol=1e-12)
    np.testing.assert_allclose(level(pressed)[:, 2], pressed[:, 2])
