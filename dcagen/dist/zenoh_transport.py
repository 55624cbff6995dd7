"""A :class:`~dcagen.runtime.Transport` over Eclipse Zenoh: one run spread over OS processes.

Each OS process of a distributed run (a *node*) holds a :class:`ZenohTransport` and
the whole :class:`~dcagen.runtime.Runtime` object graph, but only the endpoints in
its ``local`` set are bound: the others live in other nodes and are reached
through Zenoh. Same supervisors, same controllers, same messages as the embedded
run — only the delivery differs.

Key layout (``P`` = ``dca/<system>``; instance paths with ``.`` written as ``/``)::

    P/ep/<path>          queryable: control requests (Init/Start/Stop) and group reports
                         to the supervisor or controller at <path>; the reply is the answer
    P/ev/<path>          put: done/fail of a controller, to its supervisor at <path>
    P/out/<path>/<Port>  put: a data sample of an output port (push connections);
                         queryable on the source's node: its latest value (pull connections)
    P/set/<node>         queryable: connection-set switches, answered by every node
    P/alive/<path>       liveliness token of every bound endpoint (the nameserver)
    P/trace/<node>       put: every trace label, stamped with a Lamport clock
    P/ctl/shutdown       put: the run is over, nodes exit

Ordering. Requests and group reports are *synchronous* queries: the caller waits for
the reply, and while it waits it serves the requests and reports that reach its own
node (so a reaction that crosses nodes several times does not deadlock). A reaction
therefore runs depth first across nodes exactly as the embedded transport runs it in
one process; a hybrid logical clock (Lamport's, kept near real time) carried by every
message orders the labels of the
nodes into that same sequence (:meth:`ZenohTransport.merged_trace`). Controller
events are one-way puts, queued on the receiving node's clock and handled after the
current reaction (run-to-completion, §4). Connection-set switches are queries
answered by every node, so a set is active everywhere before the start request that
follows it is sent.

Faults. A node watches the liveliness tokens. When the token of a child that a local
supervisor started disappears (its process died, or its host's lease expired), the
supervisor receives ``fail(child)`` with the reason. When the token of the parent of
a local endpoint disappears, :attr:`ZenohTransport.orphaned` is set (the node stops
its controllers and exits: no orphan processes).

Threads. Zenoh calls back on its own threads; those only put items on a queue or
post to the clock. Every supervisor and controller method runs on the thread that
runs the clock, as in the embedded run.
"""

from __future__ import annotations

import functools
import json
import logging
import queue
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import zenoh

from dcagen.dist.wire import WireError, decode, encode, key_chunk, path_of_chunk
from dcagen.runtime.clock import Clock
from dcagen.runtime.messages import (
    Ended,
    Init,
    Ready,
    Reply,
    Report,
    Request,
    Start,
    Started,
    Stop,
    Stopped,
)
from dcagen.runtime.trace import EventKind, TraceEvent, TraceSink
from dcagen.runtime.transport import Endpoint, Route, Transport

log = logging.getLogger("dca.dist")


class TransportError(RuntimeError):
    """A node could not reach another one (the message names which and why)."""


@dataclass
class _Call:
    replies: list[bytes] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    done: bool = False


@dataclass(frozen=True)
class StampedEvent:
    """A trace event with the Lamport stamp and node that ordered it."""

    lc: int
    node: str
    seq: int
    event: TraceEvent


