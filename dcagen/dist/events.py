"""Controller events on their fast path: the control plane every node's transport uses.

An event (a controller's ``done``/``fail``, one ``put`` to its supervisor's node) is the
one message of a run whose latency is its whole cost: nothing else is waiting on the wire
at that moment, and the threads that carry it have mostly just woken up, with cold caches,
where each Python step costs several times what it costs in a loop. So both ends do what
:class:`~dcagen.dist.control.ControlPlane` does with less work per event, everything it
looks up resolved once per source:

* sending (:meth:`EventPlane.event`): per source, the parent it was checked against, its
  publisher's ``put`` and its :class:`~dcagen.dist.wire.EventCodec` (the record's constant
  head and source as bytes, one pack) — one dict lookup, the clock's tick, the pack, the put;
* receiving (:meth:`EventPlane._event_callback`): per child, the codec that accepts exactly
  the well-formed events about that child (:meth:`EventCodec.decode
  <dcagen.dist.wire.EventCodec.decode>`) and the receiving supervisor's ``on_report``;
  anything that codec does not accept goes through :meth:`ControlPlane._check_event
  <dcagen.dist.control.ControlPlane._check_event>`, which accepts what it accepts and
  refuses and logs the rest with the reason. What is accepted is therefore exactly what
  the control plane accepts (a test checks it on arbitrary bytes).

The checks stay those of :mod:`dcagen.dist.control`: an event leaves only for the sender's
parent, and a receiver takes only a :class:`~dcagen.runtime.messages.Report` put on the key
of the child it names, with a valid clock value. :class:`InlineEventsPlane` is the same plane
in a node of supervisors, which hands events over with :meth:`WallClock.run_or_post
<dcagen.runtime.clock.WallClock.run_or_post>` instead of :meth:`Clock.post
<dcagen.runtime.clock.Clock.post>` (see :mod:`dcagen.dist.zenoh_transport`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping

import zenoh

from dcagen.dist.control import ControlPlane, TraceFn
from dcagen.dist.link import Link
from dcagen.dist.wire import EventCodec
from dcagen.runtime.clock import WallClock
from dcagen.runtime.messages import Report
from dcagen.runtime.transport import Endpoint

__all__ = ["EventPlane", "InlineEventsPlane"]


class EventPlane(ControlPlane):
    """A :class:`ControlPlane` whose events take the fast path (see the module docs);
    ``hand_over`` gives a checked event to the clock (default: the clock's ``post``)."""

    def __init__(
        self,
        link: Link,
        *,
        parents: Mapping[str, str],
        groups: frozenset[str],
        trace: TraceFn,
        hand_over: Callable[[Callable[[], None]], object] | None = None,
    ) -> None:
        super().__init__(link, parents=parents, groups=groups, trace=trace)
        self._hand_over = link.clock.post if hand_over is None else hand_over
        #: source path -> (its parent, the function that sends one of its events)
        self._senders: dict[str, tuple[str, Callable[[Report], None]]] = {}

    def bind(self, address: str, endpoint: Endpoint) -> None:
        super().bind(address, endpoint)
        # An event to an endpoint bound here from now on is delivered here: the senders that
        # were built for a remote parent are built again (binding ends before events start).
        self._senders.clear()

    # ------------------------------------------------------------ sending
    def event(self, target: str, msg: Report) -> None:
        sender = self._senders.get(msg.source)
        if sender is not None and sender[0] == target:
            self.messages += 1
            sender[1](msg)
            return
        if target in self._endpoints or self.parents.get(msg.source) != target:
            super().event(target, msg)  # delivered here, or refused and logged
            return
        send = self._sender(msg.source)
        self._senders[msg.source] = (target, send)
        self.messages += 1
        send(msg)

    def _sender(self, source: str) -> Callable[[Report], None]:
        """The function that puts an event about ``source`` on its key (a publisher declared
        once: a put through it skips parsing and routing the key expression each time)."""
        link = self.link
        pub = link.session.declare_publisher(link.key("ev", link.host, path=source))
        link.keep(pub)
        put, pack, tick = pub.put, EventCodec(source).encode, link.tick

        def send(msg: Report) -> None:
            put(pack(msg, tick()))

        return send

    # ------------------------------------------------------------ receiving
    def _event_callback(self, child: str) -> Callable[[zenoh.Sample], None]:
        # Made by bind() for each child of an endpoint it has just recorded: the receiving
        # supervisor is resolved here, once (an address is never bound twice).
        target = self.parents.get(child, "")
        ep = self._endpoints.get(target)
        deliver: Callable[[Report], None] = (
            ep.on_report if ep is not None else functools.partial(self.deliver_report, target)
        )
        fast, check = EventCodec(child).decode, self._check_event
        hand_over, tick = self._hand_over, self.link.tick

        def cb(sample: zenoh.Sample) -> None:
            # Zenoh's thread: decode and check the event here, then hand it over as the last
            # thing done (a woken clock thread then finds the GIL free soon).
            data = sample.payload.to_bytes()
            item = fast(data)
            if item is None:
                item = check(child, target, data)  # accepted as the control plane does, or refused and logged
                if item is None:
                    return
            report, lc = item

            def run() -> None:
                tick(lc)
                deliver(report)

            hand_over(run)

        return cb


class InlineEventsPlane(EventPlane):
    """The control plane of a node that binds only supervisors, on the wall clock: a checked
    event reaches its supervisor through :meth:`WallClock.run_or_post` (at once, on the Zenoh
    thread that received it, when the clock is idle; see :mod:`dcagen.dist.zenoh_transport`)."""

    def __init__(
        self,
        link: Link,
        clock: WallClock,
        *,
        parents: Mapping[str, str],
        groups: frozenset[str],
        trace: TraceFn,
    ) -> None:
        super().__init__(link, parents=parents, groups=groups, trace=trace, hand_over=clock.run_or_post)
        self.wall = clock
