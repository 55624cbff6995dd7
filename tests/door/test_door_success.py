"""Stiff and soft doors of the standard family open; the time budget ends an attempt safely.

Episodes of ``door_opening_robust.dca`` with the sensor models on (seeded: deterministic).
Seed 7 has one of the stiffest closers of the benchmark's 100 (21.5 N m/rad, a left-hand
door: ~64 N at the grasp at 70 deg), which the jam detector used to stop while the pull
stalled; seed 94 a soft one (9.2 N m/rad) whose latch the press used to leave half
released.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from examples.door.scenarios import Scenario, run_scenario
from examples.door.task import ROBUST_SPEC, Outcome
from models.scene import required_pull_force, sample_scene


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("seed", [7, 94], ids=["stiff", "soft"])
def test_a_standard_door_opens_under_the_force_limit(seed: int) -> None:
    sc = Scenario(seed, "standard")
    if seed == 7:  # the scenario is what the test says it is
        assert required_pull_force(sample_scene(seed, family="standard"), 1.22) > 60.0
    s = run_scenario(sc)
    assert s.outcome is Outcome.OPENED, (s.verdict, s.failures)
    assert s.peak_force < sc.task().force_limit and s.attempts == 1


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_spent_time_budget_ends_the_task_through_the_safe_stop(tmp_path: Path) -> None:
    # The robust spec with a budget of 12 s: the first attempt (~15-20 s) is still going
    # when it runs out, so the task ends through the spec, not by the episode's limit.
    for name in ("door_declarations.dca", "door_detectors.dca"):
        shutil.copy(ROBUST_SPEC.parent / name, tmp_path / name)
    text = ROBUST_SPEC.read_text()
    assert "Deadline(host1, 45)" in text
    spec = tmp_path / ROBUST_SPEC.name
    spec.write_text(text.replace("Deadline(host1, 45)", "Deadline(host1, 12)"))
    s = run_scenario(Scenario(7, "standard"), spec)
    assert s.outcome is Outcome.ENDED_SAFELY, (s.verdict, s.failures)
    first, last = s.failures[0], s.failures[-1]
    assert first[1] == "main.dooropensyst.deadline.budget" and 12.0 <= first[0] < 12.1
    assert last[1] == "main.dooropensyst.halt" and s.sim_time < 60.0
