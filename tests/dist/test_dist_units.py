"""Fast tests without a network: request signing, the deployment file, the wire format, placement."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcagen.dist.auth import AuthError, Verifier, sign_request
from dcagen.dist.deploy import DeployError, parse_deploy
from dcagen.dist.run import NodeCommand, plan_nodes
from dcagen.dist.wire import WireError, decode, encode, key_chunk, path_of_chunk
from dcagen.runtime.messages import Ended, Init, Ready, Report, Start, Started, Stop, Stopped
from tests.dist.dist_helpers import CHAIN

KEY = bytes(range(32))


class FakeTime:
    def __init__(self, t: float) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def test_a_signed_request_verifies_once() -> None:
    clock = FakeTime(1000.0)
    v = Verifier(KEY, window=30, clock=clock)
    req = sign_request(KEY, "start", {"run": "r1"}, ts=1000.0)
    assert v.verify(req) == ("start", {"run": "r1"})
    with pytest.raises(AuthError, match="replayed"):
        v.verify(req)


@pytest.mark.parametrize(
    ("payload", "why"),
    [
        (b"not json", "malformed"),
        (json.dumps({"op": "ping", "body": {}}).encode(), "unauthenticated"),
        (sign_request(b"k" * 32, "ping", {}, ts=1000.0), "forged"),
        (sign_request(KEY, "ping", {}, ts=1000.0 - 31), "stale"),
        (sign_request(KEY, "ping", {}, ts=1000.0 + 31), "stale"),
    ],
)
def test_bad_requests_are_refused_with_the_reason(payload: bytes, why: str) -> None:
    with pytest.raises(AuthError, match=why):
        Verifier(KEY, clock=FakeTime(1000.0)).verify(payload)


def test_an_altered_request_is_forged() -> None:
    obj = json.loads(sign_request(KEY, "start", {"node": "a"}, ts=1000.0))
    obj["body"]["node"] = "b"
    with pytest.raises(AuthError, match="forged"):
        Verifier(KEY, clock=FakeTime(1000.0)).verify(json.dumps(obj).encode())


def test_an_executer_without_key_accepts_nothing() -> None:
    with pytest.raises(AuthError, match="no key"):
        Verifier(b"").verify(sign_request(KEY, "ping", {}))


def test_old_nonces_are_forgotten_but_old_requests_stay_stale() -> None:
    clock = FakeTime(1000.0)
    v = Verifier(KEY, window=30, clock=clock)
    req = sign_request(KEY, "ping", {}, ts=1000.0, nonce="n1")
    v.verify(req)
    clock.t = 1100.0
    with pytest.raises(AuthError, match="stale"):
        v.verify(req)
    assert "n1" not in v._seen  # pruned after two windows


@pytest.mark.parametrize(
    "msg",
    [Init("a.b"), Ready("a", 0, "why"), Start("a.b", 3, "[1, 2]"), Started("a"), Ended("a", 1, "null"),
     Stop("a"), Stopped("a", "n"), Report("a.b", 2, 0, "null", "boom")],
)  # fmt: skip
def test_wire_round_trip(msg: object) -> None:
    out, lc, _ = decode(encode(msg, 42))  # type: ignore[arg-type]
    assert out == msg and lc == 42


@pytest.mark.parametrize(
    "data",
    [b"{", b'{"t": "Eval", "f": {}}', b'{"t": "Init", "f": {"target": 3}}', b'{"t": "Init", "f": []}',
     b'{"t": "Start", "f": {"target": "a"}}'],
)  # fmt: skip
def test_wire_refuses_what_is_not_a_message(data: bytes) -> None:
    with pytest.raises(WireError):
        decode(data)


def test_key_chunks() -> None:
    assert key_chunk("main.a.b") == "main/a/b"
    assert path_of_chunk(key_chunk("main.a.b")) == "main.a.b"
    assert path_of_chunk(key_chunk("")) == ""


DEPLOY = """
system = "door"
lease_ms = 800
runner_host = "c3"
key = "{key}"
[hosts.c1]
listen = ["tcp/10.213.0.1:7447"]
[hosts.c3]
listen = ["tcp/10.213.0.3:7447"]
[alias]
"hostA" = "c1"
"""


def test_deploy_file_parses() -> None:
    cfg = parse_deploy(DEPLOY.format(key="ab" * 16))
    assert cfg.prefix == "dca/door" and cfg.lease_ms == 800 and cfg.key == bytes([0xAB]) * 16
    assert cfg.host_of("hostA") == "c1" and cfg.host_of("localhost") == "c3"
    router = cfg.router_config("c1")
    assert json.loads(router.get_json("connect/endpoints")) == ["tcp/10.213.0.3:7447"]
    assert json.loads(router.get_json("scouting/multicast/enabled")) is False
    assert json.loads(cfg.router_config("c3").get_json("connect/endpoints")) == []  # the star's hub
    assert json.loads(cfg.client_config("c1").get_json("connect/endpoints")) == ["tcp/10.213.0.1:7447"]
    with pytest.raises(DeployError, match=r'not among \[hosts\].*add \[hosts."c9"\]'):
        cfg.host_of("c9")


@pytest.mark.parametrize(
    ("text", "msg"),
    [
        ("system = 'x'", "no \\[hosts"),
        ("[hosts.a]\nlisten = ['10.0.0.1:7447']", "no Zenoh endpoint"),
        ("[hosts.a]\nlisten = []", "empty"),
        ("lease_ms = 5\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "lease_ms"),
        ("key = 'zz'\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "hex"),
        ("key = 'abcd'\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "at least 16"),
        ("placement = 'x'\n[hosts.a]\nlisten = ['tcp/127.0.0.1:1']", "placement"),
        ('[hosts."a b"]\nlisten = ["tcp/127.0.0.1:1"]', "host name"),
        ("[hosts.a\n", "not valid TOML"),
    ],
)
def test_deploy_file_errors_name_the_fix(text: str, msg: str) -> None:
    with pytest.raises(DeployError, match=msg):
        parse_deploy(text, path="d.toml")


def test_placement_and_argv(tmp_path: Path) -> None:
    from dcagen.dist.node import build_deployment

    dep = build_deployment(CHAIN, None)
    text = "placement = '{p}'\n" + "".join(f"[hosts.{h}]\nlisten = ['tcp/127.0.0.1:{i + 1}']\n"
                                           for i, h in enumerate(("hostA", "hostB", "hostC")))  # fmt: skip
    per_instance = plan_nodes(dep, parse_deploy(text.format(p="instance")))
    assert {n.node for n in per_instance} == {i.path for i in dep.instances} - {"main"}
    per_host = plan_nodes(dep, parse_deploy(text.format(p="host")))
    assert {n.host: set(n.instances) for n in per_host} == {
        "hostA": {"main.first"},
        "hostB": {"main.pipe", "main.pipe.src", "main.pipe.psink", "main.last"},
        "hostC": {"main.pipe.sink", "main.guard"},
    }
    argv = NodeCommand(per_host[0], "r1", "d.toml", CHAIN, "m", "main", 1.5, "/").argv(7)
    # the toolkit as installed: no working directory on sys.path at start-up, no PYTHONPATH
    assert argv[1:4] == ["-P", "-m", "dcagen.dist.node"] and all(isinstance(a, str) for a in argv)


def test_executer_refuses_to_start_without_a_key_or_with_an_unknown_host(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dcagen.dist.executer import executer_main

    d = tmp_path / "deploy.toml"
    d.write_text("[hosts.h]\nlisten = ['tcp/127.0.0.1:1']\n")
    assert executer_main(["--host", "h", "--deploy", str(d)]) == 2
    assert "needs the deployment key" in capsys.readouterr().err
    d.write_text(f"key = '{'ab' * 16}'\n[hosts.h]\nlisten = ['tcp/127.0.0.1:1']\n")
    assert executer_main(["--host", "other", "--deploy", str(d)]) == 2
    assert 'no [hosts."other"]' in capsys.readouterr().err
    assert executer_main(["--host", "h", "--deploy", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read the deployment file" in capsys.readouterr().err
