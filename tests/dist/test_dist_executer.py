"""Executers on loopback: signed requests only, runs across three hosts, crashes and lost hosts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from dcagen.dist.auth import sign_request
from dcagen.dist.deploy import load_deploy
from dcagen.dist.executer import ExecuterClient, ExecuterError, ExecuterLauncher
from dcagen.dist.run import run_distributed
from dcagen.runtime import RunStatus
from tests.dist.dist_helpers import (
    CHAIN,
    CONTROLLERS,
    HERE,
    SLACK_S,
    embedded_labels,
    loopback_deploy,
    processes_left,
    processes_with_arg,
    user_env,
)

FAULT = str(HERE / "fault.dca")


#: what the test executers pass on to their nodes (the test controllers' switches)
PASS_ENV = ("DCA_TEST_CRASH", "DCA_TEST_CRASH_FILE", "DCA_TEST_MARKER", "DCA_TEST_STOP_FILE",
            "DCA_TEST_HANG_STOP", "DCA_TEST_PROBE_FILE")  # fmt: skip


def executer_argv(
    deploy: Path, host: str, allow: tuple[Path, ...] = (HERE,), grace: float = 2.0
) -> list[str]:
    """An executer of ``host`` that allows specs and controllers from ``allow`` only."""
    argv = [sys.executable, "-m", "dcagen.dist.executer", "--host", host, "--deploy", str(deploy), "-v",
            "--log-dir", str(deploy.parent / f"logs-{host}"),
            "--state-dir", str(deploy.parent / f"state-{host}"),
            "--grace", repr(grace), "--insecure"]  # fmt: skip
    for d in allow:
        argv += ["--allow-specs", str(d), "--allow-controllers", str(d)]
    for name in PASS_ENV:
        argv += ["--pass-env", name]
    return argv


class Cluster:
    def __init__(
        self, deploy: Path, env: dict[str, str], allow: tuple[Path, ...] = (HERE,), grace: float = 2.0
    ) -> None:
        self.deploy = deploy
        self.env = env
        self.allow = allow
        self.grace = grace
        self.cfg = load_deploy(deploy, insecure=True)
        self.procs: dict[str, subprocess.Popen[str]] = {}
        for host in self.cfg.hosts:
            self.start(host)
        for host in self.cfg.hosts:
            self.wait_ready(host)

    def start(self, host: str) -> None:
        # Not in the checkout: the executer and its nodes use the installed toolkit.
        self.procs[host] = subprocess.Popen(
            executer_argv(self.deploy, host, self.allow, self.grace),
            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=self.env,
            cwd=self.deploy.parent,
        )  # fmt: skip

    def wait_ready(self, host: str) -> None:
        p = self.procs[host]
        assert p.stderr is not None
        line = p.stderr.readline()
        assert "ready" in line, (
            f"executer {host} did not come up: {line}{p.stderr.read() if p.poll() else ''}"
        )

    def stop(self, host: str) -> str:
        """Stop one executer (SIGTERM) and return what it logged."""
        p = self.procs[host]
        p.terminate()
        _, err = p.communicate(timeout=20)
        return err

    def close(self) -> str:
        logs = []
        for p in self.procs.values():
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                p.terminate()
            try:
                _, err = p.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                _, err = p.communicate()
            logs.append(err)
        return "\n".join(logs)


@pytest.fixture
def cluster(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Cluster]:
    env = user_env(**getattr(request, "param", {}), DCA_TEST_CRASH_FILE=str(tmp_path / "crash-time"))
    c = Cluster(loopback_deploy(tmp_path, executer_keys=True), env)
    yield c
    c.logs = c.close()  # type: ignore[attr-defined]


def _run(cluster: Cluster, spec: str, **kw: object):  # type: ignore[no-untyped-def]
    launcher = ExecuterLauncher(cluster.cfg)
    try:
        return run_distributed(spec, str(cluster.deploy), CONTROLLERS, launcher=launcher, insecure=True, **kw)  # type: ignore[arg-type]
    finally:
        launcher.close()


def test_run_across_three_executers(cluster: Cluster) -> None:
    res = _run(cluster, CHAIN, until=30.0)
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == embedded_labels()
    assert processes_left(res.run_id) == []


def test_unauthenticated_forged_replayed_and_stale_requests_are_refused(cluster: Cluster) -> None:
    from dcagen.dist.auth import deploy_keys, load_private_key

    key = load_private_key(deploy_keys(str(cluster.deploy)).request_key)
    client = ExecuterClient(cluster.cfg)
    try:
        client.wait_executers(["hostB"])
        good = sign_request(key, "ping", {}, to="hostB", system="t")
        assert client.send_raw("hostB", good)["ok"] is True
        from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

        cases = {
            "unauthenticated": json.dumps({"op": "start", "body": {}}).encode(),
            "forged": sign_request(Ed25519PrivateKey.generate(), "ping", {}, to="hostB", system="t"),
            "replayed": good,
            "stale": sign_request(key, "ping", {}, to="hostB", system="t", ts=time.time() - 3600),
            "malformed": b"rm -rf /",
            "misdirected": sign_request(key, "ping", {}, to="hostC", system="t"),
        }
        for why, payload in cases.items():
            with pytest.raises(ExecuterError, match=f"refused: {why}"):
                client.send_raw("hostB", payload)
        # altering a signed request's body breaks its signature
        obj = json.loads(sign_request(key, "stop_run", {"run": "r1", "grace": 1.0}, to="hostB", system="t"))
        obj["body"] = {"run": "r2", "grace": 1.0}
        with pytest.raises(ExecuterError, match="refused: forged"):
            client.send_raw("hostB", json.dumps(obj).encode())
        # an authentic request for something unsafe is refused too, and nothing is started
        with pytest.raises(ExecuterError, match="not a valid name"):
            client.request("hostB", "start", {"run": "r1;reboot", "node": "n", "root": "main",
                                              "instances": ["main.a"], "spec": CHAIN,
                                              "controllers": "dist_controllers", "epoch": 0.0})  # fmt: skip
    finally:
        client.close()
    logs = cluster.close()
    for why in (
        "unauthenticated",
        "forged",
        "replayed",
        "stale",
        "malformed",
        "misdirected",
        "not a valid name",
    ):
        assert f"refused: {why}" in logs or why in logs, why


@pytest.mark.slow
@pytest.mark.parametrize("cluster", [{"DCA_TEST_CRASH": "main.c"}], indirect=True)
def test_controller_crash_is_fail_at_once(cluster: Cluster, tmp_path: Path) -> None:
    """The crash is ``fail(main.c)`` by the token loss (well within the lease); the README's
    "under 100 ms" is measured by benchmarks/bench_dist.py."""
    res = _run(cluster, FAULT, until=20.0)
    assert res.result.status is RunStatus.FAILED, res.result.reason
    assert res.labels == ["start(main)", "start(main.a)", "start(main.c)", "fail(main.c)", "stop(main.a)",
                          "fail(main)"]  # fmt: skip
    crashed = float((tmp_path / "crash-time").read_text())
    fail = next(e for e in res.trace if e.label == "fail(main.c)")
    assert "lost" in fail.reason
    delay = _wall(res, fail) - crashed
    assert 0 <= delay < SLACK_S, f"fail(main.c) came {delay * 1000:.0f} ms after the crash"
    assert processes_left(res.run_id) == []


def _wall(res, ev) -> float:  # type: ignore[no-untyped-def]
    return float(res.epoch) + float(ev.time)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["kill", "freeze"])
def test_lost_host_fails_everything_on_it_within_the_lease(cluster: Cluster, how: str) -> None:
    victim = cluster.procs["hostC"]
    t_fault: list[float] = []

    def fault(_t: object) -> None:
        def later() -> None:
            time.sleep(0.4)
            t_fault.append(time.time())
            os.kill(victim.pid, signal.SIGKILL if how == "kill" else signal.SIGSTOP)

        import threading

        threading.Thread(target=later, daemon=True).start()

    res = _run(cluster, FAULT, until=20.0, on_started=fault)
    assert res.result.status is RunStatus.FAILED, res.result.reason
    assert res.labels[-3:] == ["fail(main.c)", "stop(main.a)", "fail(main)"]
    fail = next(e for e in res.trace if e.label == "fail(main.c)")
    delay = _wall(res, fail) - t_fault[0]
    # kill: the host's links close at once; freeze: the lease expires (figures: bench_dist.py)
    lease = cluster.cfg.lease_ms / 1000
    assert 0 <= delay < (SLACK_S if how == "kill" else lease + SLACK_S), f"{how}: fail after {delay:.3f} s"
    if how == "freeze":
        os.kill(victim.pid, signal.SIGCONT)
    # the frozen host's nodes noticed they were cut off and ended; a killed host's died with it
    assert processes_left(res.run_id) == []


def _node_pids(token: str, node: str) -> list[int]:
    out = []
    for pid in processes_with_arg(token):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                argv = fh.read().split(b"\0")
        except OSError:
            continue
        if b"--node" in argv and argv[argv.index(b"--node") + 1] == node.encode():
            out.append(pid)
    return out


@pytest.mark.slow
def test_a_dead_group_supervisor_is_fail_of_its_group_and_its_controllers_end(cluster: Cluster) -> None:
    def fault(t: object) -> None:
        import threading

        run = str(getattr(t, "system", "")).split("/")[-1]

        def later() -> None:
            time.sleep(0.3)
            for pid in _node_pids(run, "main.g"):
                os.kill(pid, signal.SIGKILL)

        threading.Thread(target=later, daemon=True).start()

    res = _run(cluster, str(HERE / "group.dca"), until=20.0, on_started=fault)
    assert res.result.status is RunStatus.FAILED, res.result.reason
    assert res.labels == ["start(main)", "start(main.a)", "start(main.g)", "start(main.g.x)",
                          "start(main.g.y)", "fail(main.g)", "stop(main.a)", "fail(main)"]  # fmt: skip
    # x and y lost their supervisor: they stop themselves and their processes end
    assert processes_left(res.run_id) == []


@pytest.mark.slow
def test_nodes_of_a_killed_runner_end_themselves(cluster: Cluster, tmp_path: Path) -> None:
    env = user_env()
    runner = subprocess.Popen(
        [sys.executable, "-m", "dcagen.dist.run", str(HERE / "group.dca"), "--deploy", str(cluster.deploy),
         "--controllers", CONTROLLERS, "--until", "60", "--insecure"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    deploy = str(cluster.deploy.resolve())

    def node_processes() -> list[int]:
        # each node and its guard (whose command line holds the node's)
        return sorted(set(processes_with_arg(deploy)) & set(processes_with_arg("dcagen.dist.node")))

    deadline = time.monotonic() + 30
    while len(node_processes()) < 8 and time.monotonic() < deadline:
        time.sleep(0.1)  # the nodes of a, g, g.x, g.y, and their guards
    nodes = node_processes()
    assert len(nodes) == 8, nodes
    # wait until the run is up (every instance's token), then kill the runner mid-run
    import zenoh

    watcher = zenoh.open(cluster.cfg.client_config("hostA"))
    seen: set[str] = set()
    sub = watcher.liveliness().declare_subscriber(
        "dca/t/**", lambda s: seen.add(str(s.key_expr).split("/alive/")[-1].split("/", 1)[-1]), history=True
    )  # P/alive/<host>/<path>
    want = {"main/a", "main/g", "main/g/x", "main/g/y"}
    while not want <= seen and time.monotonic() < deadline:
        time.sleep(0.05)
    assert want <= seen, seen
    sub.undeclare()
    watcher.close()
    time.sleep(0.3)
    runner.kill()
    runner.wait()
    deadline = time.monotonic() + 5 + SLACK_S
    while [p for p in nodes if _state(p) != "Z"] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [p for p in nodes if _state(p) != "Z"] == []


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


def test_zenoh_password_is_checked_and_a_wrong_one_is_reported(tmp_path: Path) -> None:
    from dcagen.dist.deploy import parse_deploy, zenoh_config
    from dcagen.dist.node import open_checked
    from tests.dist.dist_helpers import free_port

    port = free_port()
    text = f"""[auth]\nuser = "dca"\npassword = "s3cret"\n[hosts.h]\nlisten = ["tcp/127.0.0.1:{port}"]\n"""
    cfg = parse_deploy(text, insecure=True)

    router = cfg.open_router("h")
    try:
        ok = open_checked(cfg.client_config("h"), "right password", timeout=3)
        ok.close()
        for mode in ("client", "peer"):
            bad = zenoh_config(mode, [], [f"tcp/127.0.0.1:{port}"], user="dca", password="wrong")
            with pytest.raises(ConnectionError, match="user/password"):
                open_checked(bad, f"wrong password ({mode})", timeout=1.0)
    finally:
        router.close()


def test_run_deployed_prints_the_trace_and_returns_the_exit_code(cluster: Cluster, tmp_path: Path) -> None:
    import io

    from dcagen.dist.run import run_deployed

    out, err = io.StringIO(), io.StringIO()
    trace = tmp_path / "trace.jsonl"
    code = run_deployed(
        CHAIN, str(cluster.deploy), CONTROLLERS, until=30.0, trace=str(trace), out=out, err=err, insecure=True
    )
    assert code == 0, err.getvalue()
    assert [ln.split()[1] for ln in out.getvalue().splitlines()] == embedded_labels()
    assert [json.loads(ln)["label"] for ln in trace.read_text().splitlines()] == embedded_labels()


def test_run_deployed_without_executers_is_bad_input(tmp_path: Path) -> None:
    import io

    from dcagen.dist.run import run_deployed

    deploy = loopback_deploy(tmp_path, executer_keys=True)
    err = io.StringIO()
    code = run_deployed(CHAIN, str(deploy), CONTROLLERS, until=5.0, err=err, out=io.StringIO(), insecure=True)
    assert code == 2
    assert "cannot connect" in err.getvalue() and "router is down" in err.getvalue()


def test_nodes_import_the_users_controller_module_from_an_allowed_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--controllers MODULE`` names a module that each executer finds in a directory its
    own configuration allows: every node, started outside the checkout with nothing on
    PYTHONPATH, imports it from there, and the toolkit from its installation."""
    import shutil

    run_dir = tmp_path / "project"
    run_dir.mkdir()
    module = f"user_ctl_{os.getpid()}"
    shutil.copy(CONTROLLERS, run_dir / f"{module}.py")
    monkeypatch.chdir(run_dir)
    monkeypatch.delenv("PYTHONPATH", raising=False)
    monkeypatch.setattr(sys, "path", list(sys.path))  # the runner's import adds the run directory
    cluster = Cluster(loopback_deploy(tmp_path, executer_keys=True), user_env(), allow=(HERE, run_dir))
    try:
        launcher = ExecuterLauncher(cluster.cfg)
        try:
            res = run_distributed(
                CHAIN, str(cluster.deploy), module, launcher=launcher, until=30.0, insecure=True
            )
        finally:
            launcher.close()
    finally:
        sys.modules.pop(module, None)
        cluster.close()
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == embedded_labels()
