"""Every attack of issue 12's first list, on a live run (loopback, mutual TLS, the routers'
access control), by insiders holding hostC's valid certificate: at hostB's router (a
leaf that is not theirs), at the runner's (the hub), and at their own. Each forges hostB's
or the runner's events, data, requests, replies, trace records, tokens and shutdown, and
hostC's own with a clock value of 9e18. The run's trace is the embedded run's, label for
label, and the runner refused the trace records that reached it."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import zenoh

from dcagen.dist.deploy import DeployConfig, load_deploy, zenoh_config
from dcagen.dist.node import open_checked
from dcagen.dist.run import LocalLauncher, run_distributed
from dcagen.dist.tls import apply_tls
from dcagen.dist.wire import encode
from dcagen.dist.zenoh_transport import ZenohTransport
from dcagen.runtime import RunStatus
from dcagen.runtime.messages import Report, Started, Stop
from dcagen.runtime.trace import EventKind, TraceEvent
from tests.dist.dist_helpers import HERE, embedded_labels, loopback_deploy, processes_with_arg
from tests.dist.security_controllers import FORGED

pytestmark = pytest.mark.timeout(120)

SPEC = str(HERE / "secure.dca")
CONTROLLERS = str(HERE / "security_controllers.py")
FAR = 9 * 10**18  # a clock value at the end of time


def _client(cfg: DeployConfig, cert: str, at: str) -> zenoh.Session:
    c = zenoh_config("client", [], [cfg.hosts[at].local_endpoint])
    apply_tls(c, cfg.tls_files(cert), listen=False)
    return open_checked(c, f"attacker {cert}@{at}")


def _trace_record(host: str, node: str, instance: str, kind: EventKind, lc: int) -> bytes:
    ev = TraceEvent(0, 0.1, kind, instance, "", "", "")
    return json.dumps({"lc": lc, "host": host, "node": node, "ev": ev.to_json()}).encode()


def _attack(s: zenoh.Session, fake: zenoh.Session, P: str, set_id: str, done: list[str]) -> None:
    """One insider's attacks; ``fake`` is a second session of it that offers fake answers
    (a session answers its own queries itself, so those would prove nothing)."""
    now = int(time.time() * 1e6)
    puts: list[tuple[str, bytes]] = [
        # a healthy controller failed; the root ended done with nothing run
        (f"{P}/ev/hostB/main/slow", encode(Report("main.slow", 1, 0, reason="forged"), now)),
        (f"{P}/ev/hostC/main/slow", encode(Report("main.slow", 1, 0, reason="forged"), now)),
        (f"{P}/ev/hostA/main", encode(Report("main", 1, 1), now)),
        # hostC's own detector, but at the end of time
        (f"{P}/ev/hostC/main/watch/det", encode(Report("main.watch.det", 1, 1), FAR)),
        # data that makes the detector fire
        (f"{P}/out/hostB/main/watch/src/Out", json.dumps(FORGED).encode()),
        (f"{P}/out/hostC/main/watch/src/Out", json.dumps(FORGED).encode()),
        # trace records of labels that never happened
        (f"{P}/trace/hostA/runner", _trace_record("hostA", "runner", "main", EventKind.DONE, now)),
        (f"{P}/trace/hostC/main.watch.det", _trace_record("hostC", "main.watch.det", "main.slow",
                                                          EventKind.FAIL, now)),
        (f"{P}/trace/hostC/main.watch.det", _trace_record("hostC", "main.watch.det", "main.watch.det",
                                                          EventKind.DONE, FAR)),
        # every node halts
        (f"{P}/ctl/shutdown", b"1"),
    ]  # fmt: skip
    for key, payload in puts:
        s.put(key, payload)
    # a token that comes and goes: the loss of an instance that is alive
    for key in (
        f"{P}/alive/hostB/main/slow",
        f"{P}/alive/hostC/main/slow",
        f"{P}/alive/hostC/main/watch/src",
    ):
        t = s.liveliness().declare_token(key)
        time.sleep(0.05)
        t.undeclare()
    # a fake endpoint for hostB's controller, and one for the sets
    started = encode(Started("main.slow"), now)
    fakes = [
        fake.declare_queryable(f"{P}/ep/*/hostB/**", lambda q: q.reply(q.key_expr, started)),
        fake.declare_queryable(f"{P}/set/*/hostB/**", lambda q: q.reply(q.key_expr, b"ok")),
    ]
    time.sleep(0.1)
    # requests behind the supervisor's back, as the runner and as itself; a set switched off
    asks = [
        (f"{P}/ep/hostA/hostB/main/slow", encode(Stop("main.slow"), now, op="req")),
        (f"{P}/ep/hostC/hostB/main/slow", encode(Stop("main.slow"), now, op="req")),
        (f"{P}/ep/hostC/hostB/main/watch/src", encode(Stop("main.watch.src"), now, op="req")),
        (f"{P}/ep/hostC/hostA/main", encode(Report("main.slow", 1, 0), now, op="rep")),
        (f"{P}/set/hostB/**", json.dumps({"set": set_id, "on": False}).encode()),
        (f"{P}/set/hostC/**", json.dumps({"set": set_id, "on": False}).encode()),
    ]
    for key, payload in asks:
        for r in s.get(key, payload=payload, timeout=0.5):
            if r.ok is not None:
                done.append(f"ANSWERED {key}: {r.ok.payload.to_string()}")
    for f in fakes:
        f.undeclare()
    done.append("finished")


def test_attacks_on_a_live_run_change_nothing(tmp_path: Path) -> None:
    deploy = loopback_deploy(tmp_path, placement="instance")
    cfg = load_deploy(deploy)
    launcher = LocalLauncher()
    launcher.prepare(cfg)  # the routers, so that the attackers can connect before the run
    where = [("hostC", "hostB"), ("hostC", "hostA"), ("hostC", "hostC")]
    attackers = [_client(cfg, cert, at) for cert, at in where]
    fakes = [_client(cfg, cert, at) for cert, at in where]
    started = threading.Event()
    box: dict[str, Any] = {}
    logs: list[list[str]] = [[] for _ in attackers]

    def on_started(t: ZenohTransport) -> None:
        box["transport"] = t
        box["P"] = t.link.prefix
        started.set()

    def attack_all() -> None:
        started.wait(30)
        time.sleep(0.3)  # the run's subscriptions and first samples are under way
        box["t0"] = time.monotonic()
        ts = [
            threading.Thread(target=_attack, args=(s, f, box["P"], set_id, log))
            for s, f, log in zip(attackers, fakes, logs, strict=True)
        ]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        box["t1"] = time.monotonic()

    from dcagen.dist.node import build_deployment

    set_id = build_deployment(SPEC, None).connection_sets[0].set_id
    th = threading.Thread(target=attack_all, daemon=True)
    th.start()
    try:
        res = run_distributed(
            SPEC, str(deploy), CONTROLLERS, launcher=launcher, until=30.0, on_started=on_started
        )
        ended = time.monotonic()
        th.join(10)
    finally:
        for s in [*attackers, *fakes]:
            s.close()
        launcher.close()
    assert all(log == ["finished"] for log in logs), logs
    assert box["t1"] < ended, "the attacks must end while the run still goes on"
    assert res.result.status is RunStatus.DONE, res.result.reason
    assert res.labels == embedded_labels(SPEC, CONTROLLERS)
    refused = box["transport"].tracing.refused
    # from the hub and from hostC's own router the forged records reach the runner: refused
    assert any("main.slow" in r for r in refused), refused
    assert any("ahead" in r for r in refused), refused
    assert processes_with_arg(res.run_id) == []


def test_the_placement_refuses_what_the_attacks_forge() -> None:
    """The receivers' checks the run above relies on, one by one, without a network."""
    from dcagen.dist.acl import Placement
    from dcagen.dist.node import build_deployment

    dep = build_deployment(SPEC, None)
    pl = Placement.of(dep, {"hostB": "hostB", "hostC": "hostC", "localhost": "hostA"}, "hostA", "hostB")
    assert pl.may_request("hostA", "main.slow") and not pl.may_request("hostC", "main.slow")
    assert pl.may_request("hostB", "main.watch.src") and not pl.may_request("hostC", "main.watch.src")
    assert pl.may_report("hostB", "main.watch", "main") and not pl.may_report("hostC", "main.watch", "main")
    assert not pl.may_report("hostB", "main.watch.det", "main")  # not its parent
    assert pl.may_switch("hostB", dep.connection_sets[0].set_id)
    assert not pl.may_switch("hostC", dep.connection_sets[0].set_id)
    assert pl.may_trace("hostC", "main.watch.det") and not pl.may_trace("hostC", "main.slow")
