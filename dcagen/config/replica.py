"""The repository replicated across a team of robots: a ``pycrdt`` document over Zenoh.

Each robot holds a replica: its own :class:`~dcagen.config.store.ConfigStore` (reads and
writes never wait for the network) and a :class:`ReplicaLog`, a Yjs document (``pycrdt``,
the Python binding of the Rust Yrs) with one array of every :class:`Record` written,
one element per transaction (its records as JSON, :mod:`dcagen.config.compact`; what the
whole team has is folded into a snapshot, so the array stays bounded). A local
transaction appends its element inside the same SQLite transaction that writes it; the
document's update is published. Yjs merges arrays by set union with a deterministic order, so
replicas that exchange updates in any order, any number of times, end with the same
array: every write of every side is kept (no lost write), and each replica's ``entries``
take, per key, the record with the greatest ``(clock, host)`` (the documented rule for
concurrent writes, :attr:`Record.order`), whatever order the records came in.

:class:`~dcagen.config.replica_zenoh.ZenohReplica` carries the document over a Zenoh
session (the keys it uses are listed there).

Persistence: every update the document takes is appended to the store's
``replica_updates`` table in the SQLite transaction that applies its records; when there
are many rows they are replaced by one (the whole document) in such a transaction, and on
open the log is rebuilt from them. That table is also how other processes on the same robot
write: ``dca config set`` on a replicated database (:attr:`ConfigStore.replicated`) logs its
transaction there, and the replicating process finds it with :meth:`ReplicaLog.poll_file`
and sends it on.

**Who may say what.** An update put on ``update/<X>`` holds only ``X``'s own transactions
(and snapshots of records every replica has): with ``origin`` (a deployed team,
``team=``), :meth:`ReplicaLog.apply` refuses one that brings another replica's new records.
On a deployment's routers only host ``X`` may put on ``update/X``, reply on ``state/X`` or
declare ``member/X``/``ack/X`` (:mod:`dcagen.dist.acl`). A catch-up answer carries anyone's
records, so on a deployment every record and element is also signed by its writer
(``signing=``, :mod:`dcagen.config.signing`) and checked, whoever relays it, and an element
may leave the log only for a snapshot that holds its keys' winners
(:func:`~dcagen.config.compact.unaccounted`). A refused update changes nothing: its SQLite
transaction rolls back and the document is rebuilt from the file. Without keys (an embedded
or lab replica) nothing is signed.
"""

from __future__ import annotations

import logging
from collections.abc import Collection, Sequence
from typing import Any

from pycrdt import Array, ArrayEvent, Doc, TransactionEvent

from dcagen.config.compact import (
    Element,
    covered,
    decode_state,
    fold_signed,
    from_json,
    runs,
    to_json,
    unaccounted,
)
from dcagen.config.signing import Invalid, Signer, Signing
from dcagen.config.store import ConfigStore, Record

__all__ = ["COMPACT_AT", "ReplicaLog"]

#: rows of replica_updates after which they are replaced by one (the whole document)
_COMPACT_AFTER = 256
#: elements of the log after which a leader folds what the team has acknowledged
COMPACT_AT = 64

_log = logging.getLogger(__name__)


class _Refused(Exception):
    """An update that brings records its sender may not speak for."""


