"""The data plane of a node: connection sets and the samples of output ports.

Keys (``P`` = the link's prefix; ``H`` the host of the port's instance, ``F`` the host of
the supervisor that switches, see :mod:`dcagen.dist.acl`)::

    P/out/H/<path>/<Port>  put: a data sample of an output port (push connections);
                           queryable on the source's node: its latest value (pull connections)
    P/set/F/H/<node>       queryable: connection-set switches, answered by every node

A node takes samples of ``<path>.<Port>`` only from ``P/out/H/...`` with ``H`` the host the
deployment places ``<path>`` on (the routers let no other host put there), and a set switch
only from the host of the group that owns the set.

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
        s = link.session
        link.keep(s.declare_queryable(link.key("set", "*", link.host, link.node), self._on_set_query))
        link.keep(s.declare_queryable(link.key("out", link.host, "**"), self._on_pull_query))

    def _out_key(self, src: str) -> str:
        return self.link.key("out", self.link.host_of(_owner(src)), path=src)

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
        self.link.call(self.link.key("set", self.link.host, "**"), payload, all_targets=True)

    def _on_set_query(self, query: zenoh.Query) -> None:
        try:
            (sender,), _ = self.link.split(query.key_expr, "set", 1)
            obj = json.loads(query.payload.to_bytes() if query.payload is not None else b"")
            if not isinstance(obj, dict) or not isinstance(obj.get("set"), str):
                raise ValueError("not {set, on}")
            set_id, on = obj["set"], obj.get("on")
            if not isinstance(on, bool):
                raise ValueError(f"on = {on!r} is no boolean")
            if not self.link.placement.may_switch(sender, set_id):
                raise ValueError(f"host {sender} may not switch connection set {set_id}")
            with self._lock:
                if set_id in self._active:
                    self._active[set_id] = on
            # The concrete key: the routers let this host reply only on its own keys.
            query.reply(self.link.key("set", sender, self.link.host, self.link.node), b"ok")
        except (ValueError, KeyError, TypeError) as e:
            log.warning("%s: refused a set switch on %s: %s", self.link.node, query.key_expr, e)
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
            self.link.session.put(self.link.key("out", self.link.host, path=src), text.encode())

    def subscribe(self, dst: str, deliver: Callable[[object], None]) -> None:
        if _owner(dst) not in self.local:
            return
        self._subscribers.setdefault(dst, []).append(deliver)
        for r in self._routes_to.get(dst, ()):
            if r.src not in self._subscribed_src:
                self._subscribed_src.add(r.src)
                sub = self.link.session.declare_subscriber(self._out_key(r.src), self._data_cb(r.src))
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
            _, src = self.link.split(query.key_expr, "out", 1)
            with self._lock:
                have = self._latest.get(src)
            if have is not None and _owner(src) in self.local:
                self.pulls_served += 1
                query.reply(self._out_key(src), json.dumps([have[0], have[1], have[2]]).encode())
        except ValueError as e:
            log.warning("%s: refused a pull on %s: %s", self.link.node, query.key_expr, e)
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
                call = self.link.call(self._out_key(r.src), b"")
                cand = None
                for rep in call.replies:
                    try:
                        t, seq, text = json.loads(rep)
                        cand = (float(t), int(seq), str(text))
                        json.loads(cand[2])
                    except (ValueError, TypeError):
                        log.warning("%s: undecodable pull reply from %s", self.link.node, r.src)
                        cand = None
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
