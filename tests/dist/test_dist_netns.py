"""Three hosts as Linux network namespaces (10.213.0.0/24 on veths joined by a bridge in a
fourth namespace), created and removed here; a partition cuts one host off.

Needs root and `ip netns` (CI runs as root). Where they are not available the tests are
skipped, and the skip says exactly why."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from dcagen.dist.auth import write_deploy_keys
from tests.dist.dist_helpers import (
    CHAIN,
    CONTROLLERS,
    HERE,
    SLACK_S,
    did_not_end_code,
    embedded_labels,
    make_keys,
    processes_left,
    tls_lines,
    user_env,
)
from tests.support.netns import bridge as _bridge
from tests.support.netns import ip as _ip
from tests.support.netns import unavailable

#: the checkout: the executers here allow its specs and controller modules (tests, examples)
REPO = HERE.parents[1]
HOSTS = ("hostA", "hostB", "hostC")





WHY = unavailable("dcaprobe")
pytestmark = [pytest.mark.slow, pytest.mark.skipif(bool(WHY), reason=WHY or "ok")]


class Net:
    """The namespaces ``<tag>h1..h3`` (10.213.0.1-3) and the switch ``<tag>sw``."""

    def __init__(
        self, tmp: Path, hosts: tuple[str, ...] = HOSTS, runner: str = "hostA", lease_ms: int = 1000,
        *, secure: bool = False, host_lines: dict[str, str] | None = None, extra: str = "",
    ) -> None:  # fmt: skip
        # Fault tests keep the 1 s lease they measure against; the door runs use a longer one,
        # so that a busy 2-core CI machine does not drop a live host. ``secure``: mutual TLS
        # and access control (certificates for 10.213.0.x); else plaintext with --insecure.
        # ``host_lines[h]`` go into ``h``'s [hosts] table, ``extra`` at the end of the file.
        self.hosts = hosts
        self.insecure = [] if secure else ["--insecure"]
        self.runner = runner
        self.tag = f"dca{os.getpid() % 100000}"
        self.sw = f"{self.tag}sw"
        self.ns = {h: f"{self.tag}h{i + 1}" for i, h in enumerate(hosts)}
        self.made: list[str] = []
        _bridge(
            self.tag, [self.ns[h] for h in hosts], [f"10.213.0.{i + 1}" for i in range(len(hosts))],
            self.made,
        )
        lines = [
            'system = "netns"', f'runner_host = "{runner}"', 'placement = "instance"',
            f"lease_ms = {lease_ms}",
        ]  # fmt: skip
        proto = "tls" if secure else "tcp"
        for i, h in enumerate(hosts):
            lines.append(f'[hosts."{h}"]\nlisten = ["{proto}/10.213.0.{i + 1}:7447"]')
            lines.append((host_lines or {}).get(h, ""))
        write_deploy_keys(tmp / "keys", hosts)
        lines.append('[executers]\nkeys_dir = "keys"')
        if secure:
            make_keys(tmp / "tls", hosts, {h: [f"10.213.0.{i + 1}"] for i, h in enumerate(hosts)})
            lines.append(tls_lines("tls"))
        lines.append(extra)
        self.deploy = tmp / "deploy.toml"
        self.deploy.write_text("\n".join(lines) + "\n")
        self.env = user_env(DCA_TEST_CRASH_FILE=str(tmp / "crash"))
        self.executers: dict[str, subprocess.Popen[str]] = {}
        for h in hosts:
            self.executers[h] = subprocess.Popen(
                ["ip", "netns", "exec", self.ns[h], sys.executable, "-m", "dcagen.dist.executer",
                 "--host", h, "--deploy", str(self.deploy), "--log-dir", str(tmp / f"logs-{h}"),
                 "--state-dir", str(tmp / f"state-{h}"), "--allow-specs", str(REPO),
                 "--allow-controllers", str(REPO), "--allow-controllers", str(HERE),
                 "--pass-env", "DCA_TEST_CRASH_FILE", "--pass-env", "DCA_DOOR_DEPLOY",
                 "--pass-env", "MUJOCO_GL", *self.insecure],
                stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=self.env,
            )  # fmt: skip
        for h, p in self.executers.items():
            assert p.stderr is not None
            line = p.stderr.readline()
            assert "ready" in line, f"executer {h}: {line}"

    def cut(self, host: str) -> None:
        """Partition: ``host``'s link to the switch goes down."""
        i = self.hosts.index(host)
        _ip("link", "set", f"{self.tag}b{i}", "down", ns=self.sw)

    def run(
        self, spec: str, out: Path, until: float = 20.0, controllers: str = CONTROLLERS
    ) -> subprocess.Popen[str]:
        return subprocess.Popen(
            ["ip", "netns", "exec", self.ns[self.runner], sys.executable, "-m", "dcagen.dist.run", spec,
             "--deploy", str(self.deploy), "--controllers", controllers, "--until", str(until),
             "--json", str(out), "--started-file", str(out) + ".started", *self.insecure],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=self.env,
        )  # fmt: skip

    def close(self) -> None:
        for p in self.executers.values():
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