class ZenohTransport(Transport):
    """The transport of one node (see the module docs).

    ``local`` holds the instance paths bound in this node (``""`` is the runtime, the
    root's parent). ``parents`` maps each instance path to its parent's path (from the
    deployment): the node uses it to turn a lost child into ``fail(child)`` and a lost
    parent into :attr:`orphaned`. ``collect`` makes the node keep every node's trace
    (the runner does). ``epoch`` is the wall-clock time trace times count from.
    """

    def __init__(
        self,
        session: zenoh.Session,
        system: str,
        node: str,
        clock: Clock,
        *,
        local: Iterable[str],
        parents: Mapping[str, str | None] | None = None,
        groups: Iterable[str] = (),
        sinks: Sequence[TraceSink] = (),
        collect: bool = False,
        epoch: float | None = None,
        request_timeout: float = 10.0,
    ) -> None:
        self.session = session
        self.system = system
        self.node = node
        self.prefix = f"dca/{system}"
        self.clock = clock
        self.local = frozenset(local)
        self.parents: dict[str, str] = {k: (v if v is not None else "") for k, v in (parents or {}).items()}
        self.groups = frozenset(groups)
        self.epoch = time.time() if epoch is None else epoch
        self.request_timeout = request_timeout
        self._sinks = list(sinks)
        self._lc = 0
        self._seq = 0
        self._lock = threading.Lock()
        self._inbox: queue.Queue[tuple[Any, ...]] = queue.Queue()
        self._calls: dict[int, _Call] = {}
        self._call_ids = 0
        self._depth = 0
        self._endpoints: dict[str, Endpoint] = {}
        self._decls: list[Any] = []  # keep declared Zenoh entities alive
        self._tokens: dict[str, Any] = {}
        # data plane
        self._routes_from: dict[str, list[Route]] = {}
        self._routes_to: dict[str, list[Route]] = {}
        self._active: dict[str, bool] = {}
        self._latest: dict[str, tuple[float, int, str]] = {}  # src -> (time, write seq, JSON)
        self._write_seq = 0
        self._subscribers: dict[str, list[Callable[[object], None]]] = {}
        self._subscribed_src: set[str] = set()
        # faults
        self.alive: set[str] = set()
        self._started: dict[str, int] = {}  # child path -> activation of its last Start sent from here
        self.orphaned = ""  #: why this node has lost its parent ("" while it has not)
        self.shutdown_requested = False
        self._on_lost: list[Callable[[str], None]] = []
        # trace collection (the runner)
        self.collected: list[StampedEvent] = []
        self._collect = collect
        # counters (tests and benchmarks)
        self.messages = 0  #: control messages sent to other nodes
        self.data_sent = 0  #: data samples this node put
        self.data_received = 0  #: data samples delivered to this node's inputs
        self.pulls_served = 0  #: pull queries this node answered with a value
        self._declare_common()

    # ================================================================ set-up
    def _declare_common(self) -> None:
        s, P = self.session, self.prefix
        self._decls.append(s.declare_queryable(f"{P}/set/{self.node}", self._on_set_query))
        self._decls.append(s.declare_queryable(f"{P}/out/**", self._on_pull_query))
        self._decls.append(
            s.liveliness().declare_subscriber(f"{P}/alive/**", self._on_liveliness, history=True)
        )
        self._decls.append(s.declare_subscriber(f"{P}/ctl/shutdown", self._on_shutdown))
        if self._collect:
            self._decls.append(s.declare_subscriber(f"{P}/trace/**", self._on_trace_sample))
        self._decls.append(s.liveliness().declare_token(f"{P}/alive/_node/{self.node}"))

    def add_sink(self, sink: TraceSink) -> None:
        self._sinks.append(sink)

    def on_lost(self, fn: Callable[[str], None]) -> None:
        """Call ``fn(path)`` (on the clock's thread) when an endpoint's token disappears."""
        self._on_lost.append(fn)

    def close(self) -> None:
        """Undeclare everything (the session itself is the caller's)."""
        for t in self._tokens.values():
            t.undeclare()
        self._tokens.clear()
        for d in reversed(self._decls):
            try:
                d.undeclare()
            except Exception:  # zenoh raises if the session is already closed
                pass
        self._decls.clear()

    # ================================================================ Lamport clock
    def _tick(self, seen: int = 0) -> int:
        # A hybrid logical clock in microseconds: it respects causality (every message
        # carries it) and otherwise follows real time, so that concurrent labels of
        # different nodes keep the order in which they happened.
        with self._lock:
            self._lc = max(self._lc + 1, int(time.time() * 1e6), seen + 1)
            return self._lc

    # ================================================================ control
    def bind(self, address: str, endpoint: Endpoint) -> None:
        if address not in self.local:
            return  # it lives in another node
        if address in self._endpoints:
            raise ValueError(f"address {address!r} is bound twice")
        self._endpoints[address] = endpoint
        k = key_chunk(address)
        self._decls.append(self.session.declare_queryable(f"{self.prefix}/ep/{k}", self._on_ep_query))
        self._decls.append(self.session.declare_subscriber(f"{self.prefix}/ev/{k}", self._on_event_sample))
        self._tokens[address] = self.session.liveliness().declare_token(f"{self.prefix}/alive/{k}")

    def request(self, target: str, msg: Request) -> Reply:
        if isinstance(msg, Start):
            self._started[target] = msg.activation
        ep = self._endpoints.get(target)
        if ep is not None:
            self._depth += 1
            try:
                return ep.handle(msg)
            finally:
                self._depth -= 1
        self.messages += 1
        call = self._call(f"{self.prefix}/ep/{key_chunk(target)}", encode(msg, self._tick(), op="req"))
        if call.replies:
            try:
                reply, lc, _ = decode(call.replies[0])
            except WireError as e:
                return self._unreachable(target, msg, f"bad reply: {e}")
            self._tick(lc)
            assert isinstance(reply, Ready | Started | Ended | Stopped)
            return reply
        why = "; ".join(call.errors) or "no process answers for it (not started, or dead)"
        return self._unreachable(target, msg, why)

    def _unreachable(self, target: str, msg: Request, why: str) -> Reply:
        reason = f"{target} is unreachable: {why}"
        log.warning("%s: %s", self.node, reason)
        if isinstance(msg, Init):
            return Ready(target, 0, reason)
        if isinstance(msg, Start):
            # The child counts as started and fails at once: an event from the world.
            act = msg.activation
            self.clock.post(lambda: self._fail_child(target, act, reason))
            return Started(target)
        return Stopped(target, note=reason)

    def report(self, target: str, msg: Report) -> None:
        ep = self._endpoints.get(target)
        if ep is not None:
            self._depth += 1
            try:
                ep.on_report(msg)
            finally:
                self._depth -= 1
            return
        self.messages += 1
        call = self._call(f"{self.prefix}/ep/{key_chunk(target)}", encode(msg, self._tick(), op="rep"))
        if not call.replies:
            log.warning(
                "%s: report %r to %s was not acknowledged: %s",
                self.node,
                msg,
                target,
                "; ".join(call.errors) or "nobody answers",
            )
        else:
            try:
                _, lc, _ = decode(call.replies[0])
                self._tick(lc)
            except WireError:
                pass

    def event(self, target: str, msg: Report) -> None:
        if target in self._endpoints:
            # Queued like the embedded transport: after the current reaction.
            self.clock.post(lambda: self._deliver_report(target, msg))
            return
        self.messages += 1
        self.session.put(f"{self.prefix}/ev/{key_chunk(target)}", encode(msg, self._tick()))

    def _on_event_sample(self, sample: zenoh.Sample) -> None:
        target = path_of_chunk(str(sample.key_expr)[len(self.prefix) + 4 :])
        try:
            msg, lc, _ = decode(sample.payload.to_bytes())
        except WireError as e:
            log.warning("%s: refused an event to %s: %s", self.node, target, e)
            return
        if not isinstance(msg, Report):
            log.warning("%s: refused an event to %s: %s is no report", self.node, target, type(msg).__name__)
            return
        report = msg

        def deliver() -> None:
            self._tick(lc)
            self._deliver_report(target, report)

        self.clock.post(deliver)

    def _deliver_report(self, target: str, msg: Report) -> None:
        ep = self._endpoints.get(target)
        if ep is None:
            return
        self._depth += 1
        try:
            ep.on_report(msg)
        finally:
            self._depth -= 1

    # ---------------------------------------------------------------- queries and the pump
    def _call(self, key: str, payload: bytes, *, all_targets: bool = False) -> _Call:
        """Send a query and wait for its end, serving this node's own requests meanwhile."""
        with self._lock:
            self._call_ids += 1
            cid = self._call_ids
        call = _Call()
        self._calls[cid] = call
        inbox = self._inbox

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
            zenoh.handlers.Callback(on_reply, on_done),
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
                try:
                    item = inbox.get(timeout=min(left, 0.5))
                except queue.Empty:
                    continue
                self._dispatch(item)
        finally:
            del self._calls[cid]
        return call

    def _dispatch(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind in ("reply", "error", "done"):
            call = self._calls.get(item[1])
            if call is None:
                return  # the caller gave up on it
            if kind == "reply":
                call.replies.append(item[2])
            elif kind == "error":
                call.errors.append(str(item[2]))
            else:
                call.done = True
        elif kind == "query":
            self._serve(item[1])

    def _drain(self) -> None:
        """At the top of the clock loop: serve whatever queries arrived."""
        while True:
            try:
                item = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._dispatch(item)

    def _on_ep_query(self, query: zenoh.Query) -> None:
        # Zenoh thread: hand it to the clock's thread (the pump, or the loop via _drain).
        self._inbox.put(("query", query))
        self.clock.post(self._drain)

    def _serve(self, query: zenoh.Query) -> None:
        target = path_of_chunk(str(query.key_expr)[len(self.prefix) + 4 :])
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            msg, lc, obj = decode(payload)
            self._tick(lc)
            ep = self._endpoints.get(target)
            if ep is None:
                query.reply_err(f"{target} is not bound in node {self.node}".encode())
                return
            self._depth += 1
            try:
                if obj.get("op") == "rep" and isinstance(msg, Report):
                    ep.on_report(msg)
                    answer: Any = Stopped(target, note="ack")
                elif isinstance(msg, Init | Start | Stop):
                    answer = ep.handle(msg)
                else:
                    raise WireError(f"{type(msg).__name__} is no request")
            finally:
                self._depth -= 1
            query.reply(query.key_expr, encode(answer, self._tick()))
        except WireError as e:
            log.warning("%s: refused a message to %s: %s", self.node, target, e)
            query.reply_err(str(e).encode())
        except Exception as e:  # the endpoint raised (e.g. ConcurrentUse): the caller gets the reason
            log.exception("%s: %s raised while handling a message", self.node, target)
            query.reply_err(f"{target} raised {type(e).__name__}: {e}".encode())
        finally:
            query.drop()

    # ================================================================ data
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
        self._call(f"{self.prefix}/set/*", payload, all_targets=True)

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

    def publish(self, src: str, value: object) -> None:
        text = json.dumps(value, default=_jsonable)
        self._write_seq += 1
        with self._lock:
            self._latest[src] = (time.time(), self._write_seq, text)
        routes = self._routes_from.get(src, ())
        if routes and self._routes_active(routes):
            self.data_sent += 1
            self.session.put(f"{self.prefix}/out/{key_chunk(src)}", text.encode())

    def subscribe(self, dst: str, deliver: Callable[[object], None]) -> None:
        owner = dst.rsplit(".", 1)[0]
        if owner not in self.local:
            return
        self._subscribers.setdefault(dst, []).append(deliver)
        for r in self._routes_to.get(dst, ()):
            if r.src not in self._subscribed_src:
                self._subscribed_src.add(r.src)
                self._decls.append(
                    self.session.declare_subscriber(
                        f"{self.prefix}/out/{key_chunk(r.src)}", self._data_cb(r.src)
                    )
                )

    def _data_cb(self, src: str) -> Callable[[zenoh.Sample], None]:
        def cb(sample: zenoh.Sample) -> None:
            self._on_data(src, sample.payload.to_bytes())

        return cb

    def _on_data(self, src: str, data: bytes) -> None:
        try:
            value = json.loads(data)
        except ValueError:
            log.warning("%s: undecodable data sample from %s", self.node, src)
            return
        self.clock.post(lambda: self._deliver_data(src, value))

    def _deliver_data(self, src: str, value: object) -> None:
        for r in self._routes_from.get(src, ()):
            if self._active.get(r.set_id):
                for deliver in self._subscribers.get(r.dst, ()):
                    self.data_received += 1
                    deliver(value)

    def _on_pull_query(self, query: zenoh.Query) -> None:
        try:
            src = path_of_chunk(str(query.key_expr)[len(self.prefix) + 5 :])
            with self._lock:
                have = self._latest.get(src)
            if have is not None and src.rsplit(".", 1)[0] in self.local:
                self.pulls_served += 1
                query.reply(query.key_expr, json.dumps([have[0], have[1], have[2]]).encode())
        finally:
            query.drop()

    def pull(self, dst: str) -> tuple[bool, object]:
        best: tuple[float, int, str] | None = None
        for r in self._routes_to.get(dst, ()):
            if not self._active.get(r.set_id):
                continue
            if r.src.rsplit(".", 1)[0] in self.local:
                with self._lock:
                    cand = self._latest.get(r.src)
            else:
                call = self._call(f"{self.prefix}/out/{key_chunk(r.src)}", b"")
                cand = None
                for rep in call.replies:
                    t, seq, text = json.loads(rep)
                    cand = (float(t), int(seq), str(text))
            if cand is not None and (best is None or cand[:2] > best[:2]):
                best = cand
        if best is None:
            return False, None
        return True, json.loads(best[2])

    def is_fed(self, dst: str) -> bool:
        return self._routes_active(self._routes_to.get(dst, ()))

    # ================================================================ trace
    def trace(
        self, kind: EventKind, instance: str, *, reason: str = "", value: str = "", note: str = ""
    ) -> None:
        lc = self._tick()
        ev = TraceEvent(self._seq, time.time() - self.epoch, kind, instance, reason, value, note)
        self._seq += 1
        for sink in self._sinks:
            sink(ev)
        stamped = StampedEvent(lc, self.node, ev.seq, ev)
        if self._collect:
            with self._lock:
                self.collected.append(stamped)
        else:
            body = {"lc": lc, "node": self.node, "ev": ev.to_json()}
            self.session.put(f"{self.prefix}/trace/{self.node}", json.dumps(body).encode())

    def _on_trace_sample(self, sample: zenoh.Sample) -> None:
        try:
            body = json.loads(sample.payload.to_bytes())
            ev = TraceEvent.from_json(body["ev"])
            st = StampedEvent(int(body["lc"]), str(body["node"]), ev.seq, ev)
        except (ValueError, KeyError, TypeError):
            log.warning("%s: undecodable trace sample on %s", self.node, sample.key_expr)
            return
        with self._lock:
            self.collected.append(st)

    def merged_trace(self) -> list[TraceEvent]:
        """Every node's labels in Lamport order (ties: node name, then the node's own order),
        renumbered from 0: for one reaction chain this is the embedded run's order."""
        with self._lock:
            items = sorted(self.collected, key=lambda s: (s.lc, s.node, s.seq))
        out = []
        for i, s in enumerate(items):
            e = s.event
            out.append(TraceEvent(i, e.time, e.kind, e.instance, e.reason, e.value, e.note))
        return out

    # ================================================================ faults and shutdown
    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        chunk = str(sample.key_expr)[len(self.prefix) + 7 :]
        if chunk.startswith("_node/"):
            return
        path = path_of_chunk(chunk)
        if sample.kind == zenoh.SampleKind.PUT:
            with self._lock:
                self.alive.add(path)
            return
        with self._lock:
            self.alive.discard(path)
        self.clock.post(lambda: self._lost(path))

    def _lost(self, path: str) -> None:
        """``path``'s process died or its host became unreachable (its token disappeared)."""
        for fn in self._on_lost:
            fn(path)
        if path in self._started:
            reason = f"lost: the process of {path} died or its host became unreachable"
            self._fail_child(path, self._started[path], reason)
        for mine in self._endpoints:
            if mine and self.parents.get(mine) == path and not self.orphaned:
                why = f"the supervisor {path} of {mine} is gone"
                # At the end of a run the parent may exit (on shutdown) before the shutdown
                # reaches this node by another route: give it a moment to arrive.
                self.clock.call_later(0.2, functools.partial(self._orphan, why))
                return

    def _orphan(self, why: str) -> None:
        if self.shutdown_requested or self.orphaned:
            return
        self.orphaned = why
        log.warning("%s: %s", self.node, why)
        self.clock.halt()

    def check_parents(self, *, since: float, grace: float) -> None:
        """Orphan this node if a local endpoint's parent has not been seen ``grace`` seconds
        after ``since`` (``time.monotonic()``): its runner died before this node came up,
        so no token loss will ever tell it."""
        if self.orphaned or time.monotonic() - since < grace:
            return
        with self._lock:
            alive = set(self.alive)
        for mine in self._endpoints:
            parent = self.parents.get(mine)
            if mine and parent is not None and parent not in alive:
                self._orphan(f"the supervisor {parent or 'runner'} of {mine} never appeared")
                return

    def _fail_child(self, path: str, activation: int, reason: str) -> None:
        """``fail(path)`` for a child of a local supervisor that can no longer answer.

        A controller's ``fail`` is recorded by its supervisor when it handles the report;
        a group's is recorded by the group's own supervisor, which is gone, so it is
        recorded here on its behalf."""
        parent = self.parents.get(path)
        ep = self._endpoints.get(parent) if parent is not None else None
        if parent is None or ep is None:
            return
        running = getattr(ep, "running_children", None)
        if path in self.groups and callable(running) and path in running():
            self.trace(EventKind.FAIL, path, reason=reason)
        self._deliver_report(parent, Report(path, activation, 0, reason=reason))

    def _on_shutdown(self, sample: zenoh.Sample) -> None:
        self.shutdown_requested = True
        self.clock.halt()

    def request_shutdown(self) -> None:
        """Tell every node of the run to exit."""
        self.session.put(f"{self.prefix}/ctl/shutdown", b"1")

    def wait_alive(self, paths: Iterable[str], timeout: float) -> set[str]:
        """Wait until every path's token is up; returns the ones still missing."""
        want = set(paths)
        deadline = time.monotonic() + timeout
        while True:
            with self._lock:
                missing = want - self.alive
            if not missing or time.monotonic() >= deadline:
                return missing
            time.sleep(0.01)


def _jsonable(obj: object) -> object:
    tolist = getattr(obj, "tolist", None)  # numpy arrays and scalars
    if callable(tolist):
        return tolist()
    return repr(obj)
