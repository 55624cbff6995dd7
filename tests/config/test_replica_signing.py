"""Signed replica logs: a host with a valid certificate (robot3, "mallory") cannot relay
records it claims another host wrote, tamper with them, or delete log elements; genuine
records relayed by anyone, and snapshots of them, are taken in."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcagen.config import ConfigStore
from dcagen.config.compact import from_json, to_json
from dcagen.config.replica import ReplicaLog
from dcagen.config.signing import Signer, Signing, Verifier
from dcagen.dist import keys
from tests.config.test_replica import meet, view
from tests.config.test_replica_compact import acknowledge, records, write

TEAM = ("robot1", "robot2", "robot3")


@pytest.fixture(scope="module")
def keydir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("keys")
    keys.init_ca(d)
    for h in TEAM:
        keys.issue(d, h)
    return d


def signing(keydir: Path, name: str, team: tuple[str, ...] | None = TEAM) -> Signing:
    return Signing.from_files(
        name, ca=keydir / "ca.crt", cert=keydir / f"{name}.crt", key=keydir / f"{name}.key", team=team
    )


def replica(tmp: Path, name: str, keydir: Path | None) -> tuple[ConfigStore, ReplicaLog]:
    store = ConfigStore.open(tmp / f"{name}.sqlite", create=True)
    store.claim_name(name)
    return store, ReplicaLog(store, signing(keydir, name) if keydir else None)


def forged(tmp: Path, keydir: Path, claims: str, value: float, signer: Signer | None = None) -> bytes:
    """An update whose element says ``claims`` wrote door.force_limit = ``value``, made by
    mallory (robot3's key) in a store of her own named ``claims``."""
    store = ConfigStore.open(tmp / f"forge-{claims}-{value}.sqlite", create=True)
    store.claim_name(claims)
    s = signing(keydir, "robot3")
    log = ReplicaLog(store, Signing(signer or s.signer, s.verifier))
    log.outbox.clear()
    store.set("door.force_limit", value, who="mallory")
    (blob,) = log.outbox
    store.close()
    return blob


def test_signed_replicas_converge_and_a_relayed_record_is_accepted(tmp_path: Path, keydir: Path) -> None:
    a, la = replica(tmp_path, "robot1", keydir)
    b, lb = replica(tmp_path, "robot2", keydir)
    c, lc = replica(tmp_path, "robot3", keydir)
    a.set("door.force_limit", 60.0, who="alice")
    b.set("door.speed", 0.2, who="bob")
    meet(la, lb)
    assert lc.apply(lb.missing(lc.state()))  # robot1's record, relayed by robot2: it holds
    a.set("door.force_limit", 55.0, who="alice")  # a partition: both sides write
    b.set("door.force_limit", 65.0, who="bob")
    meet(la, lb, lc)
    assert view(a) == view(b) == view(c)
    assert not (la.refused or lb.refused or lc.refused)
    element = from_json(la.log[-1])
    assert element.by and element.seal and len(element.proofs) == len(element.records)


def test_records_claimed_for_another_host_are_refused_and_nothing_changes(
    tmp_path: Path, keydir: Path
) -> None:
    a, la = replica(tmp_path, "robot1", keydir)
    b, lb = replica(tmp_path, "robot2", keydir)
    a.set("door.force_limit", 60.0)
    meet(la, lb)
    before = view(b), len(lb.log)
    # robot3's key, robot1's name on the records
    lb.apply(forged(tmp_path, keydir, "robot1", 666.0))
    assert "written on robot1, signed by robot3" in lb.refused[-1]
    # robot3's certificate offered as robot1's
    liar = signing(keydir, "robot3").signer
    liar.name = "robot1"
    lb.apply(forged(tmp_path, keydir, "robot1", 667.0, liar))
    assert "the certificate offered for robot1 is robot3's" in lb.refused[-1]
    # a certificate of another CA, for "robot1"
    other = tmp_path / "other-ca"
    keys.init_ca(other)
    keys.issue(other, "robot1")
    rogue = Signer.from_files("robot1", other / "robot1.crt", other / "robot1.key")
    lb.apply(forged(tmp_path, keydir, "robot1", 668.0, rogue))
    assert "not issued by this CA" in lb.refused[-1]
    # an unsigned element (a replica without keys)
    lb.apply(forged_unsigned(tmp_path, "robot1", 669.0))
    assert "an unsigned element" in lb.refused[-1]
    assert (view(b), len(lb.log)) == before
    b.set("door.speed", 0.3)  # the replica goes on
    meet(la, lb)
    assert view(a) == view(b)


def forged_unsigned(tmp: Path, claims: str, value: float) -> bytes:
    store = ConfigStore.open(tmp / f"plain-{claims}-{value}.sqlite", create=True)
    store.claim_name(claims)
    log = ReplicaLog(store)
    log.outbox.clear()
    store.set("door.force_limit", value)
    (blob,) = log.outbox
    store.close()
    return blob


def test_a_tampered_relay_is_refused_and_a_genuine_one_in_a_snapshot_is_taken(
    tmp_path: Path, keydir: Path
) -> None:
    from pycrdt import Array, Doc

    a, la = replica(tmp_path, "robot1", keydir)
    a.set("door.force_limit", 60.0, who="alice")
    genuine = from_json(la.log[-1])
    mallory = signing(keydir, "robot3").signer
    certs = dict(genuine.certs)

    def relayed(text: str) -> bytes:
        d = Doc()
        d.get("log", type=Array).append(text)
        return bytes(d.get_update())

    b, lb = replica(tmp_path, "robot2", keydir)
    # the value changed under robot1's signatures
    body = json.loads(la.log[-1])
    body["r"][0][2] = "666.0"
    lb.apply(relayed(json.dumps(body)))
    assert "seal is not robot1's" in lb.refused[-1]
    # robot1's genuine record in an ordinary element of robot3's
    r, p = genuine.records[0], genuine.proofs[0]
    lb.apply(relayed(to_json([r], (1, 0), signer=mallory, proofs=[p], certs=certs)))
    assert "signed by robot1 in an element of robot3" in lb.refused[-1]
    # ... with its value changed, in a snapshot of robot3's
    bad = type(r)(r.key, r.type, "666.0", r.at, r.who, r.host, r.clock, r.txn)
    lb.apply(relayed(to_json([bad], (1, 0), snapshot=True, signer=mallory, proofs=[p], certs=certs)))
    assert "whose signature is not robot1's" in lb.refused[-1]
    assert b.lookup("door.force_limit") is None and len(lb.log) == 0
    # the genuine record relayed in robot3's snapshot: it is robot1's, and it holds
    assert lb.apply(relayed(to_json([r], (1, 0), snapshot=True, signer=mallory, proofs=[p], certs=certs)))
    assert b.get("door.force_limit").value() == 60.0 and b.get("door.force_limit").who == "alice"


def test_a_deletion_no_snapshot_accounts_for_is_refused(tmp_path: Path, keydir: Path) -> None:
    a, la = replica(tmp_path, "robot1", keydir)
    _, lb = replica(tmp_path, "robot2", keydir)
    _, lc = replica(tmp_path, "robot3", keydir)
    a.set("door.force_limit", 60.0)
    a.set("door.speed", 0.1)
    meet(la, lb, lc)
    state = lb.state()
    with lc.doc.transaction():  # mallory deletes robot1's elements from her log
        del lc.log[0 : len(lc.log)]
    lb.apply(lc.missing(state))
    assert "no snapshot holds" in lb.refused[-1]
    assert len(lb.log) == len(la.log) and {r.key for r in lb.records()} == {"door.force_limit", "door.speed"}


def test_compaction_signed_by_the_leader_reaches_the_team_and_a_late_joiner(
    tmp_path: Path, keydir: Path
) -> None:
    a, la = replica(tmp_path, "robot1", keydir)
    b, lb = replica(tmp_path, "robot2", keydir)
    write(a, 30, 5, "robot1")
    write(b, 30, 5, "robot2")
    meet(la, lb)
    acknowledge(la, lb)
    assert la.compact(("robot1", "robot2")) >= 60
    snap = from_json(la.log[-1])
    assert snap.snapshot and snap.by == "robot1" and {p.signer for p in snap.proofs} == {"robot1", "robot2"}
    meet(la, lb)  # the deletions, with the snapshot that accounts for them
    assert not lb.refused and len(lb.log) == len(la.log)
    c, lc = replica(tmp_path, "robot3", keydir)
    assert lc.apply(lb.missing(lc.state()))  # one round, from a peer that did not fold it
    assert not lc.refused and view(c)[0] == view(a)[0] == view(b)[0]
    assert records(a) == records(b)


def test_without_keys_the_embedded_log_is_unsigned_and_a_signing_replica_refuses_it(
    tmp_path: Path, keydir: Path
) -> None:
    a, la = replica(tmp_path, "robot1", None)
    a.set("door.force_limit", 60.0)
    assert not from_json(la.log[-1]).seal
    b, lb = replica(tmp_path, "robot2", keydir)
    lb.apply(la.missing(lb.state()))
    assert "an unsigned element" in lb.refused[-1] and b.lookup("door.force_limit") is None
    assert Verifier.from_file(keydir / "ca.crt").team is None