@pytest.fixture
def net(tmp_path: Path) -> Iterator[Net]:
    n = Net(tmp_path)
    try:
        yield n
    finally:
        n.close()


def test_three_namespaces_run_the_chain(net: Net, tmp_path: Path) -> None:
    out = tmp_path / "res.json"
    p = net.run(CHAIN, out)
    _, stderr = p.communicate(timeout=90)
    assert p.returncode == 0, stderr[-2000:]
    res = json.loads(out.read_text())
    assert [e["label"] for e in res["trace"]] == embedded_labels()
    assert processes_left(res["run_id"]) == []


def test_partition_fails_everything_on_the_cut_host(net: Net, tmp_path: Path) -> None:
    out = tmp_path / "res.json"
    p = net.run(str(HERE / "fault.dca"), out)
    started = Path(str(out) + ".started")
    deadline = time.monotonic() + 60
    while not started.exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert started.exists(), "the run never started"
    time.sleep(0.3)
    t_cut = time.time()
    net.cut("hostC")
    stdout, stderr = p.communicate(timeout=90)
    assert p.returncode == 1, stdout + stderr[-2000:]
    res = json.loads(out.read_text())
    labels = [e["label"] for e in res["trace"]]
    assert labels[-3:] == ["fail(main.c)", "stop(main.a)", "fail(main)"], labels
    fail = next(e for e in res["trace"] if e["label"] == "fail(main.c)")
    delay = res["epoch"] + fail["t"] - t_cut
    # within the lease (1 s) plus what a loaded machine adds; the figure: bench_dist.py
    assert 0 <= delay < 1.0 + SLACK_S, f"fail(main.c) {delay:.3f} s after the cut (lease 1 s): {res['trace']}"
    left = processes_left(res["run_id"])
    logs = [f.read_text()[-800:] for f in tmp_path.glob(f"logs-*/{res['run_id']}-*.log")]
    assert left == [], [open(f"/proc/{p}/cmdline").read().replace("\0", " ") for p in left] + logs


DOOR = str(HERE.parents[1] / "examples" / "door" / "door_opening_runnable.dca")
DOOR_HOSTS = ("c1.nada.kth.se", "c2.nada.kth.se", "c3.nada.kth.se")


def test_the_door_spec_runs_on_its_three_hosts(tmp_path: Path) -> None:
    """The door-opening spec's supervisors and controllers on the three hosts its text names
    (stand-in controllers: the example's physics shares one in-process world)."""
    from dcagen.dist.node import build_deployment, controller_table
    from dcagen.runtime import Runtime

    stubs = str(HERE / "door_stubs.py")
    dep = build_deployment(DOOR, None)
    want = [e.label for e in Runtime(dep, controller_table(stubs, dep)).run(until=7.0).trace]
    net = Net(tmp_path, DOOR_HOSTS, runner="c3.nada.kth.se", lease_ms=3000)
    try:
        out = tmp_path / "door.json"
        p = net.run(DOOR, out, until=7.0, controllers=stubs)
        _, stderr = p.communicate(timeout=120)
        # the motion controller runs for ever: the time limit ends the run
        assert p.returncode == did_not_end_code(), stderr[-2000:]
        res = json.loads(out.read_text())
        assert [e["label"] for e in res["trace"]] == want
        hosts = {h: sum(1 for _ in tmp_path.glob(f"logs-{h}/{res['run_id']}-*.log")) for h in DOOR_HOSTS}
        assert all(n > 0 for n in hosts.values()), hosts  # every host ran some of it
        assert processes_left(res["run_id"]) == []
    finally:
        net.close()
