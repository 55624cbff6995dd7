"""A node's link to the others: its Zenoh session, the run's key prefix, a hybrid logical
clock, and synchronous queries that keep serving the node's own queries while they wait.

Every part of :class:`~dcagen.dist.zenoh_transport.ZenohTransport` (control, data, trace,
liveness) talks through one :class:`Link`:

* :meth:`Link.tick` is the hybrid logical clock (Lamport's, in microseconds, kept near real
  time) that every message carries; it orders the labels of all nodes into one sequence.
* :meth:`Link.call` sends a query and waits for its end. While it waits it runs the work
  that Zenoh's threads handed over with :meth:`Link.serve_soon` (requests to this node's
  own endpoints), so a reaction that crosses nodes several times does not deadlock.
* :meth:`Link.serve_soon` is how a Zenoh callback hands work to the clock's thread: it runs
  either inside a waiting :meth:`call` or at the top of the clock's loop, whichever comes
  first, and always on the thread that runs the clock.
* Replies reach a waiting :meth:`call` through an :class:`Inbox`. Their callbacks run on
  Zenoh's network thread itself (``indirect=False``), not on a Python thread of Zenoh's: one
  thread handoff per reply instead of two. They only copy the payload and queue it; they
  never block and never take a lock the clock's thread may hold while it calls Zenoh.
* :meth:`Link.keep` holds declared Zenoh entities alive until :meth:`Link.close`.

Keys name the host that owns them (the layout is :mod:`dcagen.dist.acl`'s): :meth:`Link.key`
builds ``<prefix>/<section>/<host...>/<path>`` and :meth:`Link.split` takes one apart; the
link's :class:`~dcagen.dist.acl.Placement` says which host each instance lives on.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import zenoh

from dcagen.dist.acl import Placement
from dcagen.dist.wire import key_chunk, path_of_chunk
from dcagen.runtime.clock import Clock, Doorbell

_time_ns = time.time_ns


class Inbox:
    """What Zenoh's threads hand to the clock's thread: a FIFO of items that any thread puts
    and the clock's thread takes (a ``deque``, whose ``append``/``popleft`` are atomic),
    with a :class:`~dcagen.runtime.clock.Doorbell` to sleep on (a ``queue.SimpleQueue``
    wakes its taker on a semaphore while the putter still holds the GIL: a second wake-up).

    Meant for one taker at a time. A second one (a controller's thread pulling while the
    clock's thread waits in a call) stays correct, as with a queue: an item either takes is
    dispatched to the call it belongs to, and a taker that slept through it sees its call
    done when its wait ends (:meth:`Link.call` waits at most 0.5 s at a time)."""

    def __init__(self) -> None:
        self._items: deque[tuple[Any, ...]] = deque()
        self._door = Doorbell()

    def put(self, item: tuple[Any, ...]) -> None:
        self._items.append(item)
        self._door.ring()

    def get(self, timeout: float) -> tuple[Any, ...] | None:
        """The oldest item, waiting up to ``timeout`` s for one; None if none came."""
        deadline = time.monotonic() + timeout
        items = self._items
        while True:
            if items:
                return items.popleft()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self._door.wait(left)

    def get_nowait(self) -> tuple[Any, ...] | None:
        return self._items.popleft() if self._items else None


@dataclass
class Call:
    """The answers to one query: replies, error replies, and whether it has ended."""

    replies: list[bytes] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    done: bool = False


class Link:
    """One node's session and pump (see the module docs). ``system`` makes the key prefix
    ``dca/<system>``; ``request_timeout`` bounds every :meth:`call`."""

    def __init__(
        self,
        session: zenoh.Session,
        system: str,
        node: str,
        clock: Clock,
        request_timeout: float,
        placement: Placement,
    ) -> None:
        self.session = session
        self.system = system
        self.node = node
        self.placement = placement
        self.host = placement.host
        self.prefix = f"dca/{system}"
        self.clock = clock
        self.request_timeout = request_timeout
        self._lc = 0
        self._lock = threading.Lock()
        self._inbox = Inbox()
        self._calls: dict[int, Call] = {}
        self._call_ids = 0
        self._decls: list[Any] = []

    # ------------------------------------------------------------ keys
    def key(self, section: str, *hosts: str, path: str | None = None) -> str:
        """``<prefix>/<section>/<hosts...>[/<path as chunks>]``."""
        parts = [self.prefix, section, *hosts]
        if path is not None:
            parts.append(key_chunk(path))
        return "/".join(parts)

    def host_of(self, path: str) -> str:
        return self.placement.host_of(path)

    def split(self, key: object, section: str, hosts: int) -> tuple[list[str], str]:
        """``(the host chunks, the instance path)`` of ``key`` in ``section`` (inverse of
        :meth:`key` with ``hosts`` host chunks); raises ValueError for a key of another shape."""
        head = f"{self.prefix}/{section}/"
        text = str(key)
        if not text.startswith(head):
            raise ValueError(f"{text} is not under {head}")
        chunks = text[len(head) :].split("/")
        if len(chunks) <= hosts:
            raise ValueError(f"{text} names no instance")
        return chunks[:hosts], path_of_chunk("/".join(chunks[hosts:]))

    # ------------------------------------------------------------ declarations
    def keep(self, decl: Any) -> None:
        """Hold a declared subscriber, queryable or token until :meth:`close`."""
        self._decls.append(decl)

    def close(self) -> None:
        """Undeclare everything kept, newest first (the session itself is the caller's)."""
        for d in reversed(self._decls):
            try:
                d.undeclare()
            except Exception:  # zenoh raises if the session is already closed
                pass
        self._decls.clear()

    # ------------------------------------------------------------ hybrid logical clock
    def tick(self, seen: int = 0) -> int:
        # A hybrid logical clock in microseconds: it respects causality (every message
        # carries it) and otherwise follows real time, so that concurrent labels of
        # different nodes keep the order in which they happened.
        # Every event and reply ticks it on the hop's path, on a thread that has just woken:
        # compares, not a call of max().
        now = _time_ns() // 1000
        with self._lock:
            lc = self._lc + 1
            if now > lc:
                lc = now
            if seen >= lc:
                lc = seen + 1
            self._lc = lc
        return lc

    # ------------------------------------------------------------ queries and the pump
    def call(self, key: str, payload: bytes, *, all_targets: bool = False) -> Call:
        """Send a query and wait for its end, serving this node's own queries meanwhile."""
        with self._lock:
            self._call_ids += 1
            cid = self._call_ids
        call = Call()
        self._calls[cid] = call
        inbox = self._inbox

        # Both run on Zenoh's network thread (see the module docs: ``indirect=False`` saves
        # a handoff, ~10% of a control hop): they copy the bytes, queue them, never block.
        def on_reply(r: zenoh.Reply) -> None:
            if r.ok is not None:
                inbox.put(("reply", cid, r.ok.payload.to_bytes()))
            else:
                err = r.err
                inbox.put(("error", cid, err.payload.to_string() if err is not None else "error"))

        def on_done() -> None:
            inbox.put(("done", cid))

        self.session.get(
            key,
            zenoh.handlers.Callback(on_reply, on_done, indirect=False),
            payload=payload,
            target=zenoh.QueryTarget.ALL if all_targets else zenoh.QueryTarget.BEST_MATCHING,
            consolidation=zenoh.ConsolidationMode.NONE,
            timeout=self.request_timeout,
        )
        deadline = time.monotonic() + self.request_timeout + 1.0
        try:
            while not call.done:
                left = deadline - time.monotonic()
                if left <= 0:
                    call.errors.append(f"no answer within {self.request_timeout:g} s")
                    break
                item = inbox.get(min(left, 0.5))
                if item is not None:
                    self._dispatch(item)
        finally:
            del self._calls[cid]
        return call

    def serve_soon(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on the clock's thread: in a waiting :meth:`call`, or from the clock's loop
        (thread-safe; Zenoh's callbacks hand their work over this way)."""
        self._inbox.put(("run", fn))
        self.clock.post(self._drain)

    def _dispatch(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "run":
            item[1]()
            return
        call = self._calls.get(item[1])
        if call is None:
            return  # the caller gave up on it
        if kind == "reply":
            call.replies.append(item[2])
        elif kind == "error":
            call.errors.append(str(item[2]))
        else:
            call.done = True

    def _drain(self) -> None:
        """From the clock's loop: run whatever arrived."""
        while (item := self._inbox.get_nowait()) is not None:
            self._dispatch(item)
