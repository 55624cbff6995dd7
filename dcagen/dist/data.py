"""The data plane of a node: connection sets and the samples of output ports.

Keys (``P`` = the link's prefix)::

    P/out/<path>/<Port>  put: a data sample of an output port (push connections);
                         queryable on the source's node: its latest value (pull connections)
    P/set/<node>         queryable: connection-set switches, answered by every node

Every node knows every connection set (the runtime declares them all) but delivers only
to the inputs of its own instances. A switch is a query answered by every node, so a set
is active everywhere before the start request that follows it is sent. Data flows from
the source's node straight to the sink's: supervisors never see it.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable, Iterable, Sequence

import zenoh

from dcagen.dist.link import Link
from dcagen.runtime.transport import Route

log = logging.getLogger("dca.dist")


def _owner(port: str) -> str:
    """The instance path of ``path.Port``."""
    return port.rsplit(".", 1)[0]


class DataPlane:
    """Connection sets and port samples of one node (see the module docs). ``local`` holds
    the instance paths bound in this node."""

    def __init__(self, link: Link, local: frozenset[str]) -> None:
        self.link = link
        self.local = local
        self._lock = threading.Lock()
        self._routes_from: dict[str, list[Route]] = {}
        self._routes_to: dict[str, list[Route]] = {}
        self._active: dict[str, bool] = {}
        self._latest: dict[str, tuple[float, int, str]] = {}  # src -> (time, write seq, JSON)
        self._write_seq = 0
        self._subscribers: dict[str, list[Callable[[object], None]]] = {}
        self._subscribed_src: set[str] = set()
        # counters (tests and benchmarks)
        self.data_sent = 0  #: data samples this node put
        self.data_received = 0  #: data samples delivered to this node's inputs
        self.pulls_served = 0  #: pull queries this node answered with a value
        s, P = link.session, link.prefix
        link.keep(s.declare_queryable(f"{P}/set/{link.node}", self._on_set_query))
        link.keep(s.declare_queryable(f"{P}/out/**", self._on_pull_query))

    # ------------------------------------------------------------ connection sets
    def declare_connection_set(self, set_id: str, routes: Sequence[tuple[str, str]]) -> None:
        if set_id in self._active:
            raise ValueError(f"connection set {set_id!r} is declared twice")
        self._active[set_id] = False
        for src, dst in routes:
            r = Route(set_id, src, dst)
            self._routes_from.setdefault(src, []).append(r)
            self._routes_to.setdefault(dst, []).append(r)

    def set_active(self, set_id: str, active: bool) -> None:
        if set_id not in self._active:
            raise LookupError(f"connection set {set_id!r} was never declared")
        with self._lock:
            self._active[set_id] = active
        payload = json.dumps({"set": set_id, "on": active}).encode()
        # Every node answers (this one too), so the set is switched everywhere when this returns.
        self.link.call(f"{self.link.prefix}/set/*", payload, all_targets=True)

    def _on_set_query(self, query: zenoh.Query) -> None:
        try:
            obj = json.loads(query.payload.to_bytes() if query.payload is not None else b"")
            set_id, on = str(obj["set"]), bool(obj["on"])
            with self._lock:
                if set_id in self._active:
                    self._active[set_id] = on
            query.reply(query.key_expr, b"ok")
        except (ValueError, KeyError, TypeError) as e:
            query.reply_err(f"bad set switch: {e}".encode())
        finally:
            query.drop()

    def active_sets(self) -> frozenset[str]:
        with self._lock:
            return frozenset(k for k, v in self._active.items() if v)

    def _routes_active(self, routes: Iterable[Route]) -> bool:
        with self._lock:
            return any(self._active[r.set_id] for r in routes)

    def is_fed(self, dst: str) -> bool:
        return self._routes_active(self._routes_to.get(dst, ()))

    # ------------------------------------------------------------ push
    def publish(self, src: str, value: object) -> None:
        text = json.dumps(value, default=_jsonable)
        self._write_seq += 1
        with self._lock:
            self._latest[src] = (time.time(), self._write_seq, text)
        routes = self._routes_from.get(src, ())
        if routes and self._routes_active(routes):
            self.data_sent += 1
            self.link.session.put(self.link.key("out", src), text.encode())

    def subscribe(self, dst: str, deliver: Callable[[object], None]) -> None:
        if _owner(dst) not in self.local:
            return
        self._subscribers.setdefault(dst, []).append(deliver)
        for r in self._routes_to.get(dst, ()):
            if r.src not in self._subscribed_src:
                self._subscribed_src.add(r.src)
                sub = self.link.session.declare_subscriber(self.link.key("out", r.src), self._data_cb(r.src))
                self.link.keep(sub)

    def _data_cb(self, src: str) -> Callable[[zenoh.Sample], None]:
        def cb(sample: zenoh.Sample) -> None:
            self._on_data(src, sample.payload.to_bytes())

        return cb

    def _on_data(self, src: str, data: bytes) -> None:
        try:
            value = json.loads(data)
        except ValueError:
            log.warning("%s: undecodable data sample from %s", self.link.node, src)
            return
        self.link.clock.post(lambda: self._deliver(src, value))

    def _deliver(self, src: str, value: object) -> None:
        for r in self._routes_from.get(src, ()):
            if self._active.get(r.set_id):
                for deliver in self._subscribers.get(r.dst, ()):
                    self.data_received += 1
                    deliver(value)

    # ------------------------------------------------------------ pull
    def _on_pull_query(self, query: zenoh.Query) -> None:
        try:
            src = self.link.path_in(query.key_expr, "out")
            with self._lock:
                have = self._latest.get(src)
            if have is not None and _owner(src) in self.local:
                self.pulls_served += 1
                query.reply(query.key_expr, json.dumps([have[0], have[1], have[2]]).encode())
        finally:
            query.drop()

    def pull(self, dst: str) -> tuple[bool, object]:
        best: tuple[float, int, str] | None = None
        for r in self._routes_to.get(dst, ()):
            if not self._active.get(r.set_id):
                continue
            if _owner(r.src) in self.local:
                with self._lock:
                    cand = self._latest.get(r.src)
            else:
                call = self.link.call(self.link.key("out", r.src), b"")
                cand = None
                for rep in call.replies:
                    t, seq, text = json.loads(rep)
                    cand = (float(t), int(seq), str(text))
            if cand is not None and (best is None or cand[:2] > best[:2]):
                best = cand
        if best is None:
            return False, None
        return True, json.loads(best[2])


def _jsonable(obj: object) -> object:
    tolist = getattr(obj, "tolist", None)  # numpy arrays and scalars
    if callable(tolist):
        return tolist()
    return repr(obj)
