"""The Pinocchio model agrees with the MuJoCo scene: FK, frame Jacobians, inertia matrix."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models.kinematics import NQ, Kinematics, build_model, q_from_mujoco, q_to_mujoco, v_from_mujoco
from models.params import ARM
from models.robot import SceneIndex
from models.scene import build_scene

TOL = 1e-9
N_CONFIGS = 200
FINGER_OPENING = 0.02


@pytest.fixture(scope="module")
def scene() -> tuple[mujoco.MjModel, mujoco.MjData, SceneIndex]:
    model = build_scene()
    return model, mujoco.MjData(model), SceneIndex.from_model(model)


@pytest.fixture(scope="module")
def kin() -> Kinematics:
    return Kinematics(build_model(FINGER_OPENING))


def _random_configs(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.r_[-3.0, -3.0, -np.pi, [lk.qlim[0] for lk in ARM]]
    hi = np.r_[3.0, 3.0, np.pi, [lk.qlim[1] for lk in ARM]]
    return rng.uniform(lo, hi, size=(n, NQ))


def _set(model: mujoco.MjModel, data: mujoco.MjData, ix: SceneIndex, q: np.ndarray) -> None:
    data.qpos[:] = 0.0
    q_to_mujoco(q, data.qpos, ix.robot_qpos)
    data.qpos[ix.finger_qpos] = FINGER_OPENING
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_camlight(model, data)


def test_fk_and_jacobians_agree_with_mujoco_on_random_configurations(scene, kin) -> None:
    model, data, ix = scene
    sites = {"tcp": ix.tcp_site, "wrist_ft": ix.wrist_ft_site, "flange": ix.flange_site}
    worst = 0.0
    for q in _random_configs(N_CONFIGS, seed=1):
        _set(model, data, ix, q)
        for frame, site in sites.items():
            pose = kin.fk(q, frame)
            np.testing.assert_allclose(pose.translation, data.site_xpos[site], atol=TOL, rtol=0)
            np.testing.assert_allclose(pose.rotation, data.site_xmat[site].reshape(3, 3), atol=TOL, rtol=0)
            jacp = np.zeros((3, model.nv))
            jacr = np.zeros((3, model.nv))
            mujoco.mj_jacSite(model, data, jacp, jacr, site)
            jac = kin.jacobian(q, frame, reference="world")
            assert jac.shape == (6, NQ)
            np.testing.assert_allclose(jac[:3], jacp[:, ix.robot_qvel], atol=TOL, rtol=0)
            np.testing.assert_allclose(jac[3:], jacr[:, ix.robot_qvel], atol=TOL, rtol=0)
            worst = max(worst, float(np.abs(jac[:3] - jacp[:, ix.robot_qvel]).max()))
        # The finger dofs are not in the Pinocchio model: nothing else moves the tool.
        jacp = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jacp, None, ix.tcp_site)
        others = np.ones(model.nv, dtype=bool)
        others[ix.robot_qvel] = False
        others[ix.finger_qvel] = False
        assert np.abs(jacp[:, others]).max() == 0.0
    assert worst < TOL


def test_camera_frames_agree_with_mujoco_cameras(scene, kin) -> None:
    model, data, ix = scene
    for q in _random_configs(50, seed=2):
        _set(model, data, ix, q)
        for frame, cam in (("wrist_cam", ix.wrist_cam), ("base_cam", ix.base_cam)):
            pose = kin.fk(q, frame)
            np.testing.assert_allclose(pose.translation, data.cam_xpos[cam], atol=TOL, rtol=0)
            np.testing.assert_allclose(pose.rotation, data.cam_xmat[cam].reshape(3, 3), atol=TOL, rtol=0)


def test_inertia_matrix_agrees_with_mujoco(scene, kin) -> None:
    """Same masses, COMs, inertias and armature: the base+arm block of M matches."""
    model, data, ix = scene
    full = np.zeros((model.nv, model.nv))
    for q in _random_configs(50, seed=3):
        _set(model, data, ix, q)
        mujoco.mj_crb(model, data)
        mujoco.mj_fullM(model, data, full)
        np.testing.assert_allclose(kin.mass_matrix(q), full[ix.robot_qvel, ix.robot_qvel], atol=TOL, rtol=0)


def test_local_jacobian_is_the_world_one_in_frame_axes(kin) -> None:
    for q in _random_configs(10, seed=4):
        rot = kin.fk(q).rotation
        world = kin.jacobian(q, reference="world")
        local = kin.jacobian(q, reference="local")
        np.testing.assert_allclose(local[:3], rot.T @ world[:3], atol=TOL)
        np.testing.assert_allclose(local[3:], rot.T @ world[3:], atol=TOL)


def test_state_mapping_round_trips(scene) -> None:
    model, _, ix = scene
    q = _random_configs(1, seed=5)[0]
    qpos = np.zeros(model.nq)
    q_to_mujoco(q, qpos, ix.robot_qpos)
    np.testing.assert_array_equal(q_from_mujoco(qpos, ix.robot_qpos), q)
    qvel = np.arange(model.nv, dtype=float)
    np.testing.assert_array_equal(v_from_mujoco(qvel, ix.robot_qvel), qvel[ix.robot_qvel])


def test_limits_match_the_mjcf(scene, kin) -> None:
    model, _, ix = scene
    arm_lo = kin.model.lowerPositionLimit[3:]
    arm_hi = kin.model.upperPositionLimit[3:]
    jnt = [model.joint(f"robot/{lk.name}").id for lk in ARM]
    np.testing.assert_allclose(arm_lo, model.jnt_range[jnt, 0])
    np.testing.assert_allclose(arm_hi, model.jnt_range[jnt, 1])
    act = np.arange(model.nu)[ix.robot_actuators]
    np.testing.assert_allclose(kin.model.velocityLimit, model.actuator_ctrlrange[act, 1])
    np.testing.assert_allclose(kin.model.effortLimit, model.actuator_forcerange[act, 1])


def test_bad_inputs_are_reported(kin) -> None:
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        kin.fk(np.zeros(7))
    with pytest.raises(KeyError, match="operational frames"):
        kin.fk(np.zeros(NQ), "nose")
    with pytest.raises(ValueError, match="reference"):
        kin.jacobian(np.zeros(NQ), reference="body")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gripper_opening"):
        build_model(0.5)
