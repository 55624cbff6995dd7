"""The control plane of a node: requests, group reports and controller events between the
supervisors and controllers of a distributed run.

Keys (``P`` = the link's prefix; instance paths with ``.`` written as ``/``)::

    P/ep/<path>   queryable: control requests (Init/Start/Stop) and group reports to the
                  supervisor or controller at <path>; the reply is the answer
    P/ev/<path>   put: done/fail of a controller, to its supervisor at <path>

Requests and group reports are *synchronous* queries (:meth:`Link.call`): the caller waits
for the reply and meanwhile serves what reaches its own node, so a reaction runs depth first
across nodes exactly as the embedded transport runs it in one process. Controller events
are one-way puts, queued on the receiving node's clock and handled after the current
reaction (run-to-completion, §4). An endpoint bound in this node is called directly.

A target that cannot be reached gets the answer that keeps the run going and says why:
``Ready`` with the reason for ``Init``, ``Started`` followed by ``fail(target)`` for
``Start`` (the child counts as started and fails at once), ``Stopped`` for ``Stop``.
:meth:`ControlPlane.fail_child` is that ``fail``, also used when a started child's process
is lost (:mod:`dcagen.dist.liveness`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import Any

import zenoh

from dcagen.dist.link import Link
from dcagen.dist.wire import WireError, decode, encode
from dcagen.runtime.messages import Ended, Init, Ready, Reply, Report, Request, Start, Started, Stop, Stopped
from dcagen.runtime.trace import EventKind
from dcagen.runtime.transport import Endpoint

log = logging.getLogger("dca.dist")

#: ``trace(kind, instance, reason=...)``: how the control plane records a label
TraceFn = Callable[..., None]


class ControlPlane:
    """Control messages of one node (see the module docs). ``parents`` maps each instance
    path to its parent's (``""``: the runtime); ``groups`` are the paths of the groups."""

    def __init__(
        self, link: Link, *, parents: Mapping[str, str], groups: frozenset[str], trace: TraceFn
    ) -> None:
        self.link = link
        self.parents = parents
        self.groups = groups
        self._trace = trace
        self._endpoints: dict[str, Endpoint] = {}
        #: child path -> activation of its last Start sent from here (a lost child's ``fail``)
        self.started: dict[str, int] = {}
        self.messages = 0  #: control messages sent to other nodes

    @property
    def endpoints(self) -> Mapping[str, Endpoint]:
        """The endpoints bound in this node, by instance path."""
        return self._endpoints

    def bind(self, address: str, endpoint: Endpoint) -> None:
        if address in self._endpoints:
            raise ValueError(f"address {address!r} is bound twice")
        self._endpoints[address] = endpoint
        s, ln = self.link.session, self.link
        ln.keep(s.declare_queryable(ln.key("ep", address), self._on_query))
        ln.keep(s.declare_subscriber(ln.key("ev", address), self._on_event_sample))

    # ------------------------------------------------------------ sending
    def request(self, target: str, msg: Request) -> Reply:
        if isinstance(msg, Start):
            self.started[target] = msg.activation
        ep = self._endpoints.get(target)
        if ep is not None:
            return ep.handle(msg)
        self.messages += 1
        call = self.link.call(self.link.key("ep", target), encode(msg, self.link.tick(), op="req"))
        if call.replies:
            try:
                reply, lc, _ = decode(call.replies[0])
            except WireError as e:
                return self._unreachable(target, msg, f"bad reply: {e}")
            self.link.tick(lc)
            assert isinstance(reply, Ready | Started | Ended | Stopped)
            return reply
        why = "; ".join(call.errors) or "no process answers for it (not started, or dead)"
        return self._unreachable(target, msg, why)

    def _unreachable(self, target: str, msg: Request, why: str) -> Reply:
        reason = f"{target} is unreachable: {why}"
        log.warning("%s: %s", self.link.node, reason)
        if isinstance(msg, Init):
            return Ready(target, 0, reason)
        if isinstance(msg, Start):
            # The child counts as started and fails at once: an event from the world.
            act = msg.activation
            self.link.clock.post(lambda: self.fail_child(target, act, reason))
            return Started(target)
        return Stopped(target, note=reason)

    def report(self, target: str, msg: Report) -> None:
        ep = self._endpoints.get(target)
        if ep is not None:
            ep.on_report(msg)
            return
        self.messages += 1
        call = self.link.call(self.link.key("ep", target), encode(msg, self.link.tick(), op="rep"))
        if not call.replies:
            log.warning(
                "%s: report %r to %s was not acknowledged: %s",
                self.link.node,
                msg,
                target,
                "; ".join(call.errors) or "nobody answers",
            )
        else:
            try:
                _, lc, _ = decode(call.replies[0])
                self.link.tick(lc)
            except WireError:
                pass

    def event(self, target: str, msg: Report) -> None:
        if target in self._endpoints:
            # Queued like the embedded transport: after the current reaction.
            self.link.clock.post(lambda: self.deliver_report(target, msg))
            return
        self.messages += 1
        self.link.session.put(self.link.key("ev", target), encode(msg, self.link.tick()))

    def deliver_report(self, target: str, msg: Report) -> None:
        ep = self._endpoints.get(target)
        if ep is not None:
            ep.on_report(msg)

    # ------------------------------------------------------------ receiving
    def _on_event_sample(self, sample: zenoh.Sample) -> None:
        target = self.link.path_in(sample.key_expr, "ev")
        try:
            msg, lc, _ = decode(sample.payload.to_bytes())
        except WireError as e:
            log.warning("%s: refused an event to %s: %s", self.link.node, target, e)
            return
        if not isinstance(msg, Report):
            log.warning(
                "%s: refused an event to %s: %s is no report", self.link.node, target, type(msg).__name__
            )
            return
        report = msg

        def deliver() -> None:
            self.link.tick(lc)
            self.deliver_report(target, report)

        self.link.clock.post(deliver)

    def _on_query(self, query: zenoh.Query) -> None:
        # Zenoh thread: hand it to the clock's thread (a waiting call, or the clock's loop).
        self.link.serve_soon(lambda: self._serve(query))

    def _serve(self, query: zenoh.Query) -> None:
        node = self.link.node
        target = self.link.path_in(query.key_expr, "ep")
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            msg, lc, obj = decode(payload)
            self.link.tick(lc)
            ep = self._endpoints.get(target)
            if ep is None:
                query.reply_err(f"{target} is not bound in node {node}".encode())
                return
            if obj.get("op") == "rep" and isinstance(msg, Report):
                ep.on_report(msg)
                answer: Any = Stopped(target, note="ack")
            elif isinstance(msg, Init | Start | Stop):
                answer = ep.handle(msg)
            else:
                raise WireError(f"{type(msg).__name__} is no request")
            query.reply(query.key_expr, encode(answer, self.link.tick()))
        except WireError as e:
            log.warning("%s: refused a message to %s: %s", node, target, e)
            query.reply_err(str(e).encode())
        except Exception as e:  # the endpoint raised (e.g. ConcurrentUse): the caller gets the reason
            log.exception("%s: %s raised while handling a message", node, target)
            query.reply_err(f"{target} raised {type(e).__name__}: {e}".encode())
        finally:
            query.drop()

    # ------------------------------------------------------------ a child that cannot answer
    def fail_child(self, path: str, activation: int, reason: str) -> None:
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
            self._trace(EventKind.FAIL, path, reason=reason)
        self.deliver_report(parent, Report(path, activation, 0, reason=reason))