class ReplicaLog:
    """The replication document of one store (see the module docs). With ``signing``
    (:mod:`dcagen.config.signing`), what it writes is signed and what it takes in is checked."""

    def __init__(self, store: ConfigStore, signing: Signing | None = None) -> None:
        self.store = store
        self.signing = signing
        self._inserted: list[str] = []
        self._deleted: list[str] = []  # elements the last change took out of the log
        self._mirror: list[str] = []  # the log's elements, kept in step by its events
        self._updates: list[bytes] = []
        #: Updates of local transactions not yet sent (the network side takes them).
        self.outbox: list[bytes] = []
        #: Each replica's last acknowledged state vector (client id -> the first clock it lacks).
        self.acks: dict[str, dict[int, int]] = {}
        #: Why each refused update was refused.
        self.refused: list[str] = []
        self._own: set[int] = set()  # rows of replica_updates this process wrote
        self._last_id = 0
        self._rows = 0
        self._open()
        store.on_write.append(self._local)

    def _open(self) -> None:
        """(Re)build the document from the file (seeding it from a store used on its own)."""
        self.doc: Doc = Doc()
        self.log: Array[str] = self.doc.get("log", type=Array)
        self._inserted.clear()
        self._updates.clear()
        con = self.store._con
        with self.store.lock:
            got = list(con.execute("SELECT id, blob FROM replica_updates ORDER BY id"))
            self._last_id = got[-1][0] if got else 0
            self._rows = len(got)
            for _, blob in got:
                self.doc.apply_update(bytes(blob))
            self._mirror = list(self.log)
            self._deleted.clear()
            self._subs = [self.log.observe(self._on_insert), self.doc.observe(self._on_update)]
            with self.store.raw_transaction():
                if not got:
                    # A store that was used on its own: its history becomes the log's start.
                    history = self.store.history()
                    if history:
                        ident = self._next_id()
                        with self.doc.transaction(origin="seed"):
                            self.log.append(to_json(history, ident, signer=self._signer))
                    self._inserted.clear()
                    self._updates.clear()
                    self._persist(self.doc.get_update())
                elif len(got) > _COMPACT_AFTER:
                    self._rewrite_file()
                self._updates.clear()

    @property
    def _signer(self) -> Signer | None:
        return self.signing.signer if self.signing is not None else None

    def _next_id(self) -> tuple[int, int]:
        """The Yjs id the next item this document makes will have."""
        client = self.doc.client_id
        return client, decode_state(bytes(self.doc.get_state())).get(client, 0)

    def _persist(self, blob: bytes) -> None:
        cur = self.store._con.execute("INSERT INTO replica_updates (blob) VALUES (?)", (blob,))
        self._rows += 1
        if cur.lastrowid is not None:
            self._own.add(cur.lastrowid)

    def _persist_all(self, blobs: Sequence[bytes]) -> None:
        for blob in blobs:
            self._persist(blob)
        if self._rows > _COMPACT_AFTER:
            self._rewrite_file()

    def _rewrite_file(self) -> None:
        """Replace every row of ``replica_updates`` by the whole document, inside the caller's
        write transaction (no other process adds a row meanwhile; the rows it added before
        are taken in first, so nothing unseen is deleted)."""
        self._poll_rows()
        self.store._con.execute("DELETE FROM replica_updates")
        self._own.clear()
        self._rows = 0
        self._persist(bytes(self.doc.get_update()))

    def poll_file(self) -> int:
        """Take in what other processes logged in the file since the last look (their records
        are in the store already) and queue it for sending; returns how many updates."""
        with self.store.lock:
            return self._poll_rows()

    def _poll_rows(self) -> int:
        sql = "SELECT id, blob FROM replica_updates WHERE id > ? ORDER BY id"
        rows = list(self.store._con.execute(sql, (self._last_id,)))
        n = 0
        for rid, blob in rows:
            self._last_id = max(self._last_id, rid)
            self._rows += 1
            if rid in self._own:
                continue
            pending = self._take_updates()  # not this row's: keep them for their owner
            self.doc.apply_update(bytes(blob))
            self._inserted.clear()
            self._deleted.clear()
            self._take_updates()  # persisted already, by the process that wrote it
            self._updates = pending
            self.outbox.append(bytes(blob))
            n += 1
        self._own = {i for i in self._own if i > self._last_id}
        return n

    def _on_insert(self, ev: ArrayEvent) -> None:
        """Keep :attr:`_mirror` in step, noting what came in and what went out."""
        at = 0
        for d in getattr(ev, "delta", ()):  # pycrdt's stubs do not declare it
            if "retain" in d:
                at += int(d["retain"])
            elif "delete" in d:
                n = int(d["delete"])
                self._deleted.extend(self._mirror[at : at + n])
                del self._mirror[at : at + n]
            elif "insert" in d:
                new = [str(t) for t in d["insert"]]
                self._mirror[at:at] = new
                self._inserted.extend(new)
                at += len(new)

    def _on_update(self, ev: TransactionEvent) -> None:
        self._updates.append(ev.update)

    def _local(self, records: Sequence[Record]) -> None:
        """Inside the store's transaction: the records join the log; the update is kept
        for :attr:`outbox` and persisted with them."""
        ident = self._next_id()
        with self.doc.transaction(origin="local"):
            self.log.append(to_json(records, ident, signer=self._signer))
        self._inserted.clear()
        blobs = self._take_updates()
        self.outbox.extend(blobs)
        self._persist_all(blobs)

    def _take_updates(self) -> list[bytes]:
        out, self._updates = self._updates, []
        return out

    def state(self) -> bytes:
        """The state vector: what this replica has."""
        with self.store.lock:
            return bytes(self.doc.get_state())

    def missing(self, state: bytes) -> bytes:
        """What a replica whose state vector is ``state`` lacks."""
        with self.store.lock:
            return bytes(self.doc.get_update(state))

    def apply(self, update: bytes, origin: str | None = None) -> list[Record]:
        """Take in an update from another replica; returns the records that were new. A
        malformed update is refused; so is, with ``origin`` (the replica that put it), one
        bringing another replica's new records, and, with :attr:`signing`, one with an element
        whose signatures do not hold or a deletion no snapshot accounts for. Refused: nothing
        changes, the reason goes to :attr:`refused` and to the log (``logging``)."""
        try:
            with self.store.lock, self.store.raw_transaction():
                self._inserted.clear()
                self._deleted.clear()
                try:
                    self.doc.apply_update(update)
                    elements = [from_json(t) for t in self._inserted]
                except Exception as e:  # pycrdt's or the element's own error: not an update of ours
                    raise _Refused(f"a malformed update ({type(e).__name__}: {e})") from None
                deleted, self._deleted = self._deleted, []
                self._inserted.clear()
                blobs = self._take_updates()
                if origin is not None:
                    self._check_origin(elements, origin)
                if self.signing is not None:
                    self._check_signed(elements, deleted)
                records = [r for e in elements for r in e.records]
                if not records:
                    return []
                self._persist_all(blobs)
                return self.store.merge(records)
        except _Refused as e:
            _log.warning("config replica %s refused an update: %s", self.store.host, e)
            with self.store.lock:
                self.refused.append(str(e))
                self._open()  # the document as the file has it: without the refused update
            return []

    def _known(self, r: Record) -> bool:
        """Whether this replica holds ``r`` already, exactly as it is."""
        sql = "SELECT type, value, at, who, txn FROM history WHERE key = ? AND host = ? AND clock = ?"
        row = self.store._con.execute(sql, (r.key, r.host, r.clock)).fetchone()
        return row is not None and tuple(row) == (r.type.value, r.text, r.at, r.who, r.txn)

    def _check_signed(self, elements: Sequence[Element], deleted: Sequence[str]) -> None:
        """Every new element sealed by its maker and every new record signed by its writer
        (:meth:`dcagen.config.signing.Verifier.check`); every element taken out of the log
        superseded, key by key, by a record of a snapshot still in it (compaction's rule)."""
        assert self.signing is not None
        check = self.signing.verifier.check
        for e in elements:
            try:
                check(
                    by=e.by, seal=e.seal, body=e.body, records=e.records, proofs=e.proofs,
                    snapshot=e.snapshot, certs=dict(e.certs), known=self._known,
                )  # fmt: skip
            except Invalid as x:
                raise _Refused(f"{x}") from None
        if deleted:
            r = unaccounted([from_json(t) for t in deleted], [from_json(t) for t in self._mirror])
            if r is not None:
                raise _Refused(f"a deletion of {r.key}'s record from {r.host} that no snapshot holds")

    def _check_origin(self, elements: Sequence[Any], origin: str) -> None:
        con = self.store._con
        for e in elements:
            for r in e.records:
                if e.snapshot:
                    sql = "SELECT value FROM history WHERE key = ? AND host = ? AND clock = ?"
                    row = con.execute(sql, (r.key, r.host, r.clock)).fetchone()
                    if row is None or row[0] != r.text:
                        raise _Refused(f"update/{origin}: a snapshot with a record of {r.key} it never had")
                elif r.host != origin:
                    raise _Refused(f"update/{origin}: a record of {r.key} written on {r.host}, not {origin}")

    def acknowledge(self, name: str, state: bytes) -> None:
        """Replica ``name`` has everything of ``state`` (its state vector); malformed: ignored."""
        try:
            sv = decode_state(state)
        except ValueError:
            return
        with self.store.lock:
            self.acks[name] = sv

    def compact(self, team: Collection[str]) -> int:
        """Fold the elements every replica of ``team`` has acknowledged (this one's own state
        counts for itself) into one snapshot; returns how many elements were folded (0 while
        a member of the team has not acknowledged anything, or fewer than two are covered)."""
        with self.store.lock:
            others = [n for n in team if n != self.store.host]
            if any(n not in self.acks for n in others):
                return 0
            with self.store.raw_transaction():
                self._poll_rows()
                self._updates.clear()
                acks = [self.acks[n] for n in others] + [decode_state(bytes(self.doc.get_state()))]
                elements = [from_json(t) for t in self.log]
                any_ok = self.signing is None  # when signing, only signed elements fold
                idx = [i for i, e in enumerate(elements) if covered(e, acks) and (any_ok or e.seal)]
                if len(idx) < 2:
                    return 0
                winners = fold_signed(elements[i] for i in idx)
                proofs = [p for _, p in winners if p is not None]
                certs = {n: c for i in idx for n, c in elements[i].certs}
                ident = self._next_id()
                text = to_json(
                    [r for r, _ in winners], ident, snapshot=True,
                    signer=self._signer, proofs=proofs if self.signing else None, certs=certs,
                )  # fmt: skip
                with self.doc.transaction(origin="compact"):
                    for lo, hi in reversed(runs(idx)):
                        del self.log[lo:hi]
                    self.log.append(text)
                self._inserted.clear()
                self._deleted.clear()
                self.outbox.extend(self._take_updates())
                self._rewrite_file()
            return len(idx)

    def records(self) -> list[Record]:
        with self.store.lock:
            return [r for t in self.log for r in from_json(t).records]
