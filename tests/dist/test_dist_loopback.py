"""The Zenoh transport on loopback: same spec, same trace as the embedded transport;
data goes controller to controller; no process outlives its run."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dcagen.dist.run import LocalLauncher, run_distributed
from dcagen.runtime import RunStatus
from tests.dist.dist_helpers import (
    CHAIN,
    CONTROLLERS,
    embedded_labels,
    loopback_deploy,
    node_stats,
    processes_with_arg,
    user_env,
)


def _run(tmp_path: Path, placement: str):
    deploy = loopback_deploy(tmp_path, placement=placement)
    launcher = LocalLauncher()
    try:
        res = run_distributed(CHAIN, str(deploy), CONTROLLERS, launcher=launcher, until=30.0)
        stats = node_stats(Path(launcher._tmp.name))
    finally:
        launcher.close()
    return res, stats


@pytest.mark.parametrize("placement", ["host", "instance"])
def test_same_trace_as_embedded(tmp_path: Path, placement: str) -> None:
    res, stats = _run(tmp_path, placement)
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == embedded_labels()
    # every node shut down cleanly when told to, and none is left
    assert stats and all(not s["orphaned"] for s in stats)
    assert processes_with_arg(res.run_id) == []


def test_no_data_message_passes_through_a_supervisor(tmp_path: Path) -> None:
    res, stats = _run(tmp_path, "instance")
    assert res.result.status is RunStatus.DONE, res.result.reason
    by_node = {str(s["node"]): s for s in stats}
    assert set(by_node) == {
        "main.first", "main.pipe", "main.pipe.src", "main.pipe.sink", "main.pipe.psink",
        "main.guard", "main.last",
    }  # fmt: skip
    # supervisors (the pipe's; the root's is the runner) neither send nor receive data
    assert by_node["main.pipe"]["supervisors"] == ["main.pipe"]
    assert by_node["main.pipe"]["data_sent"] == 0 and by_node["main.pipe"]["data_received"] == 0
    assert by_node["main.pipe"]["pulls_served"] == 0
    # the data went from the source's process straight to the sinks' processes
    assert int(by_node["main.pipe.src"]["data_sent"]) >= 5
    assert int(by_node["main.pipe.sink"]["data_received"]) >= 5
    assert int(by_node["main.pipe.src"]["pulls_served"]) >= 1
    for n, s in by_node.items():
        if n not in ("main.pipe.src", "main.pipe.sink"):
            assert s["data_received"] == 0 and s["data_sent"] == 0, n
    # the supervisor's node let it react to events on Zenoh's threads; no controller's did
    assert {n for n, s in by_node.items() if s["inline_events"]} == {"main.pipe"}


def test_nodes_die_with_the_launcher_process(tmp_path: Path) -> None:
    """PR_SET_PDEATHSIG: a node whose parent (the executer) dies is killed by the kernel."""
    import subprocess
    import sys
    import time

    code = (
        "import os, subprocess, sys, time\n"
        "p = subprocess.Popen([sys.executable, '-c', 'import os,sys,time;"
        "from dcagen.dist.node import die_with_parent; die_with_parent(int(sys.argv[1])); time.sleep(60)', "
        "str(os.getpid())])\n"
        "print(p.pid, flush=True); time.sleep(0.5); os._exit(0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30,
                         cwd=os.getcwd(), env=user_env())  # fmt: skip
    child = int(out.stdout.split()[0])
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and os.path.exists(f"/proc/{child}"):
        with open(f"/proc/{child}/stat") as fh:
            if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                break
        time.sleep(0.05)
    alive = os.path.exists(f"/proc/{child}")
    if alive:
        with open(f"/proc/{child}/stat") as fh:
            alive = fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    assert not alive


def test_the_same_generated_package_runs_embedded_and_on_zenoh(tmp_path: Path) -> None:
    from dcacli.main import gen_main
    from dcagen.dist.node import build_deployment, controller_table
    from dcagen.runtime import Runtime

    pkg = tmp_path / "chain_pkg"
    assert gen_main([CHAIN, "-o", str(pkg), "--accept", "non-termination:main"]) == 0
    dep = build_deployment(str(pkg), None)
    embedded = Runtime(dep, controller_table(CONTROLLERS, dep)).run(until=60.0)
    assert [e.label for e in embedded.trace] == embedded_labels()
    deploy = loopback_deploy(tmp_path, placement="host")
    launcher = LocalLauncher()
    try:
        res = run_distributed(str(pkg), str(deploy), CONTROLLERS, launcher=launcher, until=30.0)
    finally:
        launcher.close()
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == [e.label for e in embedded.trace]


def test_a_start_up_that_does_not_complete_is_init_failed_and_leaves_nothing(tmp_path: Path) -> None:
    deploy = loopback_deploy(tmp_path, placement="host")
    launcher = LocalLauncher()
    try:
        res = run_distributed(CHAIN, str(deploy), CONTROLLERS, launcher=launcher, startup_timeout=0.01)
    finally:
        launcher.close()
    assert res.result.status is RunStatus.INIT_FAILED
    assert "never came up" in res.result.reason and "main.pipe" in res.result.reason
    assert res.trace == ()  # the run signal was never given
    assert processes_with_arg(res.run_id) == []
