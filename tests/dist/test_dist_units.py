"""Fast tests without a network: the deployment file, key chunks, placement, the executer's start-up.

The wire format has its own tests (test_dist_wire.py), and so has request signing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcagen.dist.deploy import DeployError, parse_deploy
from dcagen.dist.run import NodeCommand, plan_nodes
from dcagen.dist.wire import key_chunk, path_of_chunk
from tests.dist.dist_helpers import CHAIN


def test_key_chunks() -> None:
    assert key_chunk("main.a.b") == "main/a/b"
    assert path_of_chunk(key_chunk("main.a.b")) == "main.a.b"
    assert path_of_chunk(key_chunk("")) == ""


DEPLOY = """
system = "door"
lease_ms = 800
runner_host = "c3"
[tls]
dir = "keys"
[hosts.c1]
listen = ["tls/10.213.0.1:7447"]
[hosts.c3]
listen = ["tls/10.213.0.3:7447"]
[alias]
"hostA" = "c1"
"""


def test_deploy_file_parses(tmp_path: Path) -> None:
    from tests.dist.dist_helpers import make_keys

    make_keys(tmp_path / "keys", ("c1", "c3"), {"c1": ["10.213.0.1"], "c3": ["10.213.0.3"]})
    cfg = parse_deploy(DEPLOY, base=tmp_path)
    assert cfg.prefix == "dca/door" and cfg.lease_ms == 800 and cfg.secured
    assert cfg.host_of("hostA") == "c1" and cfg.host_of("localhost") == "c3"
    router = cfg.router_config("c1")
    assert json.loads(router.get_json("connect/endpoints")) == ["tls/10.213.0.3:7447"]
    assert json.loads(router.get_json("scouting/multicast/enabled")) is False
    assert json.loads(router.get_json("transport/link/protocols")) == ["tls"]
    assert json.loads(router.get_json("transport/link/tls/enable_mtls")) is True
    assert json.loads(router.get_json("access_control/enabled")) is True
    assert json.loads(cfg.router_config("c3").get_json("connect/endpoints")) == []  # the star's hub
    assert json.loads(cfg.client_config("c1").get_json("connect/endpoints")) == ["tls/10.213.0.1:7447"]
    with pytest.raises(DeployError, match=r'not among \[hosts\].*add \[hosts."c9"\]'):
        cfg.host_of("c9")


@pytest.mark.parametrize(
    ("text", "msg"),
    [
        ("system = 'x'", "no \\[hosts"),
        ("[hosts.a]\nlisten = ['10.0.0.1:7447']", "no Zenoh endpoint"),
        ("[hosts.a]\nlisten = []", "empty"),
        ("lease_ms = 5\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "lease_ms"),
        ("key = 'ab'\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "no longer used"),
        ("placement = 'x'\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "placement"),
        ('[hosts."a b"]\nlisten = ["tcp/127.0.0.1:1"]', "host name"),
        ("[hosts.a\n", "not valid TOML"),
        ("[time]\nmaster = 'b'\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "master"),
        ("[tls]\nx = 1\n[hosts.a]\nlisten = ['tls/127.0.0.1:1']", "dir"),
    ],
)
def test_deploy_file_errors_name_the_fix(text: str, msg: str) -> None:
    with pytest.raises(DeployError, match=msg):
        parse_deploy(text, path="d.toml", insecure=True)


def test_placement_and_argv(tmp_path: Path) -> None:
    from dcagen.dist.node import build_deployment

    dep = build_deployment(CHAIN, None)
    text = "placement = '{p}'\n" + "".join(f"[hosts.{h}]\nlisten = ['tcp/127.0.0.1:{i + 1}']\n"
                                           for i, h in enumerate(("hostA", "hostB", "hostC")))  # fmt: skip
    per_instance = plan_nodes(dep, parse_deploy(text.format(p="instance"), insecure=True))
    assert {n.node for n in per_instance} == {i.path for i in dep.instances} - {"main"}
    per_host = plan_nodes(dep, parse_deploy(text.format(p="host"), insecure=True))
    assert {n.host: set(n.instances) for n in per_host} == {
        "hostA": {"main.first"},
        "hostB": {"main.pipe", "main.pipe.src", "main.pipe.psink", "main.last"},
        "hostC": {"main.pipe.sink", "main.guard"},
    }
    cmd = NodeCommand(per_host[0], "r1", "d.toml", CHAIN, "m", "/srv/ctl", "main", 1.5)
    argv = cmd.argv(7, grace=1.5)
    # the toolkit as installed: no working directory on sys.path at start-up, no PYTHONPATH;
    # the node under its guard, which gets the parent's pid and the grace period
    assert argv[1:4] == ["-P", "-m", "dcagen.dist.guard"] and all(isinstance(a, str) for a in argv)
    assert argv[argv.index("--grace") + 1] == "1.5" and argv[argv.index("--parent-pid") + 1] == "7"
    node = argv[argv.index("--") + 1 :]
    assert node == cmd.node_argv() and node[1:4] == ["-P", "-m", "dcagen.dist.node"]
    assert node[node.index("--module-dir") + 1] == "/srv/ctl" and "--insecure" not in node


def test_executer_refuses_to_start_without_its_keys_or_with_an_unknown_host(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dcagen.dist.auth import write_deploy_keys
    from dcagen.dist.executer import executer_main

    d = tmp_path / "deploy.toml"
    d.write_text("[hosts.h]\nlisten = ['tcp/127.0.0.1:1']\n")
    state = ["--state-dir", str(tmp_path / "state"), "--insecure"]
    assert executer_main(["--host", "h", "--deploy", str(d), *state]) == 2
    assert "no [executers] keys_dir" in capsys.readouterr().err
    d.write_text("[executers]\nkeys_dir = 'keys'\n[hosts.h]\nlisten = ['tcp/127.0.0.1:1']\n")
    assert executer_main(["--host", "h", "--deploy", str(d), *state]) == 2
    assert "no such file" in capsys.readouterr().err  # the keys were not made yet
    write_deploy_keys(tmp_path / "keys", ["h"])
    (tmp_path / "keys" / "executer-h.key").chmod(0o640)
    assert executer_main(["--host", "h", "--deploy", str(d), *state]) == 2
    assert "chmod 600" in capsys.readouterr().err
    assert executer_main(["--host", "other", "--deploy", str(d), *state]) == 2
    assert 'no [hosts."other"]' in capsys.readouterr().err
    assert executer_main(["--host", "h", "--deploy", str(tmp_path / "missing.toml"), *state]) == 2
    assert "cannot read the deployment file" in capsys.readouterr().err
    assert executer_main(["--host", "h", "--deploy", str(d), "--allow-specs", "/nonexistent", *state]) == 2
    assert "is no directory" in capsys.readouterr().err
