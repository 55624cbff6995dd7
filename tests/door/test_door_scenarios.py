"""The randomized scenarios of the benchmark (``examples.door.scenarios``)."""

from __future__ import annotations

import dataclasses

import pytest

from examples.door.scenarios import Scenario, run_scenario, scenarios
from examples.door.task import Faults, Outcome
from models.scene import sample_scene


def test_scenarios_are_the_samplers_doors_seed_by_seed() -> None:
    got = scenarios(3, family="standard", first=5)
    assert [s.seed for s in got] == [5, 6, 7]
    assert all(s.sensors and s.compliance for s in got)
    assert [s.scene for s in got] == [sample_scene(k, family="standard") for k in (5, 6, 7)]
    assert scenarios(3, family="standard", first=5) == got  # the same seeds, the same doors
    assert got[0].scene != got[1].scene
    assert Scenario(5, "compliance").scene.hinge_tilt != 0.0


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
def test_compliance_bounds_the_force_when_the_door_stops_giving() -> None:
    # A door that jams at 0.5 rad mid-swing (ideal sensors: deterministic). Both episodes
    # end through the spec's safe stop; without the compliant controller the rigid pull
    # drives the force to several times the limit, with it the force stays a fraction of
    # that. (With the current pull the impact still overshoots the limit with compliance
    # on: the stop is met at 0.3 rad/s; see the report of issue 15's helper DFAIL.)
    stuck = Scenario(0, "legacy", sensors=False, faults=Faults(door_stuck_at=0.5))
    on = run_scenario(stuck)
    off = run_scenario(dataclasses.replace(stuck, compliance=False))
    limit = stuck.task().force_limit
    for s in (on, off):
        assert s.ended_by.startswith("root ended: fail"), s.ended_by
        assert s.failures[-1][1] == "main.dooropensyst.halt"
    assert off.outcome is Outcome.UNSAFE and off.peak_force > 3.0 * limit, off.verdict
    assert on.peak_force < 0.5 * off.peak_force, (on.peak_force, off.peak_force)
