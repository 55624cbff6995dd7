"""Unit behaviour of the door controllers and control laws (no full episode)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import pytest

from dcagen.build import deployment_of
from dcagen.runtime import Controller, Input, InstanceDecl, Output, Runtime, SimClock
from examples.door.base import FloatArray
from examples.door.control.compliant import Admittance, AdmittanceParams
from examples.door.control.door_model import DoorBelief, DoorModel
from examples.door.controllers import (
    TUNING,
    AddVelocity,
    DistanceThreshold,
    ForceLimit,
    ForceThreshold,
    GripperControl,
    Tuning,
    VelocityCommand,
    door_plane_from_laser,
)
from examples.door.loop import DoorLoop, RateError, SpecError, load_deployment
from examples.door.task import RUNNABLE_SPEC, SAFE_SPEC, DoorTask
from models.params import LASER
from semantics.frontend import load_text


# ---------------------------------------------------------------- a tiny harness
class Script(Controller):
    """Writes ``values[k]`` on ``Out`` at its k-th calc (then the last one forever)."""

    Out = Output()
    period = 0.002
    values: ClassVar[list[Any]] = []

    def run(self) -> None:
        self.k = 0

    def calc(self) -> None:
        self.Out.write(self.values[min(self.k, len(self.values) - 1)])
        self.k += 1


class Sink(Controller):
    In = Input()
    period = 0.002
    seen: ClassVar[list[Any]] = []

    def calc(self) -> None:
        v = self.In.read()
        if v is not None:
            Sink.seen.append(v)


def _run(text: str, table: dict[str, Callable[[InstanceDecl], Controller]], until: float) -> Runtime:
    res = load_text(text)
    assert res.ok and res.model is not None, [d.message for d in res.diagnostics]
    rt = Runtime(deployment_of(res.model), table, clock=SimClock())
    rt.run(until=until)
    return rt


def _detector_spec(kind: str, inport: str = "In") -> str:
    return f"""
