"""Distributed runs read each host's configuration repository (loopback, mutual TLS): a
controller on a remote host gets its parameters and secrets from its own host's replica,
and a parameter nothing provides fails the start-up with the located problem (exit 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dcacli.exitcodes import ExitCode
from dcagen.config import ConfigStore, SecretBox, ValueType, create_key_file
from dcagen.dist.run import LocalLauncher, NodeConfigurationError, run_distributed
from dcagen.runtime import RunStatus
from dcagen.runtime.trace import EventKind
from tests.dist.dist_helpers import HERE, loopback_deploy, user_env

pytestmark = pytest.mark.timeout(120)

CONFIG_TESTS = HERE.parent / "config"
SPEC = str(CONFIG_TESTS / "door.dca")  # main.push on robot1, main.watch on robot2
CONTROLLERS = str(CONFIG_TESTS / "config_controllers.py")
HOSTS = ("hostA", "robot1", "robot2")
TOKEN = "s3cr3t-door-TOKEN-4711"
CONFIG = '[config]\ndb = "cfg/{host}.sqlite"\nkey_file = "cfg/{host}.key"'


def deployment(tmp: Path, *, watch_exposure: bool = True, **deploy: object) -> Path:
    """robot1 holds the force limit and the token (and the only key file); robot2 the camera."""
    d = loopback_deploy(tmp, hosts=HOSTS, extra=CONFIG, **deploy)  # type: ignore[arg-type]
    (tmp / "cfg").mkdir()
    key = create_key_file(tmp / "cfg" / "robot1.key")
    with ConfigStore.open(tmp / "cfg" / "robot1.sqlite", create=True, secrets=SecretBox(key)) as s:
        s.set("door.force_limit", 42.0)
        s.set("door.api_token", TOKEN, vtype=ValueType.SECRET)
    with ConfigStore.open(tmp / "cfg" / "robot2.sqlite", create=True) as s:
        s.set("camera.modes", ["hdr"])
        if watch_exposure:
            s.set("camera.exposure", 0.02)
            s.set("robot2.camera.exposure", 0.03)  # robot2's own value wins
    return d


def _run(deploy: Path) -> object:
    launcher = LocalLauncher()
    try:
        return run_distributed(
            SPEC, str(deploy), CONTROLLERS, launcher=launcher, until=30.0, startup_timeout=600
        )
    finally:
        launcher.close()


def test_controllers_on_remote_hosts_read_their_hosts_parameters_and_secrets(tmp_path: Path) -> None:
    res = _run(deployment(tmp_path))
    assert res.result.status is RunStatus.DONE, res.result.reason  # type: ignore[attr-defined]
    done = {e.instance: e.value for e in res.trace if e.kind is EventKind.DONE}  # type: ignore[attr-defined]
    assert '"limit": 42.0' in done["main.push"] and "***" in done["main.push"]
    assert '"exposure": 0.03' in done["main.watch"] and '"hdr"' in done["main.watch"]
    # the careless controller put its token in its value: no label of the run holds it
    assert "token=***" in done["main.push"]
    assert not [e for e in res.trace if TOKEN in e.to_json()]  # type: ignore[attr-defined]


@pytest.mark.parametrize("damage", ["missing", "damaged"])
def test_a_parameter_nothing_provides_on_a_remote_host_fails_the_start_up(
    tmp_path: Path, damage: str
) -> None:
    deploy = deployment(tmp_path, watch_exposure=False)
    db = tmp_path / "cfg" / "robot2.sqlite"
    if damage == "damaged":
        db.write_bytes(b"SQLite format 3\x00" + b"\x13" * 2000)
    with pytest.raises(NodeConfigurationError) as got:
        _run(deploy)
    msg = str(got.value)
    assert "node main.watch on robot2:" in msg and str(db) in msg
    if damage == "missing":
        assert (
            "main.watch (Watcher) needs camera.exposure: float [s]: nothing provides it (no default)" in msg
        )
    else:
        assert "the database is damaged" in msg and "nothing was changed" in msg
    assert "main.push" not in msg  # robot1's controller has all it needs
    assert TOKEN not in msg


def test_dca_run_on_the_executers_exits_2_with_the_located_problem(tmp_path: Path) -> None:
    from tests.dist.test_dist_executer import Cluster

    deploy = deployment(tmp_path, watch_exposure=False, executer_keys=True)
    cluster = Cluster(deploy, user_env(), allow=(HERE, CONFIG_TESTS))
    try:
        r = subprocess.run(
            [sys.executable, "-m", "dcagen.dist.run", SPEC, "--deploy", str(deploy),
             "--controllers", CONTROLLERS, "--until", "30"],
            capture_output=True, text=True, timeout=100, env=user_env(), cwd=tmp_path,
        )  # fmt: skip
    finally:
        cluster.close()
    assert r.returncode == ExitCode.SPEC_ERRORS, r.stderr
    assert "node main.watch on robot2:" in r.stderr
    assert "main.watch (Watcher) needs camera.exposure: float [s]: nothing provides it" in r.stderr


def test_dca_run_deploy_takes_the_repositories_from_the_deployment_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dcacli.main import dca_main

    deploy = deployment(tmp_path)
    code = dca_main(
        ["run", SPEC, "--deploy", str(deploy), "--controllers", CONTROLLERS, "--config-db", "x.db"]
    )
    assert code == ExitCode.SPEC_ERRORS
    assert "with --deploy each host's repository is named in the deployment file" in capsys.readouterr().err


def test_the_config_table_of_a_deployment_file(tmp_path: Path) -> None:
    from dcagen.dist.deploy import DeployError, parse_deploy

    text = (
        '[hosts.r1]\nlisten = ["tcp/127.0.0.1:1"]\nconfig_key = "k/own.key"\n'
        '[hosts.r2]\nlisten = ["tcp/127.0.0.1:2"]\n'
    )
    cfg = parse_deploy(CONFIG + "\n" + text, base=tmp_path, insecure=True)
    assert cfg.hosts["r2"].config_db == str(tmp_path / "cfg" / "r2.sqlite")
    assert cfg.hosts["r1"].config_key == str(tmp_path / "k" / "own.key")
    assert cfg.hosts["r2"].config_key == str(tmp_path / "cfg" / "r2.key")
    assert parse_deploy(text, base=tmp_path, insecure=True).hosts["r2"].config_db == ""
    with pytest.raises(DeployError, match=r"\[config\] has no field 'database' \(db, key_file\)"):
        parse_deploy('[config]\ndatabase = "x"\n' + text, base=tmp_path, insecure=True)


def test_nodes_whose_controllers_declare_no_parameter_open_no_repository(tmp_path: Path) -> None:
    from tests.dist.dist_helpers import CHAIN, embedded_labels
    from tests.dist.dist_helpers import CONTROLLERS as CHAIN_CONTROLLERS

    deploy = loopback_deploy(tmp_path, extra=CONFIG)  # cfg/<host>.sqlite: there is none
    launcher = LocalLauncher()
    try:
        res = run_distributed(CHAIN, str(deploy), CHAIN_CONTROLLERS, launcher=launcher, until=30.0)
    finally:
        launcher.close()
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == embedded_labels()
