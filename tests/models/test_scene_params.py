"""Scene parameters: validation, deterministic sampling, and their effect on the model."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from models.mjcf_gen import MJCF_DIR, door_xml
from models.params import DOOR
from models.robot import SceneIndex
from models.scene import (
    FAMILIES,
    NOMINAL_DOOR_POSE,
    RANDOM_RANGES,
    STANDARD_RANGES,
    SceneParams,
    build_scene,
    required_pull_force,
    sample_scene,
)


def test_sample_scene_is_deterministic_per_seed() -> None:
    for seed in range(5):
        assert sample_scene(seed) == sample_scene(seed)
    assert len({sample_scene(seed) for seed in range(20)}) == 20


def test_sampled_values_lie_in_the_randomised_ranges() -> None:
    for seed in range(50):
        p = sample_scene(seed)
        assert p.jammed_latch is False
        for name, (lo, hi) in RANDOM_RANGES.items():
            assert lo <= getattr(p, name) <= hi, name
    assert sample_scene(3, jammed_latch=True).jammed_latch is True
    assert dataclasses.replace(sample_scene(3, jammed_latch=True), jammed_latch=False) == sample_scene(3)


def test_ranges_are_those_the_task_asks_for() -> None:
    assert RANDOM_RANGES["door_dx"] == RANDOM_RANGES["door_dy"] == (-0.15, 0.15)
    assert RANDOM_RANGES["door_yaw"] == pytest.approx((-math.radians(10), math.radians(10)))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("door_dx", float("nan"), "finite number"),
        ("door_yaw", 2.0, "outside the buildable range"),
        ("handle_height", 0.1, "handle_height"),
        ("hinge_friction", -1.0, "hinge_friction"),
        ("closer_stiffness", "8", "finite number"),
        ("jammed_latch", 1, "must be a bool"),
    ],
)
def test_bad_parameters_are_rejected_with_the_field_named(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        SceneParams(**{field: value})  # type: ignore[arg-type]


def test_bad_seed_is_rejected() -> None:
    with pytest.raises(ValueError, match="seed"):
        sample_scene(-1)


def test_build_scene_applies_the_parameters() -> None:
    p = SceneParams(door_dx=0.1, door_dy=-0.12, door_yaw=math.radians(7), handle_height=1.08,
                    hinge_friction=1.7, closer_stiffness=5.5)
    model = build_scene(p)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ix = SceneIndex.from_model(model)
    assert model.opt.timestep == 0.001
    hinge = model.joint("door/hinge").id
    assert model.dof_frictionloss[model.jnt_dofadr[hinge]] == pytest.approx(1.7)
    assert model.jnt_stiffness[hinge] == pytest.approx(5.5)
    frame = model.body("door/frame").id
    x0, y0, _ = NOMINAL_DOOR_POSE
    np.testing.assert_allclose(data.xpos[frame], [x0 + 0.1, y0 - 0.12, 0.0])
    yaw = math.atan2(data.xmat[frame][3], data.xmat[frame][0])
    assert yaw == pytest.approx(math.radians(7))
    for site in (ix.handle_spindle_site, ix.handle_grip_site):
        assert data.site_xpos[site][2] == pytest.approx(1.08)
    # The strike moved with the handle: the bolt is still level with it.
    assert data.xpos[model.body("door/strike").id][2] == pytest.approx(1.08)
    assert data.xpos[model.body("door/latch").id][2] == pytest.approx(1.08)


def test_jammed_latch_switches_the_follower_for_the_pin() -> None:
    normal = build_scene(SceneParams())
    jammed = build_scene(SceneParams(jammed_latch=True))
    ix = SceneIndex.from_model(normal)
    assert normal.tendon_limited[ix.latch_follower_tendon] and not normal.eq_active0[ix.latch_jam_eq]
    assert not jammed.tendon_limited[ix.latch_follower_tendon] and jammed.eq_active0[ix.latch_jam_eq]


def test_nominal_scene_has_the_published_robot() -> None:
    model = build_scene()
    assert model.body("robot/base").mass == pytest.approx(150.0)
    masses = [float(model.body(f"robot/link{i}").mass[0]) for i in range(2, 7)]
    np.testing.assert_allclose(masses, [17.4, 4.8, 0.82, 0.34, 0.09])
    assert DOOR.latch_release_angle < DOOR.handle_range[1] - 0.1  # reachable, with margin


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_family_samples_inside_its_ranges_and_both_hinge_sides(family: str) -> None:
    scenes = [sample_scene(seed, family=family) for seed in range(40)]
    for p in scenes:
        for name, (lo, hi) in FAMILIES[family].items():
            assert lo <= getattr(p, name) <= hi, name
    sides = {p.hinge_side for p in scenes}
    assert sides == ({"right"} if family == "legacy" else {"right", "left"})
    assert all((p.hinge_tilt != 0.0) == (family == "compliance") for p in scenes)
    assert SceneParams.sample(5, family=family) == sample_scene(5, family=family)


def test_the_standard_family_spans_the_issue_ranges() -> None:
    r = STANDARD_RANGES
    assert tuple(NOMINAL_DOOR_POSE[0] + x for x in r["door_dx"]) == pytest.approx((1.0, 2.5))
    assert r["handle_height"] == (0.85, 1.15)
    assert r["closer_stiffness"][1] == 2 * RANDOM_RANGES["closer_stiffness"][1]
    assert r["hinge_friction"][1] == 5.0


def test_unknown_family_and_side_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown family 'wide'"):
        sample_scene(0, family="wide")
    with pytest.raises(ValueError, match="hinge_side"):
        SceneParams(hinge_side="up")


@pytest.mark.parametrize("side", ["right", "left"])
def test_any_door_is_placed_with_its_spindle_ahead_of_the_robot(side: str) -> None:
    nominal = build_scene(SceneParams())
    other = build_scene(SceneParams(hinge_side=side, door_width=0.82, handle_backset=0.07))
    spindles = []
    for model in (nominal, other):
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        spindles.append(data.site_xpos[SceneIndex.from_model(model).handle_spindle_site].copy())
    np.testing.assert_allclose(spindles[0], spindles[1], atol=1e-9)


def test_the_required_pull_grows_with_the_closer_friction_and_angle() -> None:
    base = SceneParams()
    f = required_pull_force(base, math.radians(70.0))
    assert 15.0 < f < 30.0  # the legacy door's 15-30 N (models/README.md)
    assert required_pull_force(dataclasses.replace(base, closer_stiffness=24.0), math.radians(70.0)) > 2 * f
    assert required_pull_force(base, math.radians(80.0)) > f


def test_the_door_writer_rejects_an_unknown_side_and_keeps_the_nominal_file() -> None:
    with pytest.raises(ValueError, match="hinge_side"):
        door_xml(hinge_side="up")
    assert door_xml() == (MJCF_DIR / "door.xml").read_text(encoding="utf-8")
    assert SceneParams().nominal_geometry and not SceneParams(hinge_side="left").nominal_geometry
