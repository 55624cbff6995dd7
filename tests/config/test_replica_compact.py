"""Compaction of the replica log: bounded under many writes, and still nothing is lost."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcagen.config import ConfigStore
from dcagen.config.compact import Element, covered, decode_state, fold
from dcagen.config.replica import ReplicaLog
from dcagen.config.store import Record
from dcagen.config.values import ValueType
from tests.config.test_replica import meet, replica, view

TEAM = ("robot1", "robot2")


def acknowledge(*logs: ReplicaLog) -> None:
    """Every replica tells every other what it has (as ``ack/<name>`` does)."""
    for a in logs:
        for b in logs:
            if a is not b:
                b.acknowledge(a.store.host, a.state())


def write(store: ConfigStore, n: int, keys: int, tag: str) -> None:
    for i in range(n):
        with store.transaction(tag) as txn:
            txn.set(f"{tag}.k{i % keys}", i)
            txn.set("shared.speed", float(i))


def records(store: ConfigStore) -> set[tuple[str, str, int, str]]:
    return {(r.key, r.host, r.clock, r.text) for r in store.history()}


def test_a_state_vector_decodes_and_garbage_is_refused() -> None:
    from pycrdt import Array, Doc

    d = Doc()
    d.get("log", type=Array).append("x")
    assert decode_state(bytes(d.get_state())) == {d.client_id: 1}
    for bad in (b"", b"\x01\xff", b"\x01\x01\x01\x00"):
        with pytest.raises(ValueError):
            decode_state(bad)


def test_fold_keeps_the_winner_of_each_key_and_covered_needs_every_ack() -> None:
    r1 = Record("k", ValueType.INT, "1", "t", "w", "robot1", 5)
    r2 = Record("k", ValueType.INT, "2", "t", "w", "robot2", 5)
    r3 = Record("j", ValueType.INT, "3", "t", "w", "robot1", 9)
    assert fold([Element((r1, r3), (7, 0)), Element((r2,), (8, 0))]) == [r3, r2]
    e = Element((r1,), (7, 3))
    assert covered(e, [{7: 4}, {7: 9}])
    assert not covered(e, [{7: 4}, {7: 3}])  # one replica lacks it
    assert not covered(e, [{7: 4}, {}])
    assert not covered(Element((r1,)), [{7: 4}])  # an element without its id is kept


@pytest.mark.timeout(120)
def test_the_log_stays_bounded_under_many_writes(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    b, lb = replica(tmp_path, "robot2")
    sizes = []
    for _ in range(20):
        write(a, 20, 10, "robot1")
        write(b, 20, 10, "robot2")
        meet(la, lb)
        acknowledge(la, lb)
        assert la.compact(TEAM) > 0
        meet(la, lb)  # the snapshot and the deletions reach robot2
        sizes.append((len(la.log), len(la.missing(b"\x00")), len(lb.missing(b"\x00"))))
    # 800 transactions later the log holds the snapshot and the last round's tail, on both
    elements, size_a, size_b = sizes[-1]
    assert elements <= 1 + 40
    assert size_a <= 2 * sizes[4][1] and size_b <= 2 * sizes[4][2]
    written = sum(len(r.key) + len(r.text) + len(r.at) + len(r.who) for r in a.history())
    assert size_a * 5 < written  # what a log that kept every record would hold, at least
    rows = a._con.execute("SELECT COUNT(*) FROM replica_updates").fetchone()[0]
    assert rows <= 300
    assert view(a)[0] == view(b)[0]
    assert records(a) == records(b)  # no record lost from the history of the team
    # reopened, the compacted file gives the same log
    a.close()
    a2 = ConfigStore.open(tmp_path / "robot1.sqlite")
    la2 = ReplicaLog(a2)
    assert sorted(r.key for r in la2.records()) == sorted(r.key for r in la.records())


@pytest.mark.timeout(120)
def test_a_late_joiner_gets_the_snapshot_and_the_tail(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    b, lb = replica(tmp_path, "robot2")
    write(a, 100, 7, "robot1")
    write(b, 100, 7, "robot2")
    meet(la, lb)
    acknowledge(la, lb)
    assert la.compact(TEAM) >= 100
    write(b, 5, 7, "robot2")  # the tail
    meet(la, lb)
    c, lc = replica(tmp_path, "robot3")
    lc.apply(lb.missing(lc.state()))  # one round, from either member
    assert view(c)[0] == view(a)[0] == view(b)[0]
    assert c.get("shared.speed").value() == b.get("shared.speed").value()


@pytest.mark.timeout(120)
def test_a_healed_partition_converges_with_nothing_lost_after_compaction(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    b, lb = replica(tmp_path, "robot2")
    write(a, 50, 5, "robot1")
    meet(la, lb)
    acknowledge(la, lb)
    # partition: robot1 keeps writing and compacting with robot2's stale acknowledgement
    for _ in range(5):
        write(a, 30, 5, "robot1")
        la.compact(TEAM)
        write(b, 30, 5, "robot2")
    assert len(la.log) > 150  # nothing robot2 has not seen was folded
    meet(la, lb)  # heal
    acknowledge(la, lb)
    assert la.compact(TEAM) > 150
    meet(la, lb)
    assert view(a) == view(b)
    assert len(records(a)) == 50 * 2 + 5 * 30 * 2 + 5 * 30 * 2  # every record of both sides
    ra = a.set("shared.speed", -1.0)  # and the rule for concurrent writes still holds
    rb = b.set("shared.speed", -2.0)
    meet(la, lb)
    want = max(ra, rb, key=lambda r: r.order).value()
    assert a.get("shared.speed").value() == b.get("shared.speed").value() == want


def test_nothing_is_folded_while_a_member_has_not_acknowledged(tmp_path: Path) -> None:
    a, la = replica(tmp_path, "robot1")
    write(a, 10, 3, "robot1")
    assert la.compact(TEAM) == 0
    la.acknowledge("robot2", b"\x00")  # robot2 has nothing yet
    assert la.compact(TEAM) == 0
    la.acknowledge("robot2", b"garbage")  # ignored, the last good one stays
    assert la.acks["robot2"] == {}
