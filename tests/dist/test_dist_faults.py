"""Faults: an executer that stops or dies, a node whose stop() hangs, processes that
controllers start, a lost runner host. After each, the process table is checked: nothing
of the run is left, and nothing became an orphan of init."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.dist.dist_helpers import (
    HERE,
    SLACK_S,
    loopback_deploy,
    processes_left,
    processes_with_arg,
    user_env,
)
from tests.dist.test_dist_executer import Cluster

FAULTS = str(HERE / "faults.dca")
CONTROLLERS = str(HERE / "fault_controllers.py")

FAKE_NODE = """
import os, signal, subprocess, sys, time
marker, mode, note = sys.argv[1:4]
for own in (False, True):
    subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)", marker], start_new_session=own)
def term(*_):
    with open(note, "a") as fh:
        fh.write("term\\n")
    while mode == "hang":
        time.sleep(1)
    sys.exit(0)
signal.signal(signal.SIGTERM, term)
with open(note, "a") as fh:
    fh.write("up\\n")
time.sleep(0.3 if mode == "exit" else 600)
"""


def _orphans(marker: str) -> list[int]:
    """Processes with ``marker`` on their command line whose parent is init."""
    out = []
    for pid in processes_with_arg(marker):
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if int(fh.read().rsplit(")", 1)[1].split()[1]) == 1:
                    out.append(pid)
        except OSError:
            continue
    return out


def _wait_for(pred, timeout: float) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return bool(pred())


def _guard(marker: str, mode: str, note: Path, grace: float = 1.0) -> list[str]:
    return [sys.executable, "-m", "dcagen.dist.guard", "--grace", str(grace), "--",
            sys.executable, "-c", FAKE_NODE, marker, mode, str(note)]  # fmt: skip


# ---------------------------------------------------------------------- the guard alone
@pytest.mark.parametrize("mode", ["term", "hang", "exit", "parent-dies"])
def test_the_guard_stops_its_node_and_reaps_everything_below_it(tmp_path: Path, mode: str) -> None:
    marker = f"dca-guard-test-{os.getpid()}-{mode}"
    note = tmp_path / "note"
    node_mode = "hang" if mode == "hang" else ("exit" if mode == "exit" else "run")
    argv = _guard(marker, node_mode, note)
    if mode == "parent-dies":  # the executer is killed: the guard gets SIGTERM (PR_SET_PDEATHSIG)
        parent = subprocess.Popen(
            [sys.executable, "-c", "import subprocess, sys, time; subprocess.Popen(sys.argv[1:]); "
             "time.sleep(600)", *argv], start_new_session=True,
        )  # fmt: skip
    else:
        parent = subprocess.Popen(argv, start_new_session=True)
    try:
        assert _wait_for(lambda: note.exists() and len(processes_with_arg(marker)) >= 3, 10 + SLACK_S)
        t0 = time.monotonic()
        if mode in ("term", "hang"):
            parent.terminate()
        elif mode == "parent-dies":
            parent.kill()
        # the node's SIGTERM handler ran (its stop() hooks), then nothing is left
        assert _wait_for(lambda: processes_with_arg(marker) == [], 1.0 + 2 * SLACK_S), processes_with_arg(
            marker
        )
        took = time.monotonic() - t0
        if mode != "exit":
            assert note.read_text().splitlines() == ["up", "term"]
        if mode == "hang":
            assert took >= 0.9, f"the hanging node was killed after {took:.2f} s, before its grace period"
        assert _orphans(marker) == []
        if mode != "parent-dies":
            assert parent.wait(timeout=5) == (0 if mode in ("term", "exit") else 128 + signal.SIGKILL)
    finally:
        if parent.poll() is None:
            parent.kill()
        parent.wait()
        for pid in processes_with_arg(marker):
            os.kill(pid, signal.SIGKILL)


# ---------------------------------------------------------------------- executers and runs
class Run:
    """``faults.dca`` run by ``python -m dcagen.dist.run`` (a separate process) on a cluster."""

    def __init__(self, cluster: Cluster, tmp: Path, until: float = 30.0) -> None:
        self.cluster = cluster
        self.stops = tmp / "stops"
        self.out = tmp / "res.json"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "dcagen.dist.run", FAULTS, "--deploy", str(cluster.deploy),
             "--controllers", CONTROLLERS, "--until", str(until), "--json", str(self.out), "--insecure"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=cluster.env,
        )  # fmt: skip
        ok = _wait_for(lambda: len(self.notes("start")) == 2 or self.proc.poll() is not None, 40 + SLACK_S)
        assert ok and self.proc.poll() is None, self._why()

    def _why(self) -> str:
        err = ""
        if self.proc.poll() is not None:
            _, err = self.proc.communicate(timeout=10)
        logs = "\n".join(
            f"--- {f}\n{f.read_text()[-1500:]}" for f in self.cluster.deploy.parent.glob("logs-*/*.log")
        )
        return f"runner: {self.proc.returncode} {err[-2000:]} notes: {self.notes('start')}\n{logs}"

    def notes(self, what: str) -> dict[str, tuple[float, int]]:
        """``path -> (wall time, pid)`` of the controllers' start or stop notes."""
        if not self.stops.exists():
            return {}
        out = {}
        for line in self.stops.read_text().splitlines():
            kind, path, t, pid = line.split()
            if kind == what:
                out[path] = (float(t), int(pid))
        return out

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.communicate()


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    marker = f"dca-fault-{os.getpid()}-{time.monotonic_ns()}"
    env = user_env(DCA_TEST_MARKER=marker, DCA_TEST_STOP_FILE=str(tmp_path / "stops"),
                   DCA_TEST_PROBE_FILE=str(tmp_path / "probe"))  # fmt: skip
    c = Cluster(loopback_deploy(tmp_path, executer_keys=True), env, grace=1.0)
    yield c
    c.close()
    left = processes_left(marker)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert left == [], "processes started by controllers were left behind"


