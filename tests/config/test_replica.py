"""Replicas converge: concurrent writes on both sides of a partition, no write lost, one rule."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dcagen.config import ConfigError, ConfigStore, ValueType
from dcagen.config.replica import ReplicaLog
from dcagen.config.replica_zenoh import ZenohReplica
from dcagen.config.store import Record


def replica(tmp: Path, name: str) -> tuple[ConfigStore, ReplicaLog]:
    store = ConfigStore.open(tmp / f"{name}.sqlite", create=True)
    store.claim_name(name)
    return store, ReplicaLog(store)


def meet(*logs: ReplicaLog) -> None:
    """Every pair exchanges what the other lacks (as the catch-up query does)."""
    for a in logs:
        for b in logs:
            if a is not b:
                b.apply(a.missing(b.state()))


def view(store: ConfigStore) -> tuple[list[tuple[str, str, str]], list[tuple[str, str, int, str]]]:
    entries = [(e.key, e.text, e.host) for e in store.entries()]
    history = sorted((r.key, r.host, r.clock, r.text) for r in store.history())
    return entries, history


@pytest.mark.timeout(60)
def test_concurrent_writes_on_both_sides_converge_and_nothing_is_lost(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    b, lb = replica(tmp_path, "robot2")
    a.set("door.force_limit", 60.0, who="setup")
    meet(la, lb)
    assert b.get("door.force_limit").value() == 60.0
    # partition: each side keeps working on its replica
    a.set("door.force_limit", 55.0, who="alice")
    b.set("door.force_limit", 65.0, who="bob")
    b.set("door.force_limit", 66.0, who="bob")
    with a.transaction("alice") as txn:
        txn.set("robot1.camera.exposure", 0.01)
        txn.set("door.speed", 0.1)
    with b.transaction("bob") as txn:
        txn.set("robot2.camera.exposure", 0.02)
        txn.set("door.speed", 0.2)
    # heal
    meet(la, lb)
    assert view(a) == view(b)
    seen = sorted((r.who, r.value()) for r in a.history("door.force_limit"))
    assert seen == [("alice", 55.0), ("bob", 65.0), ("bob", 66.0), ("setup", 60.0)]
    # the rule: per key, the greatest (clock, host) wins, on every replica
    for key in ("door.force_limit", "door.speed"):
        hist = a.history(key)
        winner = max(hist, key=lambda r: r.order)
        assert a.get(key).text == b.get(key).text == winner.text
    meet(la, lb)  # meeting again changes nothing
    assert view(a) == view(b)


def test_the_order_updates_arrive_in_does_not_matter(tmp_path: Path) -> None:
    stores = [replica(tmp_path, f"r{i}") for i in range(3)]
    blobs: list[tuple[int, bytes]] = []
    for i, (s, log) in enumerate(stores):
        for k in range(3):
            s.set("shared.value", i * 10 + k)
            blobs.append((i, log.outbox.pop()))
    for j, (_, log) in enumerate(stores):
        mine = [b for i, b in blobs if i != j]
        for blob in reversed(mine) if j % 2 else mine:
            log.apply(blob)
    views = [view(s) for s, _ in stores]
    assert views[0] == views[1] == views[2]
    assert len(views[0][1]) == 9


def test_a_replica_keeps_its_log_across_a_restart(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    b, lb = replica(tmp_path, "robot2")
    a.set("door.force_limit", 60.0)
    meet(la, lb)
    b.set("door.speed", 0.3)
    a.close()
    a = ConfigStore.open(tmp_path / "robot1.sqlite")
    assert a.host == "robot1" and a.replicated
    la = ReplicaLog(a)
    meet(la, lb)
    assert view(a) == view(b) and a.get("door.speed").value() == 0.3


def test_a_store_that_was_used_alone_brings_its_history_into_the_team(tmp_path: Path) -> None:
    solo = ConfigStore.open(tmp_path / "solo.sqlite", create=True, host="robot9")
    solo.set("door.force_limit", 61.0)
    solo.set("door.force_limit", 62.0)
    b, lb = replica(tmp_path, "robot2")
    meet(ReplicaLog(solo), lb)
    assert [r.value() for r in b.history("door.force_limit")] == [61.0, 62.0]


def test_a_database_is_one_replica_for_good(tmp_path: Path) -> None:
    a, _ = replica(tmp_path, "robot1")
    with pytest.raises(ConfigError, match=r"this database is the replica 'robot1', not 'robot2'"):
        a.claim_name("robot2")


def test_a_malformed_update_changes_nothing(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    a.set("door.force_limit", 60.0)
    before = view(a)
    assert la.apply(b"\x01\x02garbage") == []  # refused, never raised into a callback
    assert "a malformed update" in la.refused[-1]
    assert view(a) == before
    a.set("door.force_limit", 61.0)  # the log, rebuilt from the file, goes on
    assert [r.value() for r in la.records()] == [60.0, 61.0]


def test_another_process_writing_to_a_replicated_database_is_logged_and_sent(tmp_path: Path) -> None:
    _, la = replica(tmp_path, "robot1")
    db = str(tmp_path / "robot1.sqlite")
    r = subprocess.run(
        [sys.executable, "-m", "dcacli", "config", "set", "door.force_limit", "70", "--db", db,
         "--who", "ops"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert la.poll_file() == 1 and len(la.outbox) == 1
    b, lb = replica(tmp_path, "robot2")
    lb.apply(la.outbox.pop())
    got = b.get("door.force_limit")
    assert (got.value(), got.who, got.host, got.type) == (70, "ops", "robot1", ValueType.INT)


def _peer(listen: int, connect: list[int]) -> object:
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{listen}"]))
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _until(cond: object, within: float = 10.0) -> float:
    t0 = time.monotonic()
    while not cond():  # type: ignore[operator]
        if time.monotonic() - t0 > within:
            raise AssertionError("not within the time allowed")
        time.sleep(0.005)
    return time.monotonic() - t0


@pytest.mark.timeout(60)
def test_over_zenoh_a_write_is_seen_and_a_late_joiner_catches_up(tmp_path: Path) -> None:
    from tests.dist.dist_helpers import free_port

    pa, pb = free_port(), free_port()
    a = ConfigStore.open(tmp_path / "a.sqlite", create=True, host="robot1")
    with a.transaction("alice") as txn:
        for i in range(100):
            txn.set(f"robot1.joint{i}.gain", float(i))
    sa = _peer(pa, [])
    ra = ZenohReplica(a, sa, name="robot1", system="t", sync_period=0.3)
    b = ConfigStore.open(tmp_path / "b.sqlite", create=True, host="robot2")
    sb = _peer(pb, [pa])
    try:
        rb = ZenohReplica(b, sb, name="robot2", system="t", sync_period=0.3)
        _until(lambda: len(b.entries()) == 100)  # the late joiner caught up
        a.set("door.force_limit", 51.0)
        _until(lambda: (e := b.lookup("door.force_limit")) is not None and e.value() == 51.0)
        b.set("door.force_limit", 52.0)
        _until(lambda: a.get("door.force_limit").value() == 52.0)
        assert view(a) == view(b)
        rb.close()
        ra.close()
    finally:
        sb.close()  # type: ignore[attr-defined]
        sa.close()  # type: ignore[attr-defined]


def test_records_carry_what_the_rule_needs() -> None:
    r1 = Record("k", ValueType.INT, "1", "t", "w", "robot1", 5)
    r2 = Record("k", ValueType.INT, "2", "t", "w", "robot2", 5)
    assert max(r1, r2, key=lambda r: r.order) is r2  # equal clocks: the greater host name