controller Script(host) {{ outputs Out; runs forever; }}
controller {kind}(host) {{ inputs {inport}; may terminate; may fail; }}
process main() {{
    instantiated_processes {{ src instof Script("h"); det instof {kind}("h"); }}
    internal_connections(src, lbl1) {{ src, Out -> det, {inport}; }}
    internal_event_actions {{ src[lbl1] # det }}
}}
"""


def _world_free(cls: type[Any]) -> Callable[[InstanceDecl], Controller]:
    return lambda _i: cls(None, Tuning())


def test_force_threshold_ignores_a_short_spike_and_trips_on_sustained_contact() -> None:
    spike = [np.r_[0.0, 0.0, 25.0, 0, 0, 0]] * 3 + [np.zeros(6)] * 40
    Script.values = spike
    rt = _run(
        _detector_spec("ForceThreshold"),
        {"Script": Script, "ForceThreshold": _world_free(ForceThreshold)},
        0.2,
    )
    assert not any(e.label == "done(main.det)" for e in rt.recorder.events)
    Script.values = [np.zeros(6)] * 10 + [np.r_[8.0, 0.0, 0.0, 0, 0, 0]] * 40
    rt = _run(
        _detector_spec("ForceThreshold"),
        {"Script": Script, "ForceThreshold": _world_free(ForceThreshold)},
        0.2,
    )
    done = [e for e in rt.recorder.events if e.label == "done(main.det)"]
    assert done and 0.02 < done[0].time < 0.06


def test_force_limit_fails_with_the_force_in_the_reason() -> None:
    Script.values = [np.r_[0.0, TUNING.force_limit - 2.0, 0.0, 0, 0, 0]]
    rt = _run(_detector_spec("ForceLimit"), {"Script": Script, "ForceLimit": _world_free(ForceLimit)}, 0.1)
    assert not any(e.label == "fail(main.det)" for e in rt.recorder.events)
    Script.values = [np.r_[0.0, TUNING.force_limit + 5.0, 0.0, 0, 0, 0]]
    rt = _run(_detector_spec("ForceLimit"), {"Script": Script, "ForceLimit": _world_free(ForceLimit)}, 0.1)
    fails = [e for e in rt.recorder.events if e.label == "fail(main.det)"]
    assert fails and f"over the {TUNING.force_limit:.0f} N limit" in fails[0].reason


def test_distance_threshold_uses_the_central_beams_and_skips_misses() -> None:
    far = np.array([0.3, 2.0, -1.0, 2.0, 0.3])  # outer beams close (a door post), centre far / no hit
    near = np.array([2.0, 0.6, 0.52, -1.0, 2.0])
    Script.values = [far] * 10 + [near]
    rt = _run(
        _detector_spec("DistanceThreshold"),
        {"Script": Script, "DistanceThreshold": _world_free(DistanceThreshold)},
        0.2,
    )
    done = [e for e in rt.recorder.events if e.label == "done(main.det)"]
    assert done and done[0].value == "0.52" and done[0].time > 0.02


def test_add_velocity_sums_the_fed_inputs_only() -> None:
    text = """
controller Script(host) { outputs Out; runs forever; }
controller AddVelocity(host) { inputs In1, In2, In3; outputs Out; runs forever; }
controller Sink(host) { inputs In; runs forever; }
process main() {
    instantiated_processes { a instof Script("h"); add instof AddVelocity("h"); s instof Sink("h"); }
    internal_connections(a, lbl1) { a, Out -> add, In1; a, Out -> add, In3; }
    internal_connections(add, lbl1) { add, Out -> s, In; }
    internal_event_actions { a[lbl1], add[lbl1], s }
}
"""
    Script.values = [VelocityCommand(np.arange(6.0), np.ones(9))]
    Sink.seen = []
    _run(text, {"Script": Script, "AddVelocity": _world_free(AddVelocity), "Sink": Sink}, 0.05)
    last = Sink.seen[-1]
    np.testing.assert_allclose(last.twist, 2 * np.arange(6.0))
    np.testing.assert_allclose(last.posture, 2 * np.ones(9))


def test_gripper_control_rejects_an_unknown_mode() -> None:
    text = """
controller GripperControl(host, mode) { terminates; may fail; }
process main() {
    instantiated_processes { g instof GripperControl("h", "sideways"); }
    internal_event_actions { g }
}
"""
    rt = _run(text, {"GripperControl": _world_free(GripperControl)}, 0.05)
    fails = [e for e in rt.recorder.events if e.label == "fail(main.g)"]
    assert fails and "sideways" in fails[0].reason


# ---------------------------------------------------------------- control laws
def test_admittance_yields_force_over_damping_beyond_the_deadband() -> None:
    p = AdmittanceParams()
    adm = Admittance(p)
    w = np.array([22.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(500):
        v = adm.step(w, 0.002)
    assert v[0] == pytest.approx((22.0 - p.deadband[0]) / p.damping[0], rel=1e-6)
    adm.reset()
    assert np.allclose(adm.step(np.array([1.0, -1.5, 0.5, 1.0, 2.0, -2.0]), 0.002), 0.0)


def _belief(side: float) -> DoorBelief:
    """A door face at x = 1.5 (normal +x), the lever's spindle ray hitting y = 0.08,
    the hinge on the robot's right (side +1) or left (-1)."""
    return DoorBelief(
        face_point=np.array([1.5, 0.0, 1.0]),
        normal=np.array([1.0, 0.0, 0.0]),
        spindle_ray=(np.array([1.2, 0.08, 1.0]), np.array([1.0, 0.0, 0.0])),
        hinge_dir=np.array([0.0, -side, 0.0]),
    )


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["right", "left"])
def test_door_model_pulls_tangentially_towards_the_robot(side: float) -> None:
    p = np.array([1.44, 0.08 - side * 0.06, 1.0])
    m = DoorModel.from_grasp(p, _belief(side), 0.83)
    np.testing.assert_allclose(m.hinge, [1.5, 0.08 - side * 0.83], atol=1e-12)
    tw = m.pull_twist(p, 0.3)
    assert tw[0] < -0.1  # toward the robot
    assert abs(np.dot(tw[:2], p[:2] - m.hinge)) < 1e-9  # tangential on the estimated circle
    assert m.angle(p) == pytest.approx(0.0)


def swing(
    m: DoorModel, hinge: FloatArray, rel0: FloatArray, side: float, angles: FloatArray,
    noise: float, rng: np.random.Generator,
) -> FloatArray:
    """Feed ``m`` the grasp point turned about ``hinge`` (``rel0`` from it at 0 rad) through
    ``angles`` on the ``side``'s sense, with ``noise`` m of Gaussian noise; the last point."""
    xy = hinge + rel0
    for a in angles:
        c, s = np.cos(side * a), np.sin(side * a)
        xy = hinge + np.array([c * rel0[0] - s * rel0[1], s * rel0[0] + c * rel0[1]])
        m.observe(np.r_[xy + noise * rng.standard_normal(2), 1.0])
    return xy


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["right", "left"])
@pytest.mark.parametrize("true_distance", [0.72, 0.83, 0.94])
def test_the_arc_corrects_the_hinge_distance_prior(side: float, true_distance: float) -> None:
    """The model starts from a typical door's spindle-to-hinge distance and measures the
    real one from the arc the grasp point draws (with 1 mm of noise)."""
    p0 = np.array([1.44, 0.08 - side * 0.06, 1.0])
    m = DoorModel.from_grasp(p0, _belief(side), 0.83)
    hinge = np.array([1.5, 0.08 - side * true_distance])
    rel0 = p0[:2] - hinge
    xy = swing(m, hinge, rel0, side, np.linspace(0.0, 0.6, 60), 0.001, np.random.default_rng(1))
    assert np.linalg.norm(m.hinge - hinge) < 0.02
    assert m.angle(np.r_[xy, 1.0]) == pytest.approx(0.6, abs=0.02)


