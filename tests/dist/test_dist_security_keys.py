"""Identities and the secure default: `dca keys`, key permissions, plaintext only with
--insecure, nothing secret left behind, clock values, the routers' ACL (no network but the
last test, which runs a plaintext loopback run with --insecure)."""

from __future__ import annotations

import glob
import os
import stat
import tempfile
from pathlib import Path

import pytest

from dcacli.main import dca_main
from dcagen.config import keyfiles
from dcagen.dist import keys
from dcagen.dist.acl import router_acl
from dcagen.dist.deploy import DeployError, load_deploy, parse_deploy
from dcagen.dist.tls import INSECURE_COST
from dcagen.dist.wire import WireError, check_lc, decode, encode
from dcagen.runtime.messages import Report
from tests.dist.dist_helpers import CHAIN, CONTROLLERS, embedded_labels, loopback_deploy

pytestmark = pytest.mark.timeout(120)


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_dca_keys_init_issue_list(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "keys"
    assert dca_main(["keys", "init", "--dir", str(d)]) == 0
    assert dca_main(["keys", "issue", "hostA", "hostB", "--dir", str(d), "--address", "10.0.0.7"]) == 0
    assert _mode(d) == 0o700
    assert _mode(d / "ca.key") == 0o600 and _mode(d / "hostA.key") == 0o600
    assert _mode(d / "hostA.crt") == 0o644
    capsys.readouterr()
    assert dca_main(["keys", "list", "--dir", str(d)]) == 0
    out = capsys.readouterr().out
    assert "CN=hostA" in out and "10.0.0.7" in out and out.count(" ok") == 3
    # never overwritten without --force
    assert dca_main(["keys", "issue", "hostA", "--dir", str(d)]) == 2
    assert "already exists" in capsys.readouterr().err
    # a certificate of another CA is flagged
    keys.init_ca(tmp_path / "other")
    keys.issue(tmp_path / "other", "hostC")
    for f in ("hostC.crt", "hostC.key"):
        os.rename(tmp_path / "other" / f, d / f)
    assert dca_main(["keys", "list", "--dir", str(d)]) == 2
    assert "not issued by this CA" in capsys.readouterr().out


def test_issue_from_the_deployment_file_names_the_endpoints(tmp_path: Path) -> None:
    d = tmp_path / "k"
    keys.init_ca(d)
    (tmp_path / "deploy.toml").write_text(
        'runner_host = "a"\n[tls]\ndir = "k"\n'
        '[hosts.a]\nlisten = ["tls/10.1.0.1:7447"]\nlocal = "tls/127.0.0.1:17447"\n'
        '[hosts.b]\nlisten = ["tls/0.0.0.0:7447"]\n'
    )
    assert dca_main(["keys", "issue", "--deploy", str(tmp_path / "deploy.toml")]) == 0
    names = {r.common_name: r.names for r in keys.list_dir(d)}
    assert names["a"] == ("a", "10.1.0.1", "127.0.0.1")
    assert names["b"] == ("b",)  # a wildcard listen address names nothing


def test_loose_permissions_are_refused_with_the_fix(tmp_path: Path) -> None:
    d = tmp_path / "k"
    keys.init_ca(d)
    keys.issue(d, "h")
    os.chmod(d / "h.key", 0o640)
    with pytest.raises(keyfiles.KeyFileError) as e:
        keyfiles.read_private(d / "h.key")
    assert str(d / "h.key") in str(e.value) and f"chmod 600 {d / 'h.key'}" in str(e.value)
    os.chmod(d / "h.key", 0o600)
    os.chmod(d / "ca.crt", 0o666)
    with pytest.raises(keyfiles.KeyFileError, match="chmod 644"):
        keyfiles.read_public(d / "ca.crt")
    os.chmod(d / "ca.crt", 0o644)
    # and where it matters: the session of a host whose key others can read is not configured
    (tmp_path / "deploy.toml").write_text('[tls]\ndir = "k"\n[hosts.h]\nlisten = ["tls/127.0.0.1:7447"]\n')
    cfg = load_deploy(tmp_path / "deploy.toml")
    cfg.client_config("h")
    os.chmod(d / "h.key", 0o604)
    with pytest.raises(DeployError, match="chmod 600"):
        cfg.client_config("h")


PLAIN = '[hosts.h]\nlisten = ["tcp/127.0.0.1:7447"]\n'


def test_plaintext_only_with_insecure() -> None:
    with pytest.raises(DeployError) as e:
        parse_deploy(PLAIN, path="d.toml")
    msg = str(e.value)
    assert "--insecure" in msg and "dca keys init" in msg and INSECURE_COST in msg
    assert not parse_deploy(PLAIN, insecure=True).secured
    with pytest.raises(DeployError, match=r"write it as tls/127\.0\.0\.1:7447"):
        parse_deploy('[tls]\ndir = "k"\n' + PLAIN, insecure=True)
    with pytest.raises(DeployError, match=r"no \[tls\] table"):
        parse_deploy('[hosts.h]\nlisten = ["tls/127.0.0.1:7447"]\n', insecure=True)
    with pytest.raises(DeployError, match="no longer used"):
        parse_deploy('key = "ab"\n' + PLAIN, insecure=True)
    with pytest.raises(DeployError, match="serve"):
        parse_deploy('[hosts.h]\nlisten = ["tcp/127.0.0.1:7447"]\nserve = ["r01ab/**"]\n', insecure=True)


def test_no_password_is_left_on_disk(tmp_path: Path) -> None:
    pw = tmp_path / "zenoh.pw"
    pw.write_text("s3cret\n")
    os.chmod(pw, 0o644)
    text = '[auth]\nuser = "dca"\npassword_file = "zenoh.pw"\n' + PLAIN
    with pytest.raises(DeployError, match="chmod 600"):
        parse_deploy(text, base=tmp_path, insecure=True)
    os.chmod(pw, 0o600)
    cfg = parse_deploy(text, base=tmp_path, insecure=True)
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "dca-zauth-*")))
    router = cfg.open_router("h")
    try:
        after = set(glob.glob(os.path.join(tempfile.gettempdir(), "dca-zauth-*")))
        assert after == before
    finally:
        router.close()


