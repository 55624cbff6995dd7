"""The models support the task: a scripted controller opens the door with the robot itself.

This is a test of the *models* (reach, grasp geometry, finger hooks, servo gains, latch
threshold, closer force), not of the task's controllers: it drives the TCP with plain
resolved-rate control (damped least squares on the Pinocchio Jacobian, base + arm) along
ground-truth poses read from the scene (approach, grasp, press the lever about its
spindle, pull along the door's arc). The real controllers use vision, compliance and a QP.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from models.kinematics import Kinematics, q_from_mujoco
from models.params import DOOR
from models.robot import SceneIndex, command_gripper, command_velocities, external_wrench, reset_home
from models.scene import SceneParams, build_scene, sample_scene

CONTROL_DECIMATION = 2  # 500 Hz control on 1 kHz physics
PRESS_ANGLE = 0.62  # rad, past the 0.5 rad release angle, short of the 0.70 stop
PULL_ANGLE = 1.3  # rad of door rotation the script asks for


@dataclass
class Outcome:
    door_angle: float
    peak_force: float  # N, |external force on the gripper| after the start-up transient
    handle_at_first_motion: float  # handle angle when the door first moved 0.02 rad


def run_script(params: SceneParams, seconds: float = 12.0) -> Outcome:
    model = build_scene(params)
    data = mujoco.MjData(model)
    ix = SceneIndex.from_model(model)
    reset_home(model, data, ix)
    kin = Kinematics()
    frame = model.body("door/frame").id
    rd = data.xmat[frame].reshape(3, 3)
    xd, zd = rd[:, 0].copy(), rd[:, 2].copy()
    grip = data.site_xpos[ix.handle_grip_site].copy()
    spindle = data.site_xpos[ix.handle_spindle_site].copy()
    hinge = data.xpos[ix.door_leaf_body].copy()
    # Approach along the door normal, fingers closing vertically around the horizontal lever.
    r_grasp = np.column_stack([np.cross(zd, xd), zd, xd])
    w_inv = np.linalg.inv(np.diag([4.0, 4.0, 4.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]))

    def target(t: float) -> tuple[np.ndarray, np.ndarray, float]:
        if t < 2.0:
            return grip - 0.12 * xd, r_grasp, 0.04
        if t < 3.5:
            return grip, r_grasp, 0.04
        if t < 4.0:
            return grip, r_grasp, 0.0
        press = pin.exp3(xd * PRESS_ANGLE * min(1.0, (t - 4.0) / 1.5))
        p, r = spindle + press @ (grip - spindle), press @ r_grasp
        if t < 6.0:
            return p, r, 0.0
        swing = pin.exp3(zd * PULL_ANGLE * min(1.0, (t - 6.0) / 5.0))
        return hinge + swing @ (p - hinge), swing @ r, 0.0

    peak, handle_at_motion = 0.0, float("nan")
    for k in range(round(seconds / model.opt.timestep)):
        if k % CONTROL_DECIMATION == 0:
            q = q_from_mujoco(data.qpos, ix.robot_qpos)
            p_des, r_des, opening = target(data.time)
            tool = kin.fk(q)
            err = np.r_[p_des - tool.translation, pin.log3(r_des @ tool.rotation.T)]
            jac = kin.jacobian(q)
            v = w_inv @ jac.T @ np.linalg.solve(jac @ w_inv @ jac.T + 1e-3 * np.eye(6), 5.0 * err)
            command_velocities(data, ix, v[:3], v[3:])
            command_gripper(data, ix, opening)
            if data.time > 0.5:  # the F/T is read at the control rate, as a controller would
                peak = max(peak, float(np.linalg.norm(external_wrench(model, data, ix)[:3])))
        mujoco.mj_step(model, data)
        if np.isnan(handle_at_motion) and data.qpos[ix.door_hinge_qpos] > 0.02:
            handle_at_motion = float(data.qpos[ix.handle_qpos])
    return Outcome(float(data.qpos[ix.door_hinge_qpos]), peak, handle_at_motion)


@pytest.mark.parametrize("seed", [None, pytest.param(2, marks=pytest.mark.slow)])
def test_scripted_grasp_press_pull_opens_the_door_past_70_degrees(seed: int | None) -> None:
    out = run_script(SceneParams() if seed is None else sample_scene(seed))
    assert out.door_angle > np.deg2rad(70.0)
    assert out.handle_at_first_motion > DOOR.latch_release_angle  # opened because it was unlatched
    assert out.peak_force < 60.0


def test_scripted_pull_on_a_jammed_latch_leaves_the_door_shut_and_loads_the_wrist() -> None:
    """What the spec's force-limit preemption must catch: the door does not move and the
    wrist force climbs far past anything the normal run sees."""
    out = run_script(SceneParams(jammed_latch=True), seconds=7.5)
    assert abs(out.door_angle) < np.deg2rad(0.5)
    assert np.isnan(out.handle_at_first_motion)
    assert out.peak_force > 100.0
