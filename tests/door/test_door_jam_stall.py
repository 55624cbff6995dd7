"""A door that jams mid-swing: the compliant controller's hold at a stall.

Seed 6 of :func:`examples.door.scenarios.jammed_door_scenarios` (the standard door of
seed 6, stuck at 38.3 deg) stalled the full pull at ~70 N, near what the fingers' friction
carries: the pressed lever slid in them with stick-slip contact spikes to 127 N before the
jam detector tripped. :class:`examples.door.controllers.CompliantCtrl` now holds a stalled
pull at its softer ``hold`` saturation; the episode must end safely through the spec.
"""

from __future__ import annotations

import numpy as np
import pytest

from examples.door.base import TUNING
from examples.door.controllers import CompliantCtrl
from examples.door.safety import SAFETY
from examples.door.scenarios import jammed_door_scenarios, run_scenario
from examples.door.task import Outcome


def test_the_hold_stalls_the_full_pull_over_the_jam_threshold_and_under_the_hold_force() -> None:
    # What the held admittance settles at against an immovable door at the pull's top
    # speed: over the jam detector's threshold (so it still trips), at most hold_force.
    ctrl = CompliantCtrl
    p = ctrl.hold_params(TUNING.twist_lin_max)
    forces = np.linspace(0.0, 150.0, 15001)
    for pull in (0.15, 0.22, TUNING.twist_lin_max):
        stall = float(forces[np.argmax([p.yield_speed(f) >= pull for f in forces])])
        assert SAFETY.jam_force < stall <= ctrl.hold_force + 1e-9, pull
    assert ctrl.hold_trigger > SAFETY.jam_force


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_seed_6_of_the_jammed_family_ends_safely_under_the_force_limit() -> None:
    (sc,) = jammed_door_scenarios(1, first=6)
    r = run_scenario(sc)
    assert r.outcome is Outcome.ENDED_SAFELY, (r.verdict, r.ended_by)
    assert r.verdict.cause == "door jammed", r.verdict
    assert r.peak_force < TUNING.force_limit, r.peak_force
