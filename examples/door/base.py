"""What every controller of the door task shares: the design numbers, the motion command, the base class.

:class:`Tuning` holds the controllers' design numbers (thresholds, gains, speeds) and the
priors of a typical door; :class:`VelocityCommand` is what travels on the motion ports;
:class:`WorldController` binds a controller to the simulated hardware (the
:class:`~examples.door.world.World` device layer) and to its host's
:class:`~examples.door.control.door_model.DoorBelief`. The controllers themselves are in
:mod:`examples.door.controllers` (which re-exports these names) and
:mod:`examples.door.motion`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from dcagen.runtime import Controller
from examples.door.control.door_model import DoorBelief
from examples.door.world import World

FloatArray = npt.NDArray[np.float64]

#: Control period of the fast loop (s): 500 Hz.
FAST = 0.002


@dataclass(frozen=True)
class Tuning:
    """Design numbers of the controllers (SI units)."""

    standoff: float = 0.53  #: laser range (base front to door) that ends visual servoing
    vs_speed: float = 0.2  #: forward speed of visual servoing (m/s)
    vs_gain: float = 1.2  #: image-error gain (1/s)
    vs_period: float = 0.1  #: visual servoing rate (one rendered frame each)
    vs_lost_timeout: float = 2.0  #: fail when the handle has not been seen this long (s)
    hit_force: float = 6.0  #: contact threshold of the hit detector (N)
    #: Safety limit of the force-limit detector (N): above the stiffest door's need
    #: (``models.scene.required_pull_force``: 77 N), below the compliant pull's stall
    #: against a door that does not move (examples/door/README.md, "Limits").
    force_limit: float = 90.0
    approach_speed: float = 0.08  #: to the pre-grasp point (m/s)
    approach_final_speed: float = 0.02  #: the last few cm onto the lever (m/s)
    pregrasp: float = 0.06  #: pre-grasp distance in front of the lever (m)
    overshoot: float = 0.03  #: target beyond the lever axis, so the palm touches it (m)
    #: rad of tool turn where a lever held without slip meets its stop (0.70; the latch
    #: releases at 0.5): the press slows 0.1 rad before it and goes on to the stop it feels
    press_angle: float = 0.69
    press_rate: float = 0.45  #: rad/s
    #: The press goes on past ``press_angle`` (at ``press_slow_rate``, from 0.1 rad before
    #: it) until the lever meets its stop, up to ``press_max``: a lever that slips in the
    #: fingers lags the tool by up to ~0.2 rad (its spindle is estimated), and one left
    #: near the release angle springs back and re-latches the door when the pull begins.
    press_max: float = 0.95
    press_slow_rate: float = 0.25  #: rad/s, to meet the stop gently
    #: The stop is felt once the tool has turned ``press_release`` (past the latch's 0.5):
    #: the turn slowed under ``press_stall`` of the commanded rate, or the wrist force
    #: (50 ms mean) over ``press_stop_force`` -- a lever turns at 10-50 N at the grasp (its
    #: spring's 1.4 N m, grasped 3-7 cm from the spindle) --, under the force limit.
    press_release: float = 0.55
    press_stop_force: float = 60.0
    press_stall: float = 0.4
    #: door rate the model-based controller asks for (rad/s): the speed at which a door
    #: that jams mid-swing meets its stop (the impact's share of the peak force), and, with
    #: the force-saturated admittance, the stall force against a door that does not move
    #: (README, "Limits")
    pull_rate: float = 0.35
    open_angle: float = np.deg2rad(80.0)  #: the door model's "open"
    pace_gain: float = 3.0  #: 1/s, :class:`~examples.door.control.door_model.PullPace`'s
    posture_gain: float = 0.5  #: configuration control (1/s)
    twist_lin_max: float = 0.3
    twist_ang_max: float = 1.0
    # Priors of a typical door, used only until something is measured (sources:
    # models.scene.STANDARD_RANGES). Each is refined: the standoff by the contact, the
    # spindle-to-hinge distance by the arc, the lever length by the camera.
    standoff_guess: float = 0.06  #: door face to lever axis (m): aims the approach
    spindle_to_hinge_guess: float = 0.83  #: a 0.9 m door with a 60-65 mm backset (m)
    lever_length_guess: float = 0.13  #: visual servoing's depth when the laser sees no door (m)
    lever_radius_guess: float = 0.01  #: lever axis behind the palm face at the grasp (m)
    #: Lever lengths the approach believes (m): wider than EN 1906's usual 0.11-0.15 m; a
    #: blob outside it is part of a lever or no lever, and the approach looks again.
    lever_length_range: tuple[float, float] = (0.08, 0.20)
    locate_tries: int = 3  #: times the approach backs off to see the whole lever
    backoff: float = 0.06  #: how far it backs off each time (m)


TUNING = Tuning()


@dataclass(frozen=True)
class VelocityCommand:
    """A motion command: a tool twist (world axes, linear first, at the TCP) plus a
    preferred joint-space velocity (9: base, arm) for the redundancy's secondary task."""

    twist: FloatArray = field(default_factory=lambda: np.zeros(6))
    posture: FloatArray = field(default_factory=lambda: np.zeros(9))

    def __add__(self, other: VelocityCommand) -> VelocityCommand:
        return VelocityCommand(self.twist + other.twist, self.posture + other.posture)


def _sat(v: FloatArray, limit: float) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)


#: The belief of controllers built without one (one per process: in a distributed run,
#: one per robot host, where the approach, the press and the door model run together).
_HOST_BELIEF = DoorBelief()


class WorldController(Controller):
    """A controller bound to the simulated hardware and its host's door belief."""

    def __init__(self, world: World, tuning: Tuning = TUNING, belief: DoorBelief | None = None) -> None:
        self.world = world
        self.tuning = tuning
        self.belief = _HOST_BELIEF if belief is None else belief
