"""The loop: owns the rates, steps physics, advances the runtime's simulated clock.

Physics runs at ``physics_dt`` (1 kHz); controllers run on the runtime's
:class:`~dcagen.runtime.SimClock` at their own periods, each of which must be a whole
multiple of the physics step (checked at build time: :class:`RateError` names the
controller). Each physics step the clock is run up to half a step past the current
physics time, so every ``calc()`` due at that time runs on the state of that time, and
then physics advances one step (a step with nothing due skips the run:
:meth:`~dcagen.runtime.SimClock.idle_until`). The supervisors come from the spec
through dcagen's in-process path (front end -> :func:`dcagen.build.deployment_of` -> runtime): what runs
is what ``dca-check`` verified.

The spec's task runs for ever by design (motion control runs throughout), so the loop
ends the episode when the task says so (success, time limit) or when the root ended
by itself (a failure the spec handles), and then stops the root: every controller
still running has its ``stop()`` called, in the order an abort of the root gives.
After every physics step it steps the task's fault injector (:class:`~examples.door.task.
FaultInjector`); at the end the task judges the episode (:func:`examples.door.task.judge`:
opened, ended safely, unsafe). ``compliance=False`` replaces the compliant controller by
:class:`Unyielding` (an ablation for the benchmark).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from dcagen.build import deployment_of
from dcagen.runtime import Deployment, EventKind, RunStatus, Runtime, SimClock, TraceEvent
from dcagen.runtime.controller import LifeCycle
from examples.door.controllers import (
    FAST,
    TUNING,
    CompliantCtrl,
    RedundancyResolution,
    Tuning,
    controller_table,
)
from examples.door.task import RUNNABLE_SPEC, DoorTask, Verdict, judge
from examples.door.world import Recorder, World
from models.sensors import SensorSuite
from semantics.frontend import load_file

FloatArray = npt.NDArray[np.float64]


#: Receives each third-person frame as it is rendered: (simulated time, RGB image, the
#: trace so far, the world) -- e.g. :class:`examples.door.report.EpisodeVideo`.
FrameSink = Callable[[float, npt.NDArray[np.uint8], Sequence[TraceEvent], World], None]


#: Ground-truth joint speed (m/s, rad/s) under which the robot counts as at rest at the end.
REST_SPEED = 0.05

#: The trace events that end an instance.
_ENDS = frozenset({EventKind.DONE, EventKind.FAIL})


class Unyielding(CompliantCtrl):
    """Compliance switched off (an ablation, ``DoorLoop(compliance=False)``): it runs where
    the spec starts the compliant controller and sends nothing, so the pull is the model's
    and the posture's alone."""

    def calc(self) -> None:
        return


class RateError(ValueError):
    """A controller's period is not a whole multiple of the physics step."""


class SpecError(ValueError):
    """The spec does not load (its diagnostics are in the message)."""


def load_deployment(spec: Path | str) -> Deployment:
    """The spec's deployment through dcagen's in-process path; :class:`SpecError` on errors."""
    res = load_file(str(spec))
    if not res.ok or res.model is None:
        msgs = "; ".join(d.message for d in res.errors) or "it does not load"
        raise SpecError(f"{spec}: {msgs}")
    return deployment_of(res.model, spec=str(spec))


@dataclass
class EpisodeResult:
    """What an episode did (see :mod:`examples.door.report` for the derived metrics)."""

    success: bool
    ended_by: str  #: "success", "time limit", or "root ended: <status>: <reason>"
    door_angle: float  #: final (rad)
    max_door_angle: float
    time_to_open: float | None  #: simulated s until the success angle; None if never
    sim_time: float
    wall_time: float
    cpu_time: float  #: process CPU seconds (robust to other load on the machine)
    trace: tuple[TraceEvent, ...]
    recorder: Recorder
    peak_force: float  #: N, |F| at the wrist, sampled at 500 Hz after the first 0.5 s
    peak_force_time: float
    stops_called: int  #: controllers whose stop() ran
    still_running: list[str]  #: controllers still running after the shutdown (should be empty)
    tick_times: list[float] = field(default_factory=list)  #: wall s per control tick (all calcs)
    qp_times: list[float] = field(default_factory=list)
    qp_failures: int = 0
    frames: list[npt.NDArray[np.uint8]] = field(default_factory=list)
    #: Every controller failure, in order: (simulated time, instance, reason).
    failures: list[tuple[float, str, str]] = field(default_factory=list)
    #: The robot's base and arm at rest when the episode ended (ground truth).
    at_rest: bool = False
    #: The task's judgement (:func:`examples.door.task.judge`).
    verdict: Verdict | None = None


