"""The door's physics: latched unless the handle is pressed far enough, closer, jammed latch."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from models.params import DOOR
from models.robot import SceneIndex, reset_home
from models.scene import SceneParams, build_scene, sample_scene

OPEN_ENOUGH = np.deg2rad(60.0)
SHUT = np.deg2rad(0.5)  # the latched door may move by the bolt's clearance, no more


@dataclass
class Trace:
    hinge: np.ndarray
    handle: np.ndarray
    latch: np.ndarray


def simulate(
    params: SceneParams,
    *,
    pull: float,
    handle_torque: float,
    seconds: float,
    release_at: float | None = None,
) -> Trace:
    """Pull (N, > 0 towards the robot) on the door at the handle spindle, normal to the leaf,
    and twist the handle with ``handle_torque`` (N m, > 0 presses it down; ramped up over
    0.2 s, as a hand would), both until ``release_at``. The robot stays at home, far
    from the door."""
    model = build_scene(params)
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    leaf = ix.door_leaf_body
    steps = round(seconds / model.opt.timestep)
    hinge, handle, latch = np.empty(steps), np.empty(steps), np.empty(steps)
    for k in range(steps):
        data.xfrc_applied[leaf] = 0.0
        data.qfrc_applied[ix.handle_qvel] = 0.0
        if release_at is None or data.time < release_at:
            point = data.site_xpos[ix.handle_spindle_site]
            force = -pull * data.xmat[leaf].reshape(3, 3)[:, 0]  # -x of the leaf: towards the robot
            data.xfrc_applied[leaf, :3] = force
            data.xfrc_applied[leaf, 3:] = np.cross(point - data.xipos[leaf], force)
            data.qfrc_applied[ix.handle_qvel] = handle_torque * min(1.0, data.time / 0.2)
        mujoco.mj_step(model, data)
        hinge[k] = data.qpos[ix.door_hinge_qpos]
        handle[k] = data.qpos[ix.handle_qpos]
        latch[k] = data.qpos[ix.latch_qpos]
    return Trace(hinge, handle, latch)


def torque_to_hold_handle_at(angle: float) -> float:
    """Handle torque that balances its spring at ``angle`` (ignoring the lever's weight and
    the bolt spring, which shift the angle by a few hundredths of a radian)."""
    return DOOR.handle_stiffness * (angle + DOOR.handle_preload_angle)


@pytest.mark.parametrize("pull", [80.0, -80.0], ids=["pulled", "pushed"])
def test_latched_door_stays_shut_without_the_handle(pull: float) -> None:
    tr = simulate(SceneParams(), pull=pull, handle_torque=0.0, seconds=1.0)
    assert np.abs(tr.hinge).max() < SHUT
    assert np.abs(tr.handle).max() < 0.02


def test_handle_pressed_below_the_release_angle_does_not_free_the_door() -> None:
    target = DOOR.latch_release_angle - 0.12
    tr = simulate(SceneParams(), pull=60.0, handle_torque=torque_to_hold_handle_at(target), seconds=1.0)
    assert 0.5 * DOOR.latch_release_angle < tr.handle.max() < DOOR.latch_release_angle  # pressed, not enough
    assert 0.003 < tr.latch.max() < DOOR.latch_engagement  # the bolt moved, but not out of the strike
    assert np.abs(tr.hinge).max() < SHUT


def test_handle_pressed_past_the_release_angle_and_pulled_opens_the_door() -> None:
    tr = simulate(SceneParams(), pull=40.0, handle_torque=2.5, seconds=1.5)
    assert tr.handle.max() > DOOR.latch_release_angle
    assert tr.latch.max() > DOOR.latch_engagement
    assert tr.hinge.max() > OPEN_ENOUGH


def test_pressing_alone_does_not_open_the_door() -> None:
    """The closer keeps an unlatched door shut when nobody pulls."""
    tr = simulate(SceneParams(), pull=0.0, handle_torque=2.5, seconds=1.0)
    assert tr.handle[-1] > DOOR.latch_release_angle
    assert np.abs(tr.hinge).max() < SHUT


def test_closer_returns_the_released_door_and_it_latches_again() -> None:
    tr = simulate(SceneParams(), pull=40.0, handle_torque=2.5, seconds=6.0, release_at=1.2)
    assert tr.hinge[:1200].max() > OPEN_ENOUGH
    end = slice(-500, None)
    assert np.abs(tr.hinge[end]).max() < SHUT
    assert np.abs(tr.latch[end]).max() < 0.002  # the bolt sprang back out: latched
    assert np.abs(tr.handle[end]).max() < 0.02


def test_latched_again_after_closing_holds_a_pull() -> None:
    """After the closer shut it, the ramp pushed the bolt in and it sprang back into the strike."""
    model = build_scene(SceneParams())
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    data.qpos[ix.door_hinge_qpos] = 0.3  # start ajar: the closer shuts it
    leaf = ix.door_leaf_body
    for _ in range(3000):
        mujoco.mj_step(model, data)
    assert abs(data.qpos[ix.door_hinge_qpos]) < SHUT
    for _ in range(800):
        point = data.site_xpos[ix.handle_spindle_site]
        force = -80.0 * data.xmat[leaf].reshape(3, 3)[:, 0]
        data.xfrc_applied[leaf, :3] = force
        data.xfrc_applied[leaf, 3:] = np.cross(point - data.xipos[leaf], force)
        mujoco.mj_step(model, data)
    assert abs(data.qpos[ix.door_hinge_qpos]) < SHUT


def test_jammed_latch_keeps_the_door_shut_with_the_handle_pressed() -> None:
    tr = simulate(SceneParams(jammed_latch=True), pull=80.0, handle_torque=2.5, seconds=1.5)
    assert tr.handle.max() > DOOR.latch_release_angle  # the handle turns ...
    assert np.abs(tr.latch).max() < 0.002  # ... but the bolt does not move
    assert np.abs(tr.hinge).max() < SHUT


@pytest.mark.parametrize("seed", [0, 7])
def test_randomised_doors_open_the_same_way(seed: int) -> None:
    params = sample_scene(seed)
    shut = simulate(params, pull=60.0, handle_torque=0.0, seconds=0.6)
    assert np.abs(shut.hinge).max() < SHUT
    opened = simulate(params, pull=40.0, handle_torque=2.5, seconds=1.5)
    assert opened.hinge.max() > OPEN_ENOUGH


def test_more_hinge_friction_lets_the_same_pull_open_the_door_less() -> None:
    run = {"pull": 25.0, "handle_torque": 2.5, "seconds": 1.5}
    slick = simulate(SceneParams(hinge_friction=0.3), **run)
    stiff = simulate(SceneParams(hinge_friction=2.0), **run)
    assert slick.hinge[-1] > stiff.hinge[-1] + 0.05


def test_a_stiffer_closer_pulls_the_released_door_back_faster() -> None:
    run = {"pull": 40.0, "handle_torque": 2.5, "seconds": 2.0, "release_at": 1.0}
    soft = simulate(SceneParams(closer_stiffness=4.0), **run)
    stiff = simulate(SceneParams(closer_stiffness=12.0), **run)
    assert stiff.hinge[-1] < soft.hinge[-1]


@pytest.mark.parametrize(
    "params",
    [
        SceneParams(hinge_side="left"),
        SceneParams(hinge_side="left", door_width=0.80, handle_backset=0.055, handle_length=0.11,
                    handle_standoff=0.05),
        SceneParams(door_width=1.0, handle_backset=0.07, handle_length=0.15, handle_standoff=0.07),
        SceneParams(hinge_side="left", hinge_tilt=np.deg2rad(3.0)),
    ],
    ids=["left", "left-narrow", "right-wide", "left-tilted"],
)
def test_every_geometry_latches_and_opens_like_the_nominal_door(params: SceneParams) -> None:
    """Mirrored, resized and tilted doors keep the latch's logic: shut unless pressed."""
    shut = simulate(params, pull=60.0, handle_torque=0.0, seconds=0.6)
    assert np.abs(shut.hinge).max() < SHUT
    opened = simulate(params, pull=40.0, handle_torque=2.5, seconds=1.5)
    assert opened.handle.max() > DOOR.latch_release_angle
    assert opened.hinge.max() > OPEN_ENOUGH


def test_a_tilted_hinge_lifts_the_handle_as_the_door_opens() -> None:
    for side in ("right", "left"):
        heights = []
        for tilt in (0.0, np.deg2rad(3.0)):
            model = build_scene(SceneParams(hinge_side=side, hinge_tilt=tilt))
            data = mujoco.MjData(model)
            ix = SceneIndex.from_model(model)
            data.qpos[ix.door_hinge_qpos] = np.deg2rad(70.0)
            mujoco.mj_forward(model, data)
            heights.append(float(data.site_xpos[ix.handle_grip_site][2]))
        assert 0.02 < heights[1] - heights[0] < 0.06, side
