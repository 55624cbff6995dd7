"""`runs forever` explains a non-termination only when every controller that keeps running
lies inside a declared group: a declared motion controller does not hide a stuck detector."""

from __future__ import annotations

from dcaverify.checks.nontermination import check_nontermination
from dcaverify.verdict import Status
from semantics.explore import explore
from semantics.frontend import load_text

SPEC = """
controller Servo(h) { runs forever; }
controller Sensor(h) { outputs Out; runs forever; }
controller Threshold(h) { inputs In; terminates; needs In; }
controller Step(h) { terminates; }
process Motion() {
    instantiated_processes { servo instof Servo("x"); }
    internal_event_actions { servo }
    properties { runs forever; }
}
process Detector() {
    instantiated_processes { sensor instof Sensor("x"); threshold instof Threshold("x"); }
    internal_connections(sensor, l) { sensor, Out -> threshold, In; }
    internal_event_actions { sensor[l] %s threshold }
}
process main() {
    instantiated_processes { motion instof Motion(); detect instof Detector(); step instof Step("x"); }
    internal_event_actions { motion, (detect ; step) }
}
"""


def _nonterm(op: str) -> list[tuple[Status, bool, str]]:
    res = load_text(SPEC % op)
    assert res.model is not None, res.diagnostics
    found = check_nontermination(res.model, explore(res.model))
    return [(r.status, r.intended, r.message) for r in found]


def test_a_stuck_detector_beside_a_declared_group_is_a_defect() -> None:
    # `sensor[l], threshold` never ends: the sensor streams for ever, outside `motion`.
    results = _nonterm(",")
    fails = [m for s, intended, m in results if s is Status.FAIL and not intended]
    assert fails, results
    assert "no `runs forever` declaration covers `main.detect.sensor`" in fails[0]
    assert all(s is not Status.WARN for s, _, _ in results)


def test_only_the_declared_group_running_is_intended() -> None:
    # `sensor[l] # threshold` ends when the threshold fires; then only `motion` runs.
    results = _nonterm("#")
    assert results and all(s is Status.WARN and intended for s, intended, _ in results), results
    assert "declared intended: `main.motion` `runs forever`" in results[0][2]
