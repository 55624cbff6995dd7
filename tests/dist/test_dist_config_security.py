"""Replication on a deployment's secured routers (loopback, mutual TLS, the routers' access
control, signed records): replicas of hostA and hostB keep in step, and an insider holding
hostC's valid certificate cannot forge hostB's configuration updates — not on hostB's keys
(the routers drop them, at hostB's router and at the hub), not inside hostC's own updates or
its own catch-up answers (the replicas check every record's signature, whoever relays it), not
as hostB's acknowledgements — nor delete log elements; a genuine record it relays gets in."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from dcagen.config import ConfigStore
from dcagen.config.replica import ReplicaLog
from dcagen.config.replica_zenoh import ZenohReplica
from dcagen.config.signing import Signing
from dcagen.dist.deploy import DeployConfig, load_deploy, zenoh_config
from dcagen.dist.node import open_checked
from dcagen.dist.run import LocalLauncher
from dcagen.dist.tls import apply_tls
from tests.dist.dist_helpers import SLACK_S, loopback_deploy

pytestmark = pytest.mark.timeout(120)

HOSTS = ("hostA", "hostB", "hostC")


def _until(cond: Any, within: float = 5.0 + SLACK_S) -> None:
    deadline = time.monotonic() + within
    while not cond():
        assert time.monotonic() < deadline, "not within the time allowed"
        time.sleep(0.02)


def _client(cfg: DeployConfig, cert: str, at: str) -> zenoh.Session:
    c = zenoh_config("client", [], [cfg.hosts[at].local_endpoint])
    apply_tls(c, cfg.tls_files(cert), listen=False)
    return open_checked(c, f"attacker {cert}@{at}")


def _signing(cfg: DeployConfig, host: str) -> Signing:
    f = cfg.tls_files(host)
    return Signing.from_files(host, ca=f.ca, cert=f.cert, key=f.key, team=list(cfg.hosts))


def _update_as(tmp: Path, cfg: DeployConfig, name: str, value: float, key: str = "hostC") -> bytes:
    """A well-formed update of replica ``name`` setting door.force_limit, signed with ``key``'s
    key (hostC's: all the insider has), made off the team."""
    store = ConfigStore.open(tmp / f"forge-{name}-{value}.sqlite", create=True)
    store.claim_name(name)
    log = ReplicaLog(store, _signing(cfg, key))
    log.outbox.clear()
    store.set("door.force_limit", value, who="mallory")
    (blob,) = log.outbox
    store.close()
    return blob


class Team:
    """The deployment's routers in this process, and the replicas of hostA and hostB on them."""

    def __init__(self, tmp: Path) -> None:
        self.cfg = load_deploy(loopback_deploy(tmp, hosts=HOSTS))
        self.launcher = LocalLauncher()
        self.launcher.prepare(self.cfg)
        self.sessions: list[zenoh.Session] = []
        self.replicas: dict[str, ZenohReplica] = {}
        self.stores: dict[str, ConfigStore] = {}
        for h in ("hostA", "hostB"):
            store = ConfigStore.open(tmp / f"{h}.sqlite", create=True)
            store.claim_name(h)
            s = open_checked(self.cfg.client_config(h), f"replica {h}")
            self.sessions.append(s)
            self.stores[h] = store
            self.replicas[h] = ZenohReplica(
                store, s, name=h, system=self.cfg.system, sync_period=0.2, team=list(self.cfg.hosts),
                signing=_signing(self.cfg, h),
            )  # fmt: skip

    def value(self, host: str) -> object:
        e = self.stores[host].lookup("door.force_limit")
        return None if e is None else e.value()

    def close(self) -> None:
        for r in self.replicas.values():
            r.close()
        for s in self.sessions:
            s.close()
        self.launcher.close()


@pytest.fixture
def team(tmp_path: Path) -> Iterator[Team]:
    t = Team(tmp_path)
    try:
        yield t
    finally:
        t.close()


def test_replicas_share_the_secured_routers(team: Team) -> None:
    team.stores["hostB"].set("door.force_limit", 61.0)
    _until(lambda: team.value("hostA") == 61.0)
    team.stores["hostA"].set("door.force_limit", 62.0)
    _until(lambda: team.value("hostB") == 62.0)
    _until(lambda: "hostB" in team.replicas["hostA"].log.acks)  # acknowledgements pass too


def test_an_insider_with_hostc_certificate_cannot_forge_hostb_config(team: Team, tmp_path: Path) -> None:
    cfg, P = team.cfg, f"dca/{team.cfg.system}/config"
    forged = _update_as(tmp_path, cfg, "hostB", 666.0)
    team.stores["hostB"].set("door.force_limit", 50.0)
    _until(lambda: team.value("hostA") == 50.0)
    ra = team.replicas["hostA"]
    good_ack = dict(ra.log.acks.get("hostB", {}))
    attackers = [_client(cfg, "hostC", "hostB"), _client(cfg, "hostC", "hostA")]
    fakes = [_client(cfg, "hostC", "hostB"), _client(cfg, "hostC", "hostA")]
    kept: list[Any] = []
    try:
        for s, fake in zip(attackers, fakes, strict=True):
            s.put(f"{P}/update/hostB", forged)  # hostB's key: the routers drop it
            s.put(f"{P}/ack/hostB", b"\x01\x01\xff\xff\xff\xff\x0f")  # "hostB has everything"
            kept.append(s.liveliness().declare_token(f"{P}/member/hostB"))
            kept.append(
                fake.declare_queryable(f"{P}/state/hostB", lambda q: q.reply(f"{P}/state/hostB", forged))
            )
        # hostC's key, hostB's record, at the hub (which forwards hostC's keys to the leaves)
        attackers[1].put(f"{P}/update/hostC", forged)
        rb = team.replicas["hostB"]
        _until(lambda: ra.log.refused and rb.log.refused)
        assert "written on hostB, not hostC" in ra.log.refused[0]
        assert team.replicas["hostA"].sync(timeout=1.0) >= 0  # the fake answers never arrive
        own = _update_as(tmp_path, cfg, "hostC", 7.0)  # hostC's own, genuine write: it may make that one
        attackers[1].put(f"{P}/update/hostC", own)  # the control: it gets in
        _until(lambda: team.value("hostA") == 7.0 and team.value("hostB") == 7.0)
        team.stores["hostB"].set("door.force_limit", 51.0)  # and hostB's own still do
        _until(lambda: team.value("hostA") == 51.0)
        time.sleep(0.5)
    finally:
        for k in kept:
            k.undeclare()
        for s in attackers + fakes:
            s.close()
    for h in ("hostA", "hostB"):
        values = [r.value() for r in team.stores[h].history("door.force_limit")]
        assert 666.0 not in values and 7.0 in values and values[-1] == 51.0
    assert all(v < 2**32 - 1 for v in ra.log.acks["hostB"].values())
    assert set(ra.log.acks["hostB"]) >= set(good_ack)


def test_an_insider_answering_catch_up_can_relay_but_not_forge_or_delete(team: Team, tmp_path: Path) -> None:
    cfg, P = team.cfg, f"dca/{team.cfg.system}/config"
    ra, rb = team.replicas["hostA"], team.replicas["hostB"]
    team.stores["hostB"].set("door.force_limit", 50.0)
    team.stores["hostB"].set("door.speed", 0.5)
    _until(lambda: team.value("hostA") == 50.0 and len(ra.log.log) == len(rb.log.log))
    # mallory's copy of the team's log (hostC's key, as hostC), all of it deleted
    mstore = ConfigStore.open(tmp_path / "mallory.sqlite", create=True)
    mstore.claim_name("hostC")
    mlog = ReplicaLog(mstore, _signing(cfg, "hostC"))
    mlog.apply(ra.log.missing(b"\x00"))
    with mlog.doc.transaction():
        del mlog.log[0 : len(mlog.log)]
    # made once, before any query: every replica's sync asks state/* (hostB's too), and an
    # answer made in the callback (a store, a signature) can miss a loaded machine's sync timeout
    forged = _update_as(tmp_path, cfg, "hostB", 666.0)
    answers = {
        "a record it says hostB wrote": lambda q: forged,
        "a deletion": lambda q: mlog.missing(q.payload.to_bytes()),
    }
    log_before = len(ra.log.log)
    for what, answer in answers.items():
        s = _client(cfg, "hostC", "hostA")
        q = s.declare_queryable(f"{P}/state/hostC", lambda q, a=answer: q.reply(f"{P}/state/hostC", a(q)))
        try:
            n = len(ra.log.refused)
            _until(lambda n=n: len(ra.log.refused) > n)  # the next sync asks, and refuses it
        finally:
            q.undeclare()
            s.close()
        assert team.value("hostA") == 50.0 and len(ra.log.log) == log_before, what
    assert "written on hostB, signed by hostC" in " ".join(ra.log.refused)
    assert "no snapshot holds" in " ".join(ra.log.refused)
    # a genuine record of hostB's that hostA lacks, relayed by hostC: it gets in
    genuine = _update_as(tmp_path, cfg, "hostB", 52.0, key="hostB")
    s = _client(cfg, "hostC", "hostA")
    q = s.declare_queryable(f"{P}/state/hostC", lambda q: q.reply(f"{P}/state/hostC", genuine))
    try:
        _until(lambda: team.value("hostA") == 52.0)
    finally:
        q.undeclare()
        s.close()
    for h in ("hostA", "hostB"):
        _until(lambda h=h: team.value(h) == 52.0)
        assert 666.0 not in [r.value() for r in team.stores[h].history("door.force_limit")]
    mstore.close()


def test_dca_config_replicate_on_the_deployment(team: Team, tmp_path: Path) -> None:
    import subprocess
    import sys

    from tests.dist.dist_helpers import user_env

    db = tmp_path / "hostC.sqlite"
    with ConfigStore.open(db, create=True) as s:
        s.set("door.force_limit", 33.0)
    p = subprocess.Popen(
        [sys.executable, "-m", "dcacli", "config", "replicate", "--deploy", str(team.cfg.path),
         "--host", "hostC", "--db", str(db), "--sync-period", "0.2", "--for", "60"],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=user_env(),
    )  # fmt: skip
    try:
        assert p.stderr is not None
        line = p.stderr.readline()
        assert "replica hostC of dca/t/config is in step" in line, line + p.stderr.read()
        _until(lambda: team.value("hostA") == 33.0 and team.value("hostB") == 33.0)
        team.stores["hostA"].set("door.force_limit", 34.0)

        def seen_on_c() -> bool:
            with ConfigStore.open(db) as s:
                return s.get("door.force_limit").value() == 34.0

        _until(seen_on_c)
        # another process on hostC writes: the file says how its replica signs, so it signs too
        subprocess.run(
            [sys.executable, "-m", "dcacli", "config", "set", "door.force_limit", "35", "--db", str(db)],
            check=True, capture_output=True, env=user_env(), timeout=60,
        )  # fmt: skip
        _until(lambda: team.value("hostA") == 35.0)
        assert not team.replicas["hostA"].log.refused
    finally:
        p.terminate()
        p.wait(timeout=20)
    with ConfigStore.open(db) as s:
        assert s.host == "hostC"  # named after its host for good
    bad = subprocess.run(
        [sys.executable, "-m", "dcacli", "config", "replicate", "--deploy", str(team.cfg.path),
         "--host", "hostC", "--name", "robot9", "--db", str(db)],
        capture_output=True, text=True, env=user_env(),
    )  # fmt: skip
    assert bad.returncode == 2 and "a deployed replica is named after its host (hostC)" in bad.stderr
