"""The CasADi kinematics agree with Pinocchio's (FK and LOCAL_WORLD_ALIGNED Jacobian, 1e-9)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from examples.door.control.kinematics import casadi_kinematics, symbolic_chain
from models.kinematics import Kinematics


@pytest.mark.parametrize("frame", ["tcp", "wrist_ft", "wrist_cam", "base_cam", "flange"])
def test_fk_and_jacobian_match_pinocchio_on_random_configurations(frame: str) -> None:
    kin = Kinematics()
    ck = casadi_kinematics(frame)
    rng = np.random.default_rng(7)
    lo, hi = kin.model.lowerPositionLimit.copy(), kin.model.upperPositionLimit.copy()
    lo[:3], hi[:3] = -3.0, 3.0
    for _ in range(50):
        q = rng.uniform(lo, hi)
        ref = kin.fk(q, frame)
        np.testing.assert_allclose(ck.position(q), ref.translation, atol=1e-9)
        np.testing.assert_allclose(ck.rotation(q), ref.rotation, atol=1e-9)
        np.testing.assert_allclose(ck.jacobian(q), kin.jacobian(q, frame), atol=1e-9)


def test_unknown_frame_is_a_clear_error() -> None:
    import casadi as ca

    with pytest.raises(ValueError, match="no frame 'nose'"):
        symbolic_chain(Kinematics().model, "nose", ca.SX.sym("q", 9))


def test_unsupported_joint_type_is_named() -> None:
    import casadi as ca

    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.addFrame(pin.Frame("f", 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(ValueError, match="ball"):
        symbolic_chain(model, "f", ca.SX.sym("q", 3))
