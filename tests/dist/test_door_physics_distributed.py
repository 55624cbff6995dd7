"""The door-opening spec on its three hosts, with the physics on one of them (c3).

Three network namespaces (tests/dist/test_dist_netns.py's :class:`Net`) run an executer
each; ``examples.door.world_service`` owns MuJoCo on c3; the spec's own controllers
(``examples.door.distributed``: the example's control code on a remote world) run on
the hosts the spec names: visual servoing on c1, the base servo and the laser on c2,
the rest on c3. Checked: every supervisor runs on its host, visual servoing on c1
steers the robot whose physics runs on c3 (frames rendered for c1, base commands
from c2, the base moved), data flows controller to controller across the hosts, and
afterwards no process is left. Two runs:

* over mutual TLS with access control, in lock-step simulated time (the world service is
  the time master, ``dcagen.dist.lockstep``): the whole task, to an open door (>= 70
  degrees, the task's success angle, judged by the world's ground truth);
* over plaintext (``--insecure``), every process on its wall clock and the physics paced
  against it: through visual servoing and the approach (the wall-clock mode's test).

Needs root and ``ip netns`` (skipped, saying why, where not available)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests.dist.dist_helpers import HERE, did_not_end_code, processes_left
from tests.dist.test_dist_netns import WHY, Net

netns = pytest.mark.skipif(bool(WHY), reason=WHY or "ok")

DOOR = str(HERE.parents[1] / "examples" / "door" / "door_opening_runnable.dca")
C1, C2, C3 = "c1.nada.kth.se", "c2.nada.kth.se", "c3.nada.kth.se"
VS = "main.dooropensyst.visualserv"


def _node_stats(log_dir: Path, run_id: str) -> list[dict[str, object]]:
    out = []
    for f in sorted(log_dir.glob(f"{run_id}-*.log")):
        for line in f.read_text().splitlines():
            if line.startswith("dca-node-stats "):
                out.append(json.loads(line.split(" ", 1)[1]))
    return out


def _logs(tmp: Path) -> str:
    return "\n".join(f"--- {f.name}\n{f.read_text()[-1500:]}" for f in sorted(tmp.glob("logs-*/*.log")))


def test_ports_carry_velocity_commands_and_arrays_as_json() -> None:
    import numpy as np

    from examples.door.controllers import VelocityCommand
    from examples.door.distributed import decode, encode

    vc = VelocityCommand(np.arange(6.0), np.arange(9.0))
    back = decode(json.loads(json.dumps(encode(vc))))
    assert isinstance(back, VelocityCommand)
    assert back.twist.tolist() == vc.twist.tolist() and back.posture.tolist() == vc.posture.tolist()
    arr = decode(json.loads(json.dumps(encode(np.array([0.5, -1.0, 2.0])))))
    assert isinstance(arr, np.ndarray) and arr.tolist() == [0.5, -1.0, 2.0]
    assert decode(0.25) == 0.25


def test_every_spec_type_has_a_remote_controller_that_builds_without_a_world() -> None:
    from dcagen.dist.node import build_deployment, controller_table
    from dcagen.runtime import Runtime
    from examples.door import distributed

    dep = build_deployment(DOOR, None)
    table = controller_table("examples.door.distributed", dep)
    assert set(table) == {c.name for c in dep.controller_types}
    # A node builds every instance of the spec; none may open a connection to the world
    # before it runs (the world service is not even up here).
    Runtime(dep, table)
    assert distributed._world is None
    periods = {n: c.period for n, c in table.items() if c.period is not None}
    fast = {n: t for n, t in periods.items() if t < distributed.MIN_PERIOD}
    assert fast == {}


#: Physics host (the world service, the time master, the runner) serves the world's keys;
#: the others may only send their own commands and ask for frames and camera data.
WORLD_KEYS = {
    C3: 'serve = ["world/**"]\nsend = ["world/render", "world/info"]',
    C1: 'send = ["world/cmd/{host}", "world/render", "world/info"]',
    C2: 'send = ["world/cmd/{host}", "world/render", "world/info"]',
}
LOCKSTEP = '[time]\nsource = "lockstep"\ntick_ms = 20\nmember_timeout_s = 60'


def _door_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, *, lockstep: bool, until: float, timeout: float
) -> tuple[list[str], dict[str, Any], float]:
    """One run of the door spec on the three hosts (secured and lock-step, or plaintext on
    the wall clock) with the checks both share; returns (labels, world summary, wall s)."""
    from dcagen.dist.deploy import load_deploy
    from dcagen.dist.node import build_deployment
    from examples.door.distributed import DEPLOY_ENV

    # Net writes its deployment file here; the executers pass the variable on to the nodes.
    monkeypatch.setenv(DEPLOY_ENV, str(tmp_path / "deploy.toml"))
    if lockstep:
        net = Net(
            tmp_path,
            (C1, C2, C3),
            runner=C3,
            lease_ms=3000,
            secure=True,
            host_lines=WORLD_KEYS,
            extra=LOCKSTEP,
        )
    else:
        net = Net(tmp_path, (C1, C2, C3), runner=C3, lease_ms=3000)
    world: subprocess.Popen[str] | None = None
    p: subprocess.Popen[str] | None = None
    try:
        # One node process per host (the door spec has ~30 instances; 2 CPU cores).
        runner_deploy = tmp_path / "deploy-by-host.toml"
        runner_deploy.write_text(
            net.deploy.read_text().replace('placement = "instance"', 'placement = "host"')
        )
        summary = tmp_path / "world.json"
        world = subprocess.Popen(
            ["ip", "netns", "exec", net.ns[C3], sys.executable, "-m", "examples.door.world_service",
             "--deploy", str(net.deploy), "--host", C3, "--summary", str(summary),
             "--max-wall", str(timeout + 10), "--parent-pid", str(os.getpid()), *net.insecure],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=net.env,
        )  # fmt: skip
        assert world.stderr is not None
        line = world.stderr.readline()
        assert "world ready" in line, f"world service: {line}{world.stderr.read() if world.poll() else ''}"

        out = tmp_path / "door.json"
        t0 = time.monotonic()
        p = subprocess.Popen(
            ["ip", "netns", "exec", net.ns[C3], sys.executable, "-m", "dcagen.dist.run", DOOR,
             "--deploy", str(runner_deploy), "--controllers", "examples.door.distributed",
             "--until", str(until), "--json", str(out), *net.insecure],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=net.env,
        )  # fmt: skip
        stdout, stderr = p.communicate(timeout=timeout)
        wall = time.monotonic() - t0
        # The motion controller runs for ever: the run ends at the time limit.
        assert p.returncode == did_not_end_code(), stdout[-3000:] + stderr[-2000:] + _logs(tmp_path)
        res = json.loads(out.read_text())
        labels = [e["label"] for e in res["trace"]]
        assert not any(lb.startswith("fail(") for lb in labels), (labels, _logs(tmp_path))

        world.terminate()
        assert world.wait(timeout=15) == 0, world.stderr.read()
        ws: dict[str, Any] = json.loads(summary.read_text())
        assert ws["bad_messages"] == 0 and not ws["failure"], ws

        # Every supervisor (group) on the host the spec names, and only there.
        cfg = load_deploy(str(net.deploy), insecure=not lockstep)
        assert cfg.secured is lockstep and cfg.time.lockstep is lockstep
        dep = build_deployment(DOOR, None)
        stats = {h: _node_stats(tmp_path / f"logs-{h}", res["run_id"]) for h in (C1, C2, C3)}
        for h, st in stats.items():
            assert len(st) == 1, (h, st, _logs(tmp_path))
        sups_on = {h: set(st[0]["supervisors"]) for h, st in stats.items()}  # type: ignore[call-overload]
        for g in dep.groups():
            if g.path == dep.root:
                continue  # the root's supervisor runs in the runner (on runner_host, c3)
            where = cfg.host_of(g.host)
            assert g.path in sups_on[where], (g.path, where, sups_on)
            assert all(g.path not in s for h, s in sups_on.items() if h != where)
        assert sups_on[C2], "the spec puts the distance detector's supervisor on c2"

        # Controllers on c1 and c2 run, and reach the physics on c3 only through Zenoh.
        ctl_on = {h: set(st[0]["controllers"]) for h, st in stats.items()}  # type: ignore[call-overload]
        assert VS in ctl_on[C1] and "main.dooropensyst.motionctrl.xr4000" in ctl_on[C2], ctl_on
        assert ws["render_hosts"].get(C1, 0) > 5, ws  # visual servoing's camera frames, for c1
        assert ws["commands"].get(C2, {}).get("base", 0) > 20, ws  # the base servo, on c2
        assert ws["commands"].get(C3, {}).get("arm", 0) > 20, ws  # the arm servo, on c3
        assert ws["base_travel"] > 0.05, ws  # visual servoing (c1) -> redundancy (c3) -> base (c2)

        # Data from controller to controller across hosts: c1's Vel to the redundancy
        # resolution on c3, whose BaseVel goes to the base servo on c2, whose Odometry
        # comes back to c3.
        sent = {h: st[0]["data_sent"] for h, st in stats.items()}
        received = {h: st[0]["data_received"] for h, st in stats.items()}
        assert all(n > 0 for n in sent.values()), sent  # type: ignore[operator]
        assert received[C2] > 0 and received[C3] > 0, received  # type: ignore[operator]

        # No process of the run is left, on any host; the world service is gone too.
        assert processes_left(res["run_id"]) == []
        assert processes_left(str(summary)) == []
        return labels, ws, wall
    finally:
        for proc in (p, world):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        net.close()


@pytest.mark.slow
@pytest.mark.timeout(300)
@netns
def test_door_opens_across_hosts_in_lockstep_over_tls(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from examples.door.task import DoorTask

    # 22 simulated s: the door reaches 70 degrees at ~17 s (as in one process at 50 Hz).
    labels, ws, wall = _door_run(tmp_path, monkeypatch, lockstep=True, until=22.0, timeout=240.0)
    print(f"door across hosts in lock-step over TLS: {wall:.1f} s wall for {ws['sim_time']:.1f} s simulated")
    phases = [f"start({VS})", "done(main.dooropensyst.distdetect)", "done(main.dooropensyst.hit)",
              "done(main.dooropensyst.closegrip)", "done(main.dooropensyst.presshandle)",
              "start(main.dooropensyst.dooropen)", "done(main.dooropensyst.dooropen.model)"]  # fmt: skip
    assert [lb for lb in labels if lb in phases] == phases, labels
    # The door opened, by the world's ground truth (the judge, never the robot).
    success = DoorTask.from_seed(0).success_angle
    assert ws["max_door_angle"] >= success and ws["time_open"] is not None, ws
    # Simulated time ran tick by tick (20 ms) up to the time limit, however slow the hosts.
    assert ws["ticks"] >= round(22.0 / 0.02) and ws["sim_time"] >= 22.0, ws


@pytest.mark.slow
@netns
def test_door_spec_with_physics_on_one_host(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    labels, _ws, _wall = _door_run(tmp_path, monkeypatch, lockstep=False, until=10.0, timeout=75.0)
    # Visual servoing (c1) until the laser's detector (c2) ends it, then the approach (c3).
    phases = [f"start({VS})", "done(main.dooropensyst.distdetect)", "start(main.dooropensyst.approach)"]
    assert [lb for lb in labels if lb in phases] == phases, labels