class DoorLoop:
    """One episode of the door task under the DCA runtime."""

    def __init__(
        self,
        task: DoorTask,
        spec: Path | str = RUNNABLE_SPEC,
        *,
        physics_dt: float = 0.001,
        tuning: Tuning = TUNING,
        record_every: float = 0.02,
        frame_every: float | None = None,
        observer: Callable[[World], None] | None = None,
        sensors: SensorSuite | None = None,
        frame_size: tuple[int, int] = (200, 150),
        frame_sink: FrameSink | None = None,
        compliance: bool = True,
    ) -> None:
        self.task = task
        model = task.build()
        if abs(model.opt.timestep - physics_dt) > 1e-12:
            model.opt.timestep = physics_dt
        self.physics_dt = physics_dt
        self.world = World(model, sensors=sensors)
        self.deployment = load_deployment(spec)
        table = dict(controller_table(self.world, tuning))
        if not compliance:
            world = self.world
            table[CompliantCtrl.__name__] = lambda _inst: Unyielding(world, tuning)
        self.clock = SimClock()
        self.runtime = Runtime(self.deployment, table, clock=self.clock)
        self._check_rates()
        self.record_every = record_every
        self.frame_every = frame_every
        self.frame_size = frame_size
        self.frame_sink = frame_sink
        self.observer = observer

    def _check_rates(self) -> None:
        for path, proc in self.runtime.controllers.items():
            period = type(proc.impl).period
            if period is None:
                continue
            ratio = period / self.physics_dt
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise RateError(
                    f"{path} ({type(proc.impl).__name__}): period {period} s is not a whole multiple of "
                    f"the physics step {self.physics_dt} s; make it k * {self.physics_dt}"
                )

    def run(self) -> EpisodeResult:
        w, rt, task = self.world, self.runtime, self.task
        rec = w.recorder = Recorder()
        steps = round(task.time_limit / self.physics_dt)
        rec_stride = max(1, round(self.record_every / self.physics_dt))
        frame_stride = None if self.frame_every is None else max(1, round(self.frame_every / self.physics_dt))
        frames: list[npt.NDArray[np.uint8]] = []
        tick_times: list[float] = []
        tick_stride = max(1, round(FAST / self.physics_dt))
        faults = task.injector()
        ready = rt.init()
        if not ready.ok:
            raise RuntimeError(f"init failed: {ready.reason}")
        w.open_camera()  # set-up, as the scene's build and the spec's load: not timed
        # The clock stops right after the callback in which the root ended (its done or
        # fail event; the root's report, which ends the run, follows it in that callback),
        # as with stop=lambda: rt.ended, without a Python call before every callback.
        root, root_ended = self.deployment.root, list[TraceEvent]()
        rt.add_sink(lambda ev: root_ended.append(ev) if ev.instance == root and ev.kind in _ENDS else None)
        stop = functools.partial(bool, root_ended)
        t_wall = time.perf_counter()
        t_cpu = time.process_time()
        rt.start()
        ended_by = "time limit"
        time_to_open: float | None = None
        max_angle = 0.0
        peak, peak_time = 0.0, 0.0

        # Resolved once: this body runs every physics step (1 kHz), where each attribute
        # look-up and method call is a measurable part of the real-time factor.
        model, data, dt = w.model, w.data, self.physics_dt
        run_clock, idle_until = self.clock.run, self.clock.idle_until
        step, step_sensors = mujoco.mj_step, w.step_sensors
        perf, door_angle, true_force = time.perf_counter, w.door_angle, w.true_force
        for i in range(steps):
            t0 = perf()
            until = (i + 0.5) * dt
            # The steps between control ticks have nothing due: no run, and nothing can
            # have ended the run since the last look (the first: it may end in start()).
            ran = not idle_until(until)
            if ran:
                run_clock(until=until, stop=stop)
            if i % tick_stride == 0:  # a control tick: every 500 Hz calc ran just now
                tick_times.append(perf() - t0)
            if (ran or i == 0) and rt.ended:
                end = next((e for e in reversed(rt.recorder.events) if e.instance == root), None)
                status = end.kind.value if end is not None else RunStatus.HALTED.value
                reason = end.reason if end is not None else ""
                ended_by = f"root ended: {status}" + (f": {reason}" if reason else "")
                break
            step(model, data)
            step_sensors()
            faults.step(w)
            angle = door_angle()
            if angle > max_angle:
                max_angle = angle
            if i % rec_stride == 0:
                f = true_force()
                rec.t.append(data.time)
                rec.door_angle.append(angle)
                rec.handle_angle.append(w.handle_angle())
                rec.force.append(f)
                rec.base_vel.append(np.array(data.qvel[w.ix.base_qvel]))
                rec.arm_vel.append(np.array(data.qvel[w.ix.arm_qvel]))
                if self.observer is not None:
                    self.observer(w)
            # Sampled at the control rate, at the F/T's own instants (the physics time a
            # whole number of ticks: the step before the next tick's calcs), where the
            # device layer has just computed the true wrench for the sensor sample.
            if (i + 1) % tick_stride == 0 and data.time > 0.5:
                f_now = true_force()
                if f_now > peak:
                    peak, peak_time = f_now, float(data.time)
            if frame_stride is not None and i % frame_stride == 0:
                view = w.render_view(self.frame_size)
                if self.frame_sink is None:
                    frames.append(view)
                else:  # streamed (a video), with the trace so far for its overlay
                    self.frame_sink(float(data.time), view, rt.recorder.events, w)
            if task.succeeded(angle) and time_to_open is None:
                time_to_open = float(data.time)
                ended_by = "success"
                break
        wall = time.perf_counter() - t_wall
        cpu = time.process_time() - t_cpu
        qvel = np.concatenate((w.data.qvel[w.ix.base_qvel], w.data.qvel[w.ix.arm_qvel]))
        at_rest = float(np.max(np.abs(qvel))) < REST_SPEED
        controllers = set(rt.controllers)
        failures = [
            (e.time, e.instance, e.reason)
            for e in rt.recorder.events
            if e.kind.value == "fail" and e.instance in controllers
        ]
        before = {p for p, c in rt.controllers.items() if c.state is LifeCycle.RUNNING}
        rt.shutdown()
        after = [p for p, c in rt.controllers.items() if c.state is LifeCycle.RUNNING]
        stopped = [p for p in before if rt.controllers[p].state is LifeCycle.STOPPED]
        rr = [c.impl for c in rt.controllers.values() if isinstance(c.impl, RedundancyResolution)]
        qp_times = rr[0].qp.stats.solve_times if rr and hasattr(rr[0], "qp") else []
        qp_fail = rr[0].qp.stats.failures if rr and hasattr(rr[0], "qp") else 0
        w.close()
        return EpisodeResult(
            success=time_to_open is not None,
            ended_by=ended_by,
            door_angle=w.door_angle(),
            max_door_angle=max_angle,
            time_to_open=time_to_open,
            sim_time=float(w.data.time),
            wall_time=wall,
            cpu_time=cpu,
            trace=tuple(rt.recorder.events),
            recorder=rec,
            peak_force=peak,
            peak_force_time=peak_time,
            stops_called=len(stopped),
            still_running=after,
            tick_times=tick_times,
            qp_times=list(qp_times),
            qp_failures=qp_fail,
            frames=frames,
            failures=failures,
            at_rest=at_rest,
            verdict=judge(
                task,
                opened=time_to_open is not None,
                peak_force=peak,
                root_failed=ended_by.startswith("root ended: fail"),
                at_rest=at_rest,
                first_failure=(failures[0][1], failures[0][2]) if failures else None,
            ),
        )
