"""Attacks on the executers of a loopback deployment, each refused: fake replies, replays
after a restart, requester-chosen paths, malformed fields; the executer keeps serving."""

from __future__ import annotations

import json
import secrets
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

from dcagen.dist.auth import canonical, deploy_keys, load_private_key, sign_reply, sign_request
from dcagen.dist.executer import ExecuterClient, ExecuterError
from tests.dist.dist_helpers import CHAIN, HERE, loopback_deploy, processes_with_arg, user_env
from tests.dist.test_dist_executer import Cluster


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    c = Cluster(loopback_deploy(tmp_path, executer_keys=True, hosts=("hostA", "hostB")), user_env())
    yield c
    c.close()


@pytest.fixture
def client(cluster: Cluster) -> Iterator[ExecuterClient]:
    c = ExecuterClient(cluster.cfg)
    c.wait_executers(["hostB"])
    yield c
    c.close()


def _key(cluster: Cluster) -> Ed25519PrivateKey:
    return load_private_key(deploy_keys(str(cluster.deploy)).request_key)


def _start_body(**over: Any) -> dict[str, Any]:
    body: dict[str, Any] = {"run": "rattack1", "node": "main.first", "root": "main",
                            "instances": ["main.first"], "spec": CHAIN, "controllers": "dist_controllers",
                            "epoch": time.time()}  # fmt: skip
    body.update(over)
    return body


def test_a_fake_queryable_is_ignored_and_the_executer_answers(
    cluster: Cluster, client: ExecuterClient
) -> None:
    attacker = zenoh.open(cluster.cfg.client_config("hostB"))  # a plain client of hostB's router
    forged_key = Ed25519PrivateKey.generate()

    asked = threading.Event()

    def fake(q: zenoh.Query) -> None:
        asked.set()
        nonce = json.loads(q.payload.to_bytes())["nonce"] if q.payload is not None else ""
        q.reply(q.key_expr, json.dumps({"ok": True, "pid": 1}).encode())  # unsigned
        q.reply(q.key_expr, sign_reply(forged_key, "hostB", "t", nonce, answer={"ok": True, "pid": 1}))
        q.reply_err(b"refused: by the attacker")
        q.drop()

    q = attacker.declare_queryable("dca/t/exec/hostB", fake)
    exit_pub = "dca/t/exec/hostB/exit"
    try:
        # On a loaded machine the fake's declaration can take a while to reach the
        # requester's router: ask until the fake has been asked too.
        deadline = time.monotonic() + 10
        while True:
            answer = client.request("hostB", "ping", {})
            assert answer == {"ok": True, "host": "hostB"}
            if asked.is_set() or time.monotonic() > deadline:
                break
        assert asked.is_set(), "the fake queryable was never asked"
        assert len(client.ignored) >= 3, client.ignored  # the three fakes, none taken as the answer
        # a fake exit notice does not reach the runner's failures
        attacker.put(
            exit_pub, json.dumps({"run": "r1", "node": "main.a", "code": 9, "host": "hostB"}).encode()
        )
        time.sleep(0.3)
        assert client.exits == [] and any("exit notice" in w for w in client.ignored)
        # without the real executer, the fakes are no answer at all
        cluster.stop("hostB")
        client.ignored.clear()
        with pytest.raises(ExecuterError, match="no authentic answer"):
            client.request("hostB", "ping", {}, timeout=2.0)
    finally:
        q.undeclare()
        attacker.close()


def test_a_replay_is_refused_after_the_executer_restarts(cluster: Cluster, client: ExecuterClient) -> None:
    signed = sign_request(_key(cluster), "ping", {}, to="hostB", system="t")
    assert client.send_raw("hostB", signed)["ok"] is True
    cluster.stop("hostB")
    cluster.start("hostB")  # the same host configuration, the same state directory
    cluster.wait_ready("hostB")
    client.wait_executers(["hostB"])
    with pytest.raises(ExecuterError, match="refused: replayed"):
        client.send_raw("hostB", signed)
    assert client.request("hostB", "ping", {})["ok"] is True


@pytest.mark.parametrize(
    ("over", "why"),
    [
        ({"controllers": str(HERE / "dist_controllers.py")}, "not a module name"),  # a path
        ({"controllers": "os"}, "in none of the allowed directories"),
        ({"controllers": "tests.dist.dist_controllers"}, "in none of the allowed directories"),
        ({"spec": "/etc/passwd"}, "no .dca file or generated package inside the allowed"),
        (
            {"spec": str(HERE / ".." / ".." / "examples" / "door" / "door_opening_runnable.dca")},
            "inside the allowed",
        ),
        ({"cwd": "/"}, "unknown: cwd"),  # the node's directory is the executer's own
        ({"env": {"PYTHONPATH": "/tmp"}}, "unknown: env"),
        ({"instances": []}, "non-empty list"),
        ({"epoch": "now"}, "epoch"),
    ],
)
def test_a_start_with_what_the_host_does_not_allow_is_refused(
    cluster: Cluster, client: ExecuterClient, over: dict[str, Any], why: str
) -> None:
    with pytest.raises(ExecuterError, match=f"refused: .*{why}"):
        client.request("hostB", "start", _start_body(**over))
    assert processes_with_arg("rattack1") == []  # nothing was started


def test_malformed_fields_are_refused_logged_and_the_executer_keeps_serving(
    cluster: Cluster, client: ExecuterClient
) -> None:
    key = _key(cluster)
    good = json.loads(sign_request(key, "ping", {}, to="hostB", system="t"))

    def signed(obj: dict[str, Any]) -> bytes:
        """``obj`` correctly signed, with a nonce of its own (a requester's mistake, not a replay)."""
        body = {k: v for k, v in obj.items() if k != "sig"} | {
            "nonce": secrets.token_hex(16),
            "ts": time.time(),
        }
        return json.dumps({**body, "sig": key.sign(canonical(body)).hex()}).encode()

    cases: list[tuple[bytes, str]] = [
        (json.dumps({**good, "sig": "é" * 128}).encode(), "malformed: sig"),  # was a TypeError
        (
            json.dumps({**good, "ts": "NaN"}).encode().replace(b'"NaN"', b"NaN"),
            "malformed",
        ),  # passed as fresh
        (
            signed({**good, "op": "stop_run", "body": {"run": "r1", "grace": "abc"}}),
            "grace",
        ),  # was a ValueError
        (signed({**good, "op": "stop_run", "body": {"run": "r1", "grace": 1e9}}), "grace"),
        (signed({**good, "op": "reboot"}), "unknown operation"),
        (signed({**good, "body": {"x": 1}}), "unknown: x"),
        (b"\xff" * 10, "malformed"),
        (b"", "malformed"),
    ]
    for payload, why in cases:
        with pytest.raises(ExecuterError, match=f"refused: .*{why}"):
            client.send_raw("hostB", payload)
        assert client.request("hostB", "ping", {})["ok"] is True  # still serving
    logs = cluster.stop("hostB")
    assert logs.count("refused:") >= len(cases), logs
    assert "Traceback" not in logs, logs
