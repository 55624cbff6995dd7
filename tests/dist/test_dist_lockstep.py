"""Lock-step simulated time (dcagen/dist/lockstep.py) over one secured loopback router.

A time master and members on hostA's router (mutual TLS, ACL): time stands still until a
member releases it, a tick is stepped only when every member has acknowledged the last,
every member's periodic callbacks run at their own simulated periods, a stuck member is a
failure that names it (on the master and on every member), and a member with no master
says so. The ``[time]`` table is checked too."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from dcagen.dist.deploy import DeployConfig, DeployError, load_deploy
from dcagen.dist.lockstep import LockstepClock, TimeConfig, TimeError, TimeMaster, make_clock
from tests.dist.dist_helpers import SLACK_S, loopback_deploy

TICK = 0.02


@pytest.fixture
def hub(tmp_path: Path) -> Iterator[tuple[DeployConfig, list[zenoh.Session]]]:
    cfg = load_deploy(loopback_deploy(tmp_path, hosts=("hostA",), extra='[time]\nsource = "lockstep"'))
    router = cfg.open_router("hostA")
    sessions: list[zenoh.Session] = []
    try:
        yield cfg, sessions
    finally:
        for s in sessions:
            s.close()
        router.close()


def _session(cfg: DeployConfig, sessions: list[zenoh.Session]) -> zenoh.Session:
    s = zenoh.open(cfg.client_config("hostA"))
    sessions.append(s)
    return s


class Sim(threading.Thread):
    """The master's loop, as the world service runs it (one tick of ``TICK`` s per step)."""

    def __init__(self, master: TimeMaster) -> None:
        super().__init__(daemon=True)
        self.master = master
        self.stop = threading.Event()
        self.n = 0

    def run(self) -> None:
        self.master.publish(0, 0.0)
        while not self.stop.is_set() and self.master.failure is None:
            if self.master.wait(0.05):
                self.n += 1
                self.master.publish(self.n, round(self.n * TICK, 9))


def _periodic(clock: LockstepClock, period: float, log: list[float], work: float = 0.0) -> None:
    def tick() -> None:
        log.append(clock.now())
        if work:
            time.sleep(work)  # a slow member: the master must wait for it
        clock.call_later(period, tick)

    clock.call_later(period, tick)


def test_time_config_and_its_errors(tmp_path: Path) -> None:
    cfg = load_deploy(loopback_deploy(tmp_path, extra='[time]\nsource = "lockstep"\ntick_ms = 10'))
    assert cfg.time == TimeConfig("lockstep", 0.01, 30.0) and cfg.time.lockstep
    assert not load_deploy(loopback_deploy(tmp_path / "b")).time.lockstep
    for bad, says in [
        ('source = "sim"', "source"),
        ("tick_ms = 0", "tick_ms"),
        ("member_timeout_s = -1", "member"),
    ]:
        with pytest.raises(DeployError, match=says):
            load_deploy(loopback_deploy(tmp_path / bad[:4], extra=f"[time]\n{bad}"))


def test_time_waits_for_every_member_and_each_runs_at_its_period(
    hub: tuple[DeployConfig, list[zenoh.Session]],
) -> None:
    cfg, sessions = hub
    master = TimeMaster(_session(cfg, sessions), cfg.system)
    sim = Sim(master)
    sim.start()
    fast = LockstepClock(_session(cfg, sessions), cfg.system, "hostA/r1/fast")
    slow = LockstepClock(_session(cfg, sessions), cfg.system, "hostA/r1/slow")
    fast.connect(5.0)
    slow.connect(5.0)
    fast_log: list[float] = []
    slow_log: list[float] = []
    _periodic(fast, 0.01, fast_log)  # twice per tick
    _periodic(slow, 0.1, slow_log, work=0.02)  # every fifth tick, and slow to compute
    threads = [threading.Thread(target=c.run, kwargs={"until": 1.0}, daemon=True) for c in (fast, slow)]
    for t in threads:
        t.start()
    time.sleep(0.5)
    assert sim.n == 0, "time ran before any member released it"
    fast.release()
    for t in threads:
        t.join(timeout=60)
    sim.stop.set()
    sim.join(5)
    assert not any(t.is_alive() for t in threads)
    # Every member saw every one of its periods in simulated time, whatever the wall clock did.
    assert fast_log == pytest.approx([0.01 * k for k in range(1, len(fast_log) + 1)])
    assert slow_log == pytest.approx([0.1 * k for k in range(1, len(slow_log) + 1)])
    assert len(fast_log) >= 99 and len(slow_log) >= 9, (len(fast_log), len(slow_log))
    # Time reached 1 s (50 ticks) with the slow member's work in each of its periods.
    assert master.failure is None and sim.n >= 50
    for c in (fast, slow):
        assert c.failure is None
        c.close()
    master.close()


def test_a_stuck_member_is_a_failure_that_names_it(hub: tuple[DeployConfig, list[zenoh.Session]]) -> None:
    cfg, sessions = hub
    master = TimeMaster(_session(cfg, sessions), cfg.system, member_timeout=1.0)
    sim = Sim(master)
    sim.start()
    ok = LockstepClock(_session(cfg, sessions), cfg.system, "hostA/r1/ok")
    stuck = LockstepClock(_session(cfg, sessions), cfg.system, "hostA/r1/stuck")
    ok.connect(5.0)
    stuck.connect(5.0)
    release = threading.Event()
    stuck.call_later(0.1, lambda: release.wait(30))  # a calc that never returns (in time)
    runner = threading.Thread(target=ok.run, kwargs={"until": 100.0}, daemon=True)
    worker = threading.Thread(target=stuck.run, kwargs={"until": 100.0}, daemon=True)
    ok.release()
    runner.start()
    worker.start()
    sim.join(timeout=20 + SLACK_S)
    assert master.failure is not None and "hostA/r1/stuck" in master.failure, master.failure
    assert "hostA/r1/ok" not in master.failure
    runner.join(timeout=5 + SLACK_S)
    assert not runner.is_alive(), "the healthy member must stop when time stops"
    assert ok.failure is not None and "hostA/r1/stuck" in ok.failure
    assert ok.now() == pytest.approx(0.1, abs=TICK)  # time stood still at the stuck tick
    release.set()
    worker.join(timeout=5 + SLACK_S)
    for c in (ok, stuck):
        c.close()
    master.close()


def test_no_master_is_a_clear_error(hub: tuple[DeployConfig, list[zenoh.Session]]) -> None:
    cfg, sessions = hub
    with pytest.raises(TimeError, match="time master"):
        make_clock(cfg.time, _session(cfg, sessions), cfg.system, "hostA/r1/n", connect_timeout=0.5)