def _marker(c: Cluster) -> str:
    return c.env["DCA_TEST_MARKER"]


def _of(marker: str, path: str) -> list[int]:
    """The processes that controller ``path`` started (still there)."""
    out = []
    for pid in processes_with_arg(marker):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if path.encode() in fh.read().split(b"\0"):
                    out.append(pid)
        except OSError:
            continue
    return out


@pytest.mark.slow
@pytest.mark.parametrize("how", ["stop", "kill"])
def test_an_executer_that_stops_or_dies_stops_its_nodes_with_their_stop_hooks(
    cluster: Cluster, tmp_path: Path, how: str
) -> None:
    run = Run(cluster, tmp_path)
    try:
        marker = _marker(cluster)
        _, node_pid = run.notes("start")["main.t"]
        assert len(_of(marker, "main.t")) == 2  # the processes main.t started
        t0 = time.time()
        victim = cluster.procs["hostC"]
        if how == "stop":
            victim.terminate()
        else:
            victim.kill()
        # main.t's stop() hook ran, within the grace period (1 s) and what a loaded machine adds
        assert _wait_for(lambda: "main.t" in run.notes("stop"), 1.0 + SLACK_S), run.notes("stop")
        assert run.notes("stop")["main.t"][0] - t0 < 1.0 + SLACK_S
        # then its node, its guard and what main.t started are gone; nothing went to init
        assert _wait_for(lambda: _of(marker, "main.t") == [] and not _alive(node_pid), 2.0 + SLACK_S)
        assert _orphans(marker) == []
        if how == "stop":
            assert victim.wait(timeout=10) == 0
    finally:
        run.close()
    # main.s (hostB) was stopped by the end of the run: its processes are gone too
    assert processes_left(_marker(cluster)) == []


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
def test_a_stop_hook_that_hangs_is_killed_after_the_grace_period(tmp_path: Path) -> None:
    marker = f"dca-hang-{os.getpid()}"
    env = user_env(
        DCA_TEST_MARKER=marker, DCA_TEST_STOP_FILE=str(tmp_path / "stops"), DCA_TEST_HANG_STOP="main.t"
    )
    cluster = Cluster(loopback_deploy(tmp_path, executer_keys=True), env, grace=1.0)
    run = Run(cluster, tmp_path)
    try:
        _, node_pid = run.notes("start")["main.t"]
        t0 = time.monotonic()
        cluster.procs["hostC"].terminate()
        assert _wait_for(lambda: "main.t" in run.notes("stop"), 1.0 + SLACK_S)  # the hook began...
        assert _wait_for(lambda: not _alive(node_pid), 2.0 + 2 * SLACK_S)  # ...and never returned
        assert time.monotonic() - t0 >= 0.9, "killed before the grace period"
        assert _wait_for(lambda: _of(marker, "main.t") == [], 2.0 + SLACK_S)
        assert _orphans(marker) == []
    finally:
        run.close()
        cluster.close()
    assert processes_left(marker) == []