def test_clock_values_are_validated() -> None:
    ok = encode(Report("a", 1, 1), 17)
    assert decode(ok)[1] == 17
    for bad in (9 * 10**18, 9e18, -1, float("nan"), True, "12", 1.5, None):
        with pytest.raises(WireError):
            check_lc(bad)
    with pytest.raises(WireError, match="ahead"):
        decode(encode(Report("a", 1, 1), 9 * 10**18))


def test_the_acl_binds_each_certificate_to_its_own_keys() -> None:
    hosts = ["A", "B", "C"]
    leaf = router_acl("s", hosts, "A", "B")
    hub = router_acl("s", hosts, "A", "A")
    assert leaf["default_permission"] == "deny" and leaf["enabled"] is True
    assert [s["cert_common_names"] for s in leaf["subjects"]] == [["A"], ["B"], ["C"]]
    rules = {r["id"]: r for r in leaf["rules"]}

    def allowed(acl: dict[str, object], host: str, kind: str) -> list[str]:
        rs = {r["id"]: r for r in acl["rules"]}  # type: ignore[attr-defined]
        pol = next(p for p in acl["policies"] if p["subjects"] == [f"s{hosts.index(host)}"])  # type: ignore[attr-defined]
        return [k for i in pol["rules"] for k in rs[i]["key_exprs"]
                if kind in rs[i]["messages"] and rs[i]["permission"] == "allow"
                and rs[i]["flows"] == ["ingress"]]  # fmt: skip

    assert "dca/s/*/ev/C/**" in allowed(hub, "C", "put")
    assert not any("/ev/B/" in k for k in allowed(hub, "C", "put"))
    assert not any("ctl" in k for k in allowed(hub, "C", "put"))
    assert "dca/s/*/ctl/**" in allowed(hub, "A", "put")
    assert "dca/s/exec/*" in allowed(hub, "A", "query") and "dca/s/exec/*" not in allowed(hub, "C", "query")
    # the hub link at a leaf forwards everything but the leaf's own keys
    assert "dca/s/**" in allowed(leaf, "A", "put") and "dca/s/**" not in allowed(hub, "A", "put")
    # lock-step time: only the master ticks; application keys with {host}
    timed = router_acl("s", hosts, "A", "A", send={"C": ["world/cmd/{host}"]}, time_master="B")
    assert "dca/s/time/tick" in allowed(timed, "B", "put")
    assert "dca/s/time/tick" not in allowed(timed, "A", "put")
    assert "dca/s/world/cmd/C" in allowed(timed, "C", "put")
    assert "dca/s/world/cmd/C" in allowed(timed, "C", "query")
    assert "dca/s/time/ack/C/**" in allowed(timed, "C", "put")
    denied = [k for r in rules.values() if r["permission"] == "deny" for k in r["key_exprs"]]
    assert "dca/s/*/ev/B/**" in denied and "dca/s/*/alive/B/**" in denied and "dca/s/exec/B" in denied


def test_a_plaintext_run_needs_insecure(tmp_path: Path) -> None:
    from dcagen.dist.run import LocalLauncher, run_distributed
    from dcagen.runtime import RunStatus

    deploy = loopback_deploy(tmp_path, placement="host", tls=False)
    with pytest.raises(DeployError, match="--insecure"):
        run_distributed(CHAIN, str(deploy), CONTROLLERS, launcher=LocalLauncher(), until=30.0)
    launcher = LocalLauncher()
    try:
        res = run_distributed(CHAIN, str(deploy), CONTROLLERS, launcher=launcher, until=30.0, insecure=True)
    finally:
        launcher.close()
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == embedded_labels()
