"""The pull's model and pace (``examples/door/control/door_model.py``) on synthetic arcs (no physics)."""

from __future__ import annotations

import numpy as np
import pytest

from examples.door.control.door_model import DoorModel, PullPace
from tests.door.test_door_controllers import _belief, swing


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["right", "left"])
@pytest.mark.parametrize("true_distance", [0.72, 0.94])
@pytest.mark.parametrize("depth", [0.0, 0.02, 0.04])
def test_the_arc_finds_a_hinge_pin_behind_the_face(side: float, true_distance: float, depth: float) -> None:
    """The pin sits in the leaf's thickness, ``depth`` behind the face the laser sees: the
    fit finds its depth as well as its distance (held on the face line, a 2 cm depth bent
    the fitted distance by 0.1-0.15 m and the model angle by degrees)."""
    p0 = np.array([1.44, 0.08 - side * 0.06, 1.0])
    m = DoorModel.from_grasp(p0, _belief(side), 0.83)
    hinge = np.array([1.5 + depth, 0.08 - side * true_distance])
    rel0 = p0[:2] - hinge
    xy = swing(m, hinge, rel0, side, np.linspace(0.0, 0.5, 50), 0.0005, np.random.default_rng(2))
    assert np.linalg.norm(m.hinge - hinge) < 0.015
    assert m.radius == pytest.approx(float(np.linalg.norm(rel0)), abs=0.015)
    assert m.angle(np.r_[xy, 1.0]) == pytest.approx(0.5, abs=0.015)


def _pull(pace: PullPace, target: float, lag: float, seconds: float) -> tuple[float, float]:
    """A tool that moves at the commanded speed less ``lag`` (the yield and the servos'
    droop under load; never backwards): (last command, last speed)."""
    dt, x, command, speed = 0.002, 0.0, target, 0.0
    for k in range(round(seconds / dt)):
        command = pace.speed(k * dt, np.array([x, 0.0, 1.0]), target, dt)
        speed = max(command - lag, 0.0)
        x += speed * dt
    return command, speed


def test_the_pace_makes_up_for_the_lag_under_load() -> None:
    command, speed = _pull(PullPace(cap=0.3), target=0.2, lag=0.07, seconds=3.0)
    assert speed == pytest.approx(0.2, abs=0.005)
    assert command == pytest.approx(0.27, abs=0.005)


def test_the_pace_never_commands_more_than_its_cap() -> None:
    # A door that does not move (all of the command is lost): the cap, no more.
    command, speed = _pull(PullPace(cap=0.3), target=0.2, lag=1.0, seconds=2.0)
    assert command == pytest.approx(0.3) and speed == 0.0
    # A target above the cap is cut to it.
    assert _pull(PullPace(cap=0.3), target=0.5, lag=0.0, seconds=0.5)[0] == pytest.approx(0.3)


def test_without_lag_the_pace_adds_nothing() -> None:
    pace = PullPace(cap=0.3)
    command, _ = _pull(pace, target=0.2, lag=0.0, seconds=1.0)
    assert command == pytest.approx(0.2) and pace.boost == pytest.approx(0.0, abs=1e-9)