@pytest.mark.slow
def test_when_the_runner_host_is_lost_every_node_stops_its_controllers_within_the_lease(
    cluster: Cluster, tmp_path: Path
) -> None:
    """The runner's host freezes (the runner and its executer, the hub of the star, stop):
    the nodes on the other hosts lose the root's token (and each other) within the lease,
    stop their controllers (stop() hooks run) and exit."""
    run = Run(cluster, tmp_path)
    frozen = [run.proc.pid, cluster.procs["hostA"].pid]
    try:
        t0 = time.time()
        for pid in frozen:
            os.kill(pid, signal.SIGSTOP)
        lease = cluster.cfg.lease_ms / 1000
        assert _wait_for(lambda: {"main.s", "main.t"} <= set(run.notes("stop")), lease + 2 * SLACK_S), (
            run.notes("stop")
        )
        stops = run.notes("stop")
        late = {p: t - t0 for p, (t, _) in stops.items() if t - t0 > lease + SLACK_S}
        assert late == {}, f"stopped after more than the lease (+ slack): {late}"
        starts = run.notes("start")
        assert _wait_for(lambda: not any(_alive(pid) for _, pid in starts.values()), 2.0 + SLACK_S)
        assert _wait_for(lambda: processes_with_arg(_marker(cluster)) == [], 2.0 + SLACK_S)
    finally:
        for pid in frozen:
            os.kill(pid, signal.SIGCONT)
        run.close()


@pytest.mark.slow
def test_a_node_sees_only_the_allowed_environment_and_no_requester_directory(
    cluster: Cluster, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import json

    monkeypatch.setenv("DCA_SECRET_OF_THE_RUNNER", "x")
    run = Run(cluster, tmp_path, until=2.0)
    try:
        assert _wait_for(lambda: Path(f"{tmp_path / 'probe'}-main.s").exists(), 5 + SLACK_S)
        seen = json.loads(Path(f"{tmp_path / 'probe'}-main.s").read_text())
    finally:
        run.proc.wait(timeout=30)
        run.close()
    assert "DCA_SECRET_OF_THE_RUNNER" not in seen["env"] and "PYTHONPATH" not in seen["env"]
    assert set(seen["env"]) <= {
        "PATH",
        "HOME",
        "LANG",
        "LC_ALL",
        "LC_CTYPE",
        "TZ",
        "TMPDIR",
        "USER",
        "LOGNAME",
        "DCA_TEST_MARKER",
        "DCA_TEST_STOP_FILE",
        "DCA_TEST_PROBE_FILE",
    }, seen["env"]
    # the node runs in its executer's work directory; on sys.path: the allowed directory and the toolkit
    assert seen["cwd"] == str(tmp_path / "state-hostB" / "work")
    assert str(HERE) == seen["sys_path"][0]
    assert os.getcwd() not in seen["sys_path"] and "" not in seen["sys_path"]
