"""The repository replicated across a team of robots: a ``pycrdt`` document over Zenoh.

Each robot holds a replica: its own :class:`~dcagen.config.store.ConfigStore` (reads and
writes never wait for the network) and a :class:`ReplicaLog`, a Yjs document (``pycrdt``,
the Python binding of the Rust Yrs) with one grow-only array of every :class:`Record`
ever written, one element per transaction (its records as a JSON array). A local
transaction appends its element inside the same SQLite transaction that writes it; the
document's update is published. Yjs merges arrays by set union with a deterministic order, so
replicas that exchange updates in any order, any number of times, end with the same
array: every write of every side is kept (no lost write), and each replica's ``entries``
take, per key, the record with the greatest ``(clock, host)`` (the documented rule for
concurrent writes, :attr:`Record.order`), whatever order the records came in.

:class:`ZenohReplica` carries the document over a Zenoh session, under
``dca/<system>/config/``:

* ``update/<name>`` — put: each local transaction's update, as it commits;
* ``state/<name>`` — queryable: the query's payload is the asker's state vector, the reply
  what it lacks (``Doc.get_update(state)``); a replica asks ``state/*`` when it starts (a
  late joiner catches up), when a peer's token appears (a partition healed), and every
  ``sync_period`` seconds (anything a lost put missed);
* ``member/<name>`` — a liveliness token.

Persistence: every update the document takes is appended to the store's
``replica_updates`` table in the SQLite transaction that applies its records; on open
the log is rebuilt from them (and compacted into one when there are many). That table is
also how other processes on the same robot write: ``dca config set`` on a replicated
database (:attr:`ConfigStore.replicated`) logs its transaction there, and the replicating process
finds it with :meth:`ReplicaLog.poll_file` and sends it on.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Sequence
from typing import Any

from pycrdt import Array, ArrayEvent, Doc, TransactionEvent

from dcagen.config.store import ConfigStore, Record
from dcagen.config.values import ValueType

__all__ = ["ReplicaLog", "ZenohReplica"]

_COMPACT_AFTER = 256


def _to_json(records: Sequence[Record]) -> str:
    """One element of the log: the records of one transaction, as a JSON array."""
    return json.dumps(
        [[r.key, r.type.value, r.text, r.at, r.who, r.host, r.clock, r.txn] for r in records],
        separators=(",", ":"),
    )


def _from_json(text: str) -> list[Record]:
    return [Record(k, ValueType(t), v, a, w, h, int(c), x) for k, t, v, a, w, h, c, x in json.loads(text)]


class ReplicaLog:
    """The replication document of one store (see the module docs)."""

    def __init__(self, store: ConfigStore) -> None:
        self.store = store
        self.doc: Doc = Doc()
        self.log: Array[str] = self.doc.get("log", type=Array)
        self._inserted: list[str] = []
        self._updates: list[bytes] = []
        #: Updates of local transactions not yet sent (the network side takes them).
        self.outbox: list[bytes] = []
        self._own: set[int] = set()  # rows of replica_updates this process wrote
        self._last_id = 0
        self._load()
        self._subs = [self.log.observe(self._on_insert), self.doc.observe(self._on_update)]
        store.on_write.append(self._local)

    def _load(self) -> None:
        con = self.store._con
        with self.store.lock:
            got = list(con.execute("SELECT id, blob FROM replica_updates ORDER BY id"))
            rows = [bytes(b) for (_, b) in got]
            self._last_id = got[-1][0] if got else 0
            for blob in rows:
                self.doc.apply_update(blob)
            with self.store.raw_transaction():
                if not rows:
                    # A store that was used on its own: its history becomes the log's start.
                    with self.doc.transaction(origin="seed"):
                        history = self.store.history()
                        if history:
                            self.log.append(_to_json(history))
                    self._persist(self.doc.get_update())
                elif len(rows) > _COMPACT_AFTER:
                    con.execute("DELETE FROM replica_updates")
                    self._persist(self.doc.get_update())

    def _persist(self, blob: bytes) -> None:
        cur = self.store._con.execute("INSERT INTO replica_updates (blob) VALUES (?)", (blob,))
        if cur.lastrowid is not None:
            self._own.add(cur.lastrowid)

    def poll_file(self) -> int:
        """Take in what other processes logged in the file since the last look (their records
        are in the store already) and queue it for sending; returns how many updates."""
        with self.store.lock:
            rows = list(
                self.store._con.execute(
                    "SELECT id, blob FROM replica_updates WHERE id > ? ORDER BY id", (self._last_id,)
                )
            )
            n = 0
            for rid, blob in rows:
                self._last_id = max(self._last_id, rid)
                if rid in self._own:
                    continue
                self.doc.apply_update(bytes(blob))
                self._inserted.clear()
                self._take_updates()  # persisted already, by the process that wrote it
                self.outbox.append(bytes(blob))
                n += 1
            self._own = {i for i in self._own if i > self._last_id}
            return n

    def _on_insert(self, ev: ArrayEvent) -> None:
        for d in getattr(ev, "delta", ()):  # pycrdt's stubs do not declare it
            self._inserted.extend(d.get("insert", ()))

    def _on_update(self, ev: TransactionEvent) -> None:
        self._updates.append(ev.update)

    def _local(self, records: Sequence[Record]) -> None:
        """Inside the store's transaction: the records join the log; the update is kept
        for :attr:`outbox` and persisted with them."""
        with self.doc.transaction(origin="local"):
            self.log.append(_to_json(records))
        self._inserted.clear()
        for blob in self._take_updates():
            self._persist(blob)
            self.outbox.append(blob)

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

    def apply(self, update: bytes) -> list[Record]:
        """Take in an update from another replica; returns the records that were new."""
        with self.store.lock, self.store.raw_transaction():
            self._inserted.clear()
            self.doc.apply_update(update)
            records = [r for t in self._inserted for r in _from_json(t)]
            self._inserted.clear()
            blobs = self._take_updates()
            if not records:
                return []
            for blob in blobs:
                self._persist(blob)
            return self.store.merge(records)

    def records(self) -> list[Record]:
        with self.store.lock:
            return [r for t in self.log for r in _from_json(t)]


class ZenohReplica:
    """A :class:`ReplicaLog` on a Zenoh session (see the module docs). ``close()`` ends it."""

    def __init__(
        self,
        store: ConfigStore,
        session: Any,
        *,
        name: str | None = None,
        system: str = "dca",
        sync_period: float = 1.0,
    ) -> None:
        import zenoh

        self._zenoh = zenoh
        self.name = name or store.host
        self.prefix = f"dca/{system}/config"
        self.session = session
        self.log = ReplicaLog(store)
        self.received: int = 0  #: updates taken in that held new records
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._pub = session.declare_publisher(f"{self.prefix}/update/{self.name}")
        store.on_commit.append(self._send)
        self._keep = [
            session.declare_subscriber(f"{self.prefix}/update/*", self._on_update),
            session.declare_queryable(f"{self.prefix}/state/{self.name}", self._on_query),
            session.liveliness().declare_token(f"{self.prefix}/member/{self.name}"),
            session.liveliness().declare_subscriber(f"{self.prefix}/member/*", self._on_member),
        ]
        self._period = sync_period
        #: Seconds between looks for writes other processes logged in the file.
        self.poll_interval = 0.05
        self._thread = threading.Thread(target=self._loop, name=f"config-replica-{self.name}", daemon=True)
        self.sync()
        self._thread.start()

    def _sender(self, key: object) -> str:
        return str(key).rsplit("/", 1)[-1]

    def _send(self, records: Sequence[Record] = ()) -> None:
        with self.log.store.lock:
            out, self.log.outbox = self.log.outbox, []
        for blob in out:
            self._pub.put(blob)

    def _on_update(self, sample: Any) -> None:
        if self._sender(sample.key_expr) == self.name:
            return
        if self.log.apply(sample.payload.to_bytes()):
            self.received += 1

    def _on_query(self, query: Any) -> None:
        state = query.payload.to_bytes() if query.payload is not None else b""
        try:
            answer = self.log.missing(state) if state else self.log.missing(Doc().get_state())
        except Exception:  # a malformed state vector from a peer: nothing to give it
            return
        query.reply(query.key_expr, answer)

    def _on_member(self, sample: Any) -> None:
        if sample.kind == self._zenoh.SampleKind.PUT and self._sender(sample.key_expr) != self.name:
            self._wake.set()  # a peer appeared (started, or came back in range): catch up now

    def sync(self, timeout: float = 2.0) -> int:
        """Ask every peer for what this replica lacks and take it in; returns how many
        replies held new records."""
        got = 0
        replies = self.session.get(f"{self.prefix}/state/*", payload=self.log.state(), timeout=timeout)
        for reply in replies:
            ok = getattr(reply, "ok", None)
            if ok is None or self._sender(ok.key_expr) == self.name:
                continue
            try:
                if self.log.apply(ok.payload.to_bytes()):
                    got += 1
            except Exception:  # a malformed update from a peer changes nothing here
                continue
        return got

    def _loop(self) -> None:
        import time

        due = time.monotonic() + self._period
        while not self._stop.is_set():
            woken = self._wake.wait(min(self.poll_interval, max(0.0, due - time.monotonic())))
            if self._stop.is_set():
                return
            try:
                if self.log.poll_file():  # writes of other processes on this robot
                    self._send()
                if woken or time.monotonic() >= due:
                    self._wake.clear()
                    due = time.monotonic() + self._period
                    self.sync()
            except Exception:  # the session closing under us: the loop ends with it
                if self._stop.is_set() or self.session.is_closed():
                    return

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=5)
        for h in self._keep:
            try:
                h.undeclare()
            except Exception:  # already gone with the session
                pass
        try:
            self._pub.undeclare()
        except Exception:
            pass
        if self._send in self.log.store.on_commit:
            self.log.store.on_commit.remove(self._send)
