"""The control plane of a node: requests, group reports and controller events between the
supervisors and controllers of a distributed run.

Keys (``P`` = the link's prefix; instance paths with ``.`` written as ``/``; ``F`` the
asking host, ``H`` the host of ``<path>``, see :mod:`dcagen.dist.acl`)::

    P/ep/F/H/<path>  queryable: control requests (Init/Start/Stop) and group reports to the
                     supervisor or controller at <path>; the reply is the answer
    P/ev/H/<path>    put: done/fail of the controller at <path>, to its supervisor (which
                     subscribes to each child's key)

What a receiver accepts (the routers' ACL has already bound ``F`` and ``H`` to the sender's
certificate): a request to ``<path>`` only from its parent's host or the runner's, and only
about ``<path>``; a group report only from the reporting group's host, to its parent; an
event on ``P/ev/H/<path>`` only about ``<path>``; a reply only of the type the request
calls for, about its target. Anything else is refused and logged, never raised.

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
from dcagen.dist.wire import Op, WireError, decode, encode
from dcagen.runtime.messages import Ended, Init, Ready, Reply, Report, Request, Start, Started, Stop, Stopped
from dcagen.runtime.trace import EventKind
from dcagen.runtime.transport import Endpoint

log = logging.getLogger("dca.dist")

#: ``trace(kind, instance, reason=...)``: how the control plane records a label
TraceFn = Callable[..., None]

#: the reply each request calls for
_REPLY_TYPES: dict[type, type | tuple[type, ...]] = {Init: Ready, Start: (Started, Ended), Stop: Stopped}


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
        self._event_pubs: dict[str, Any] = {}  #: source path -> publisher on its event key

    @property
    def endpoints(self) -> Mapping[str, Endpoint]:
        """The endpoints bound in this node, by instance path."""
        return self._endpoints

    def bind(self, address: str, endpoint: Endpoint) -> None:
        if address in self._endpoints:
            raise ValueError(f"address {address!r} is bound twice")
        self._endpoints[address] = endpoint
        s, ln = self.link.session, self.link
        ln.keep(s.declare_queryable(ln.key("ep", "*", ln.host, path=address), self._on_query))
        for child in ln.placement.children(address):
            key = ln.key("ev", ln.host_of(child), path=child)
            ln.keep(s.declare_subscriber(key, self._event_callback(child)))

    def _ep_key(self, target: str) -> str | None:
        host = self.link.host_of(target)
        return self.link.key("ep", self.link.host, host, path=target) if host else None

    # ------------------------------------------------------------ sending
    def request(self, target: str, msg: Request) -> Reply:
        if isinstance(msg, Start):
            self.started[target] = msg.activation
        ep = self._endpoints.get(target)
        if ep is not None:
            return ep.handle(msg)
        key = self._ep_key(target)
        if key is None:
            return self._unreachable(target, msg, "the deployment places it on no host")
        self.messages += 1
        call = self.link.call(key, encode(msg, self.link.tick(), Op.REQ))
        if call.replies:
            try:
                reply, lc, op = decode(call.replies[0])
            except WireError as e:
                return self._unreachable(target, msg, f"bad reply: {e}")
            want = _REPLY_TYPES[type(msg)]
            ok = isinstance(reply, want) and op is Op.NONE
            if not isinstance(reply, Ready | Started | Ended | Stopped) or not ok:
                return self._unreachable(target, msg, f"bad reply: {reply!r} to {msg!r}")
            if reply.source != target:
                return self._unreachable(target, msg, f"bad reply: {reply!r} is not from {target}")
            self.link.tick(lc)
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
        key = self._ep_key(target)
        if key is None:
            log.warning("%s: report %r to %s: no host runs it", self.link.node, msg, target)
            return
        self.messages += 1
        call = self.link.call(key, encode(msg, self.link.tick(), Op.REP))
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
        if self.parents.get(msg.source) != target:
            log.warning("%s: not sending %r: %s is not its parent", self.link.node, msg, target)
            return
        self.messages += 1
        pub = self._event_pubs.get(msg.source)
        if pub is None:
            # One publisher per source, declared at its first event: a put through it skips
            # parsing and routing the key expression each time (a few µs of every hop).
            pub = self.link.session.declare_publisher(self.link.key("ev", self.link.host, path=msg.source))
            self.link.keep(pub)
            self._event_pubs[msg.source] = pub
        pub.put(encode(msg, self.link.tick()))

    def deliver_report(self, target: str, msg: Report) -> None:
        ep = self._endpoints.get(target)
        if ep is not None:
            ep.on_report(msg)

    # ------------------------------------------------------------ receiving
    def _event_callback(self, child: str) -> Callable[[zenoh.Sample], None]:
        target = self.parents.get(child, "")
        post, tick, deliver = self.link.clock.post, self.link.tick, self.deliver_report

        def cb(sample: zenoh.Sample) -> None:
            # Zenoh's thread: decode and check the event here, then hand it to the clock's
            # thread as the last thing done, so that the woken thread finds the GIL free soon.
            item = self._check_event(child, target, sample.payload.to_bytes())
            if item is None:
                return
            report, lc = item

            def run() -> None:
                tick(lc)
                deliver(target, report)

            post(run)

        return cb

    def _check_event(self, child: str, target: str, data: bytes) -> tuple[Report, int] | None:
        """``(report, clock value)`` of an event on ``child``'s key to ``target``, or None
        (refused and logged)."""
        try:
            msg, lc, op = decode(data)
            if not isinstance(msg, Report) or op is not Op.NONE:
                raise WireError(f"{type(msg).__name__} ({op or 'put'}) is no event")
            if msg.source != child:
                raise WireError(f"a report about {msg.source} on {child}'s key")
        except WireError as e:
            log.warning("%s: refused an event from %s to %s: %s", self.link.node, child, target, e)
            return None
        return msg, lc

    def _on_query(self, query: zenoh.Query) -> None:
        # Zenoh thread: hand it to the clock's thread (a waiting call, or the clock's loop).
        self.link.serve_soon(lambda: self._serve(query))

    def _serve(self, query: zenoh.Query) -> None:
        node = self.link.node
        target = "?"
        try:
            (sender, _), target = self.link.split(query.key_expr, "ep", 2)
            payload = query.payload.to_bytes() if query.payload is not None else b""
            msg, lc, op = decode(payload)
            ep = self._endpoints.get(target)
            if ep is None:
                query.reply_err(f"{target} is not bound in node {node}".encode())
                return
            pl = self.link.placement
            if op is Op.REP and isinstance(msg, Report):
                if not pl.may_report(sender, msg.source, target):
                    raise WireError(f"host {sender} may not report {msg.source}'s end to {target}")
                self.link.tick(lc)
                ep.on_report(msg)
                answer: Any = Stopped(target, note="ack")
            elif op is Op.REQ and isinstance(msg, Init | Start | Stop):
                if msg.target != target:
                    raise WireError(f"a request for {msg.target} on {target}'s key")
                if not pl.may_request(sender, target):
                    raise WireError(f"host {sender} may not send requests to {target}")
                self.link.tick(lc)
                answer = ep.handle(msg)
            else:
                raise WireError(f"{type(msg).__name__} is no request")
            query.reply(query.key_expr, encode(answer, self.link.tick()))
        except (WireError, ValueError) as e:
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
