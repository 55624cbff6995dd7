"""The paper's tidy-up task runs with scripted controllers in simulated time and shows
both of its endings: every object placed before the timeout, and the timeout winning.

``timeout # (findA : placeA, findB : placeB, findC : placeC)`` — each run is also
checked online against the verified LTS (:class:`dcagen.monitor.LtsMonitor`).
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from dcagen.build import deployment_of
from dcagen.monitor import LtsMonitor
from dcagen.runtime import RunResult, RunStatus, Runtime, SimClock
from semantics.explore import explore
from tests.runtime import tidy_controllers as tc
from tests.runtime.runtime_helpers import model_of

SPEC = Path(__file__).resolve().parents[2] / "examples" / "tidy_up.dca"
CLASSES = {"Timeout": tc.Timeout, "FindObject": tc.FindObject, "PlaceObject": tc.PlaceObject}


def _run(
    timeout_s: float, script: dict[str, tuple[float, bool]] | None, seed: int = 0
) -> tuple[RunResult, LtsMonitor]:
    text = SPEC.read_text(encoding="utf-8").replace(
        'Timeout("robot", 120)', f'Timeout("robot", {timeout_s:g})'
    )
    model = model_of(text)
    mon = LtsMonitor(explore(model))
    tc.SCRIPT.clear()
    tc.SCRIPT.update(script or {})
    tc._rng.seed(seed)
    tc.CALCS.clear()
    res = Runtime(deployment_of(model), CLASSES, clock=SimClock(), sinks=[mon]).run(until=1000.0)
    assert mon.violation is None, mon.violation.report()
    return res, mon


def _labels(res: RunResult) -> list[str]:
    return [e.label.replace("(main.", "(") for e in res.trace]


def test_all_objects_placed_before_the_timeout() -> None:
    res, _ = _run(120, {"A": (10.0, True), "B": (20.0, True), "C": (30.0, True)})
    assert res.status is RunStatus.DONE
    labels = _labels(res)
    assert labels[-2:] == ["stop(timeout)", "done(main)"]
    assert [x for x in labels if x.startswith("done(place")] == [
        "done(placeA)",
        "done(placeB)",
        "done(placeC)",
    ]
    assert res.trace[-1].time == pytest.approx(35.0)


def test_the_timeout_wins_and_preempts_what_still_runs() -> None:
    res, _ = _run(30, {"A": (10.0, True), "B": (26.0, True), "C": (40.0, True)})
    labels = _labels(res)
    assert res.status is RunStatus.DONE and res.value == '"timeout"'
    i = labels.index("done(timeout)")
    assert labels[i:] == ["done(timeout)", "stop(placeB)", "stop(findC)", "done(main)"]
    assert "done(placeA)" in labels[:i]
    t = res.trace[i].time
    assert t == pytest.approx(30.0)
    assert not [c for c in tc.CALCS if c[1] > t + 1e-9], "a loser calculated after the timeout won"


def test_a_search_that_fails_never_places_and_random_runs_show_both_endings() -> None:
    res, _ = _run(120, {"A": (10.0, True), "B": (20.0, False), "C": (30.0, True)})
    assert "start(placeB)" not in _labels(res)
    assert res.status is RunStatus.FAILED  # `,` ends ✗ when one branch failed; `#` passes it on
    endings = set()
    for seed in range(12):
        res, mon = _run(45, None, seed=random.Random(seed).randint(0, 10**6))
        labels = _labels(res)
        endings.add("timeout" if "done(timeout)" in labels else "all ended")
        assert mon.checked == len(res.trace)
    assert endings == {"timeout", "all ended"}
