"""The door task's physics as a service on one host: ``python -m examples.door.world_service``.

One process owns the MuJoCo :class:`~examples.door.world.World` and steps it in
simulated time. With ``[time] source = "lockstep"`` in the deployment file it is the run's
time master (:mod:`dcagen.dist.lockstep`): it steps one tick (``tick_ms``) only when every
node and the runner have done that tick's work and acknowledged it, so controllers on any
host see the simulation at their own periods, however slow the machines are. Without it,
physics is paced against the wall clock (``rate`` simulated seconds per wall second) and
the controllers run on the wall clock. Controllers on any host reach it only through
Zenoh, under the system's key space ``W = dca/<system>/world`` (the service outlives
single runs, so it is not under a run id):

==================  ==========  ==========================================================
key                 kind        what
==================  ==========  ==========================================================
``W/state``         put         every ``publish_every`` simulated s (lock-step: every tick,
                                before it): ``{"t", "arm", "base", "wrench", "laser",
                                "finger"}`` (sensor readings, JSON)
``W/cmd/H``         subscriber  ``{"base"|"arm"|"gripper": value}``: actuator commands from
                                host ``H`` (the access control lets only ``H`` put there)
``W/render``        queryable   payload: camera name; reply: the RGB image's raw bytes
``W/info``          queryable   reply: ``{"render_size", "camera_matrix": {camera: 3x3}}``
==================  ==========  ==========================================================

It records what reached it (commands and renders per sending host, the base's travel)
and writes that as JSON to ``--summary`` when it ends (SIGTERM, or ``--max-wall``). It
prints ``world ready`` on stderr once it serves; it exits with 5 when lock-step time
stopped (a member did not acknowledge a tick in time: the message names it). With
``--parent-pid`` the kernel kills it when that process dies (no orphans).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import zenoh

from dcagen.dist.deploy import DeployError, load_deploy
from dcagen.dist.lockstep import TimeMaster
from dcagen.dist.node import open_checked
from examples.door.task import DoorTask
from examples.door.world import World

CAMERAS = ("wrist_cam", "base_cam")


def world_prefix(system: str) -> str:
    """The key prefix of the world service of deployment ``system``."""
    return f"dca/{system}/world"


@dataclass
class ServiceStats:
    """What reached the service (written as the summary)."""

    commands: dict[str, dict[str, int]] = field(default_factory=dict)  #: host -> kind -> count
    renders: dict[str, int] = field(default_factory=dict)  #: camera name of the asker -> count
    render_hosts: dict[str, int] = field(default_factory=dict)
    bad_messages: int = 0
    states_published: int = 0

    def count(self, host: str, kind: str) -> None:
        per = self.commands.setdefault(host, {})
        per[kind] = per.get(kind, 0) + 1


class WorldService:
    """Owns the world; all of its methods except :meth:`run` are Zenoh callbacks."""

    def __init__(
        self, session: zenoh.Session, system: str, task: DoorTask, *, rate: float = 1.0,
        publish_every: float = 0.01,
    ) -> None:  # fmt: skip
        if rate <= 0:
            raise ValueError(f"rate must be > 0 (simulated s per wall s), got {rate}")
        model = task.build()
        model.opt.timestep = 0.001
        self.world = World(model)
        self.session = session
        self.prefix = world_prefix(system)
        self.rate = rate
        self.publish_every = publish_every
        self.stats = ServiceStats()
        self.lock = threading.Lock()  # MuJoCo data: stepped here, commanded and rendered in callbacks
        self.stopping = threading.Event()
        self.start_pose = self.world.base_pose()
        self.max_travel = 0.0
        self._renders: queue.Queue[tuple[zenoh.Query, str, str]] = queue.Queue()
        self.max_angle = 0.0
        self.success_angle = task.success_angle
        self.time_open: float | None = None  #: simulated s when the door first reached success_angle
        self.ticks = 0
        self.failure = ""
        self.master: TimeMaster | None = None
        self._decls: list[zenoh.Subscriber[None] | zenoh.Queryable[None]] = [
            session.declare_subscriber(f"{self.prefix}/cmd/*", self._on_cmd),
            session.declare_queryable(f"{self.prefix}/render", self._on_render),
            session.declare_queryable(f"{self.prefix}/info", self._on_info),
        ]
        self._pub = session.declare_publisher(f"{self.prefix}/state")

    # ------------------------------------------------------------ callbacks
    def _on_cmd(self, sample: zenoh.Sample) -> None:
        try:
            msg = json.loads(sample.payload.to_bytes())
            host = str(sample.key_expr).rsplit("/", 1)[-1]
            w = self.world
            with self.lock:
                if "base" in msg:
                    w.command_base(np.asarray(msg["base"], dtype=float).reshape(3))
                    self.stats.count(host, "base")
                elif "arm" in msg:
                    w.command_arm(np.asarray(msg["arm"], dtype=float).reshape(6))
                    self.stats.count(host, "arm")
                elif "gripper" in msg:
                    w.command_gripper(float(msg["gripper"]))
                    self.stats.count(host, "gripper")
                else:
                    self.stats.bad_messages += 1
        except (ValueError, TypeError, AttributeError):
            self.stats.bad_messages += 1

    def _on_render(self, query: zenoh.Query) -> None:
        asked = query.payload.to_bytes().decode() if query.payload is not None else ""
        camera, _, host = asked.partition("@")
        if camera not in CAMERAS:
            query.reply_err(f"no camera {camera!r}; cameras: {', '.join(CAMERAS)}".encode())
            return
        # OpenGL contexts belong to one thread: the physics loop renders (see _serve_renders).
        self._renders.put((query, camera, host))
        if self.master is not None:
            self.master.wake()

    def _serve_renders(self) -> None:
        while True:
            try:
                query, camera, host = self._renders.get_nowait()
            except queue.Empty:
                return
            img = self.world.render(camera)
            self.stats.renders[camera] = self.stats.renders.get(camera, 0) + 1
            self.stats.render_hosts[host] = self.stats.render_hosts.get(host, 0) + 1
            query.reply(query.key_expr, np.ascontiguousarray(img).tobytes())
            query.drop()  # the reply is final: the asker's get() ends now

    def _on_info(self, query: zenoh.Query) -> None:
        w = self.world
        info = {
            "render_size": list(w.render_size),
            "camera_matrix": {c: w.camera_matrix(c).tolist() for c in CAMERAS},
        }
        query.reply(query.key_expr, json.dumps(info).encode())

    # ------------------------------------------------------------ the physics loop
    def state(self) -> dict[str, object]:
        w = self.world
        return {
            "t": float(w.data.time),
            "arm": w.arm_joints().tolist(),
            "base": w.base_pose().tolist(),
            "wrench": w.wrench().tolist(),
            "laser": np.asarray(w.laser()).tolist(),
            "finger": w.finger_opening(),
        }

    def _step(self, steps: int) -> None:
        w = self.world
        for _ in range(steps):
            mujoco.mj_step(w.model, w.data)
            w.step_sensors()
        moved = float(np.linalg.norm(w.base_pose()[:2] - self.start_pose[:2]))
        self.max_travel = max(self.max_travel, moved)
        self.max_angle = max(self.max_angle, w.door_angle())
        if self.time_open is None and self.max_angle >= self.success_angle:
            self.time_open = float(w.data.time)

    def run(self, max_wall: float | None = None) -> None:
        """Step physics so that simulated time follows ``rate`` x wall time, publishing the
        sensor state every ``publish_every`` simulated s, until :attr:`stopping` is set."""
        w = self.world
        t0 = time.monotonic()
        next_pub = 0.0
        while not self.stopping.is_set():
            wall = time.monotonic() - t0
            if max_wall is not None and wall > max_wall:
                break
            target = wall * self.rate
            with self.lock:
                steps = 0
                while w.data.time + steps * w.model.opt.timestep < target:
                    steps += 1
                self._step(steps)
                self._serve_renders()
                if w.data.time >= next_pub:
                    payload = json.dumps(self.state()).encode()
                    next_pub = w.data.time + self.publish_every
                else:
                    payload = b""
            if payload:
                self._pub.put(payload)
                self.stats.states_published += 1
            time.sleep(0.002)

    def run_lockstep(self, master: TimeMaster, tick_s: float, max_wall: float | None = None) -> None:
        """Be the run's time master (see :mod:`dcagen.dist.lockstep`): publish the state and
        tick ``n``; once every member has acknowledged it, step ``tick_s`` of physics and
        publish tick ``n + 1``. Render requests are served while the members work. While no
        run follows time, the state is repeated (every 50 ms) so that controllers connect."""
        self.master = master
        w = self.world
        steps = max(1, round(tick_s / float(w.model.opt.timestep)))
        t0 = time.monotonic()
        last_state = 0.0
        n = 0
        self._publish_state()
        master.publish(n, float(w.data.time))
        while not self.stopping.is_set():
            if max_wall is not None and time.monotonic() - t0 > max_wall:
                break
            stepped = master.wait(0.05)
            with self.lock:
                self._serve_renders()
                if stepped:
                    self._step(steps)
            if master.failure is not None:
                self.failure = master.failure
                break
            if stepped:
                n += 1
                self.ticks += 1
                self._publish_state()
                master.publish(n, float(w.data.time))
                last_state = time.monotonic()
            elif time.monotonic() - last_state > 0.05:
                self._publish_state()
                last_state = time.monotonic()

    def _publish_state(self) -> None:
        with self.lock:
            payload = json.dumps(self.state()).encode()
        self._pub.put(payload)
        self.stats.states_published += 1

    def summary(self) -> dict[str, object]:
        w = self.world
        return {
            "sim_time": float(w.data.time),
            "base_travel": self.max_travel,
            "door_angle": w.door_angle(),
            "max_door_angle": self.max_angle,
            "time_open": self.time_open,
            "ticks": self.ticks,
            "failure": self.failure,
            "commands": self.stats.commands,
            "renders": self.stats.renders,
            "render_hosts": self.stats.render_hosts,
            "bad_messages": self.stats.bad_messages,
            "states_published": self.stats.states_published,
        }

    def close(self) -> None:
        for d in self._decls:
            d.undeclare()
        self._pub.undeclare()
        self.world.close()


def _die_with(parent_pid: int) -> None:
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if parent_pid and os.getppid() != parent_pid:
        os._exit(3)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m examples.door.world_service")
    p.add_argument("--deploy", required=True, help="the deployment file (its system and this host's router)")
    p.add_argument("--host", required=True, help="this host's name in the deployment file")
    p.add_argument("--seed", type=int, default=0, help="the door scene's seed (DoorTask.from_seed)")
    p.add_argument("--rate", type=float, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--max-wall", type=float, default=None, help="end after this many wall seconds")
    p.add_argument("--summary", default=None, help="write what reached the service here (JSON)")
    p.add_argument("--parent-pid", type=int, default=0, help="die when this process dies")
    p.add_argument("--insecure", action="store_true", help="the deployment has no TLS (plaintext links)")
    args = p.parse_args(argv)
    if args.parent_pid:
        _die_with(args.parent_pid)
    try:
        cfg = load_deploy(args.deploy, insecure=args.insecure)
        if args.host not in cfg.hosts:
            raise DeployError(f"{args.deploy}: no host {args.host!r} (hosts: {', '.join(cfg.hosts)})")
        master_host = cfg.time_master or cfg.runner_host
        if cfg.time.lockstep and args.host != master_host:
            raise DeployError(
                f"{args.deploy}: lock-step time is ticked by {master_host!r} ([time] master, default "
                f"runner_host): run the world service there, not on {args.host!r}"
            )
        session = open_checked(cfg.client_config(args.host), f"world service on {args.host}")
    except (DeployError, ConnectionError) as e:
        sys.stderr.write(f"world service: {e}\n")
        return 2
    try:
        svc = WorldService(session, cfg.system, DoorTask.from_seed(args.seed), rate=args.rate)
    except ValueError as e:
        sys.stderr.write(f"world service: {e}\n")
        session.close()
        return 2
    signal.signal(signal.SIGTERM, lambda *_: svc.stopping.set())
    signal.signal(signal.SIGINT, lambda *_: svc.stopping.set())
    sys.stderr.write(f"world ready on {args.host} at {svc.prefix}\n")
    sys.stderr.flush()
    timing = cfg.time
    master = None
    if timing.lockstep:
        master = TimeMaster(session, cfg.system, member_timeout=timing.member_timeout_s)
    try:
        if master is not None:
            svc.run_lockstep(master, cfg.time.tick_s, args.max_wall)
        else:
            svc.run(args.max_wall)
    finally:
        if args.summary:
            with open(args.summary, "w") as fh:
                json.dump(svc.summary(), fh)
        if master is not None:
            master.close()
        svc.close()
        session.close()
    if svc.failure:
        sys.stderr.write(f"world service: {svc.failure}\n")
        return 5
    return 0


if __name__ == "__main__":
    rc = main()
    sys.stderr.flush()
    os._exit(rc)  # do not wait for Zenoh's threads at interpreter exit