def test_door_plane_from_a_synthetic_laser_fan() -> None:
    yaw_door = np.deg2rad(8.0)
    n = np.array([np.cos(yaw_door), np.sin(yaw_door)])
    d0 = 0.9  # laser origin to the plane, along n
    ranges = np.array([d0 / np.dot(n, [np.cos(a), np.sin(a)]) for a in LASER.angles])
    plane = door_plane_from_laser(ranges, np.zeros(3))
    assert plane is not None
    centre, normal = plane
    np.testing.assert_allclose(normal, n, atol=1e-9)
    assert float(np.dot(centre - [0.315, 0.0], n)) == pytest.approx(d0)
    assert door_plane_from_laser(np.array([-1.0, -1.0, 1.0, -1.0, -1.0]), np.zeros(3)) is None


# ---------------------------------------------------------------- the loop's checks
def test_the_loop_rejects_a_control_period_that_is_not_a_multiple_of_the_physics_step() -> None:
    with pytest.raises(RateError, match="whole multiple"):
        DoorLoop(DoorTask(), physics_dt=0.0015)


def test_a_spec_with_errors_is_a_clear_error(tmp_path: Any) -> None:
    bad = tmp_path / "bad.dca"
    bad.write_text("process main() { internal_event_actions { nosuch } }\n")
    with pytest.raises(SpecError, match=r"bad\.dca"):
        load_deployment(bad)


def test_both_specs_load_and_every_controller_type_has_a_class() -> None:
    from examples.door.controllers import ALL_TYPES

    names = {c.__name__ for c in ALL_TYPES}
    for spec in (RUNNABLE_SPEC, SAFE_SPEC):
        dep = load_deployment(spec)
        assert {c.name for c in dep.controller_types} <= names


def test_a_short_episode_starts_the_tree_and_stops_every_controller_at_the_end() -> None:
    loop = DoorLoop(DoorTask(time_limit=0.3))
    res = loop.run()
    assert res.ended_by == "time limit" and not res.success
    assert res.still_running == []
    started = {e.instance for e in res.trace if e.kind.value == "start"}
    ended = {e.instance for e in res.trace if e.kind.value in ("stop", "done", "fail")}
    assert started == ended
    assert "main.dooropensyst.visualserv" in started
    assert res.trace[-1].label == "stop(main)"
