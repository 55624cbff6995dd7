"""A :class:`~dcagen.config.replica.ReplicaLog` carried over a Zenoh session.

:class:`ZenohReplica` carries the document under
``dca/<system>/config/``:

* ``update/<name>`` — put: each local transaction's update, as it commits;
* ``state/<name>`` — queryable: the query's payload is the asker's state vector, the reply
  what it lacks (``Doc.get_update(state)``); a replica asks ``state/*`` when it starts (a
  late joiner catches up), when a peer's token appears (a partition healed), and every
  ``sync_period`` seconds (anything a lost put missed);
* ``member/<name>`` — a liveliness token.

* ``ack/<name>`` — put: the replica's state vector, with each sync: what it has, for
  compaction (:mod:`dcagen.config.compact`: once every replica known to the team has
  acknowledged elements, the leader folds them into a snapshot; the log stays bounded).

Who may put, reply and declare on these keys on a deployment's routers is
:mod:`dcagen.dist.acl`'s to say; what an update may carry, :mod:`dcagen.config.replica`'s.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Collection, Sequence
from typing import Any

from pycrdt import Doc

from dcagen.config.replica import COMPACT_AT, ReplicaLog
from dcagen.config.signing import Signing
from dcagen.config.store import ConfigStore, Record

__all__ = ["ZenohReplica"]


class ZenohReplica:
    """A :class:`ReplicaLog` on a Zenoh session (see the module docs). ``close()`` ends it.

    ``team``: the names a replica of the team may have (a deployment's hosts). With it, only
    their keys are heard and an update on ``update/<X>`` must hold only ``X``'s own
    transactions. Who must acknowledge before the log is compacted is every replica this one
    has seen since it started (a token or an acknowledgement), among ``team`` when given."""

    def __init__(
        self,
        store: ConfigStore,
        session: Any,
        *,
        name: str | None = None,
        system: str = "dca",
        sync_period: float = 1.0,
        team: Collection[str] | None = None,
        signing: Signing | None = None,
    ) -> None:
        import zenoh

        self._zenoh = zenoh
        self.name = name or store.host
        self.prefix = f"dca/{system}/config"
        self.session = session
        self.team = frozenset(team) if team is not None else None
        self.seen: set[str] = {self.name}
        self.log = ReplicaLog(store, signing)
        self.received: int = 0  #: updates taken in that held new records
        self.compactions: int = 0  #: elements this replica folded
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._pub = session.declare_publisher(f"{self.prefix}/update/{self.name}")
        store.on_commit.append(self._send)
        self._keep = [
            session.declare_subscriber(f"{self.prefix}/update/*", self._on_update),
            session.declare_subscriber(f"{self.prefix}/ack/*", self._on_ack),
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

    def _heard(self, sender: str) -> bool:
        """Whether a key of ``sender`` is taken: another replica, of the team when there is one."""
        return sender != self.name and (self.team is None or sender in self.team)

    def _send(self, records: Sequence[Record] = ()) -> None:
        with self.log.store.lock:
            out, self.log.outbox = self.log.outbox, []
        for blob in out:
            self._pub.put(blob)

    def _on_update(self, sample: Any) -> None:
        sender = self._sender(sample.key_expr)
        if not self._heard(sender):
            return
        origin = sender if self.team is not None else None
        if self.log.apply(sample.payload.to_bytes(), origin=origin):
            self.received += 1

    def _on_ack(self, sample: Any) -> None:
        sender = self._sender(sample.key_expr)
        if self._heard(sender):
            self.seen.add(sender)
            self.log.acknowledge(sender, sample.payload.to_bytes())

    def _on_query(self, query: Any) -> None:
        state = query.payload.to_bytes() if query.payload is not None else b""
        try:
            answer = self.log.missing(state) if state else self.log.missing(Doc().get_state())
        except Exception:  # a malformed state vector from a peer: nothing to give it
            return
        query.reply(f"{self.prefix}/state/{self.name}", answer)

    def _on_member(self, sample: Any) -> None:
        sender = self._sender(sample.key_expr)
        if sample.kind == self._zenoh.SampleKind.PUT and self._heard(sender):
            self.seen.add(sender)
            self._wake.set()  # a peer appeared (started, or came back in range): catch up now

    def sync(self, timeout: float = 2.0) -> int:
        """Ask every peer for what this replica lacks and take it in, then acknowledge what
        it has; returns how many replies held new records."""
        got = 0
        replies = self.session.get(f"{self.prefix}/state/*", payload=self.log.state(), timeout=timeout)
        for reply in replies:
            ok = getattr(reply, "ok", None)
            if ok is None or not self._heard(self._sender(ok.key_expr)):
                continue
            try:
                if self.log.apply(ok.payload.to_bytes()):
                    got += 1
            except Exception:  # a malformed update from a peer changes nothing here
                continue
        self.session.put(f"{self.prefix}/ack/{self.name}", self.log.state())
        return got

    def compact(self) -> int:
        """Fold what the team has acknowledged, if this replica is its leader (the least
        name it knows) and the log is long enough (:data:`COMPACT_AT` elements)."""
        team = frozenset(self.seen)
        if self.name != min(team) or len(self.log.log) < COMPACT_AT:
            return 0
        n = self.log.compact(team)
        if n:
            self.compactions += n
            self._send()
        return n

    def _loop(self) -> None:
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
                    self.compact()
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
