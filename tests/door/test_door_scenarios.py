"""The randomized scenarios of the benchmark (``examples.door.scenarios``)."""

from __future__ import annotations

import dataclasses

import pytest

from examples.door.scenarios import (
    JAM_RANGE,
    Scenario,
    jam_angle,
    jammed_door_scenarios,
    run_scenario,
    scenarios,
)
from examples.door.task import Outcome
from models.scene import sample_scene


def test_scenarios_are_the_samplers_doors_seed_by_seed() -> None:
    got = scenarios(3, family="standard", first=5)
    assert [s.seed for s in got] == [5, 6, 7]
    assert all(s.sensors and s.compliance for s in got)
    assert [s.scene for s in got] == [sample_scene(k, family="standard") for k in (5, 6, 7)]
    assert scenarios(3, family="standard", first=5) == got  # the same seeds, the same doors
    assert got[0].scene != got[1].scene
    assert Scenario(5, "compliance").scene.hinge_tilt != 0.0


def test_jammed_doors_are_the_standard_doors_stuck_inside_the_jam_range() -> None:
    got = jammed_door_scenarios(4, first=3, sensors=False)
    assert [s.seed for s in got] == [3, 4, 5, 6]
    assert [s.scene for s in got] == [sample_scene(k, family="standard") for k in (3, 4, 5, 6)]
    angles = [s.faults.door_stuck_at for s in got]
    assert angles == [jam_angle(k) for k in (3, 4, 5, 6)] and len(set(angles)) == 4
    lo, hi = JAM_RANGE
    assert all(a is not None and lo <= a <= hi for a in angles)
    assert not any(s.sensors for s in got) and all(s.compliance for s in got)
    assert not jammed_door_scenarios(1, compliance=False)[0].compliance
    with pytest.raises(ValueError, match="n and first"):
        jammed_door_scenarios(2, first=-1)


def test_bad_scenarios_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="family must be one of"):
        Scenario(0, "nosuch")
    with pytest.raises(ValueError, match="n and first"):
        scenarios(-1)


def test_an_episode_that_raises_is_an_unsafe_summary_not_a_crash(monkeypatch: pytest.MonkeyPatch) -> None:
    import examples.door.loop as loop

    class Exploding:
        def __init__(self, *_: object, **__: object) -> None:
            raise RuntimeError("the simulation diverged")

    monkeypatch.setattr(loop, "DoorLoop", Exploding)
    s = run_scenario(Scenario(0, "legacy", sensors=False))
    assert s.outcome is Outcome.UNSAFE and s.verdict.cause == "exception"
    assert "RuntimeError: the simulation diverged" in s.verdict.detail


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_compliance_keeps_a_door_that_jams_mid_swing_under_the_limit_and_safe() -> None:
    # The standard door of seed 2, jammed mid-swing (ideal sensors: deterministic). With
    # the force-saturated admittance the pull stalls under the limit, the stall detector
    # ends the task and the safe stop follows: ended safely. Without the compliant
    # controller the rigid pull drives the force to several times the limit.
    stuck = jammed_door_scenarios(1, first=2, sensors=False)[0]
    on = run_scenario(stuck)
    off = run_scenario(dataclasses.replace(stuck, compliance=False))
    limit = stuck.task().force_limit
    for s in (on, off):
        assert s.ended_by.startswith("root ended: fail"), s.ended_by
        assert s.failures[-1][1] == "main.dooropensyst.halt"
    assert on.outcome is Outcome.ENDED_SAFELY and on.verdict.cause == "door jammed", on.verdict
    assert on.peak_force < limit, on.peak_force
    assert off.outcome is Outcome.UNSAFE and off.peak_force > 3.0 * limit, off.verdict
