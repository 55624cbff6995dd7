"""A :class:`~dcagen.runtime.Transport` over Eclipse Zenoh: one run spread over OS processes.

Each OS process of a distributed run (a *node*) holds a :class:`ZenohTransport` and
the whole :class:`~dcagen.runtime.Runtime` object graph, but only the endpoints in
its ``local`` set are bound: the others live in other nodes and are reached
through Zenoh. Same supervisors, same controllers, same messages as the embedded
run — only the delivery differs.

The transport is the runtime's interface over five parts, each in its own module:

* :mod:`dcagen.dist.acl` — the key layout (every key names the host that owns it), the
  routers' access control, and the placement every receiver checks senders against;
* :mod:`dcagen.dist.link` — the session, the key prefix ``dca/<system>``, the hybrid
  logical clock every message carries, and the query pump (a node waiting for a reply
  serves the queries that reach it, so reactions crossing nodes do not deadlock);
* :mod:`dcagen.dist.control` — requests, group reports and controller events
  (``P/ep/...``, ``P/ev/...``); its events take the fast path of :mod:`dcagen.dist.events`
  (the same checks, everything resolved once per source);
* :mod:`dcagen.dist.data` — connection sets and port samples (``P/out/...``, ``P/set/...``);
* :mod:`dcagen.dist.tracing` — stamped labels and the runner's merged trace (``P/trace/...``);
* :mod:`dcagen.dist.liveness` — liveliness tokens, lost children and parents, shutdown
  (``P/alive/...``, ``P/ctl/shutdown``).

Threads. Zenoh calls back on its own threads (a reply to a request on its network thread,
the rest on Python threads of Zenoh's, one per subscriber or queryable); those do no more
than decode and check an event, put a query or a reply on the link's inbox, and post to the
clock. Every controller method runs on the thread that runs the clock, as in the embedded
run: never on Zenoh's (a controller may hold what only its own thread may use, such as a
signal handler or a GL context). So does every supervisor method, but in a node made with
``inline_events`` on the wall clock (:class:`~dcagen.dist.events.InlineEventsPlane`): there a supervisor whose
clock is idle reacts to an event on the Zenoh thread that received it, in the clock's turn
(never beside one of the clock's callbacks, never before one that is due:
:meth:`WallClock.run_or_post <dcagen.runtime.clock.WallClock.run_or_post>`), which saves the
event hop one wake-up of a thread. Such a node binds no controller (:meth:`ZenohTransport.bind`
refuses one); with the default placement (one node per instance) every supervisor's node is
one. The reaction may make requests and wait for their replies there: a reply comes on
Zenoh's network thread and a query to this node on its queryable's own thread, which the
waiting call serves (:meth:`Link.call <dcagen.dist.link.Link.call>`). Queries are never
handled this way: a queryable's thread waiting for a reply would hold back a nested query
to the same endpoint (a child reporting its end while its parent waits for its ``Started``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence

import zenoh

from dcagen.dist.acl import Placement
from dcagen.dist.control import ControlPlane
from dcagen.dist.data import DataPlane
from dcagen.dist.events import EventPlane, InlineEventsPlane
from dcagen.dist.link import Link
from dcagen.dist.liveness import Liveness
from dcagen.dist.tracing import StampedEvent, TracePlane
from dcagen.runtime.clock import Clock, WallClock
from dcagen.runtime.messages import Reply, Report, Request
from dcagen.runtime.trace import EventKind, TraceEvent, TraceSink
from dcagen.runtime.transport import Endpoint, Transport

__all__ = ["InlineEventsPlane", "StampedEvent", "ZenohTransport"]


class ZenohTransport(Transport):
    """The transport of one node (see the module docs).

    ``local`` holds the instance paths bound in this node (``""`` is the runtime, the
    root's parent). ``placement`` (:meth:`DeployConfig.placement_of
    <dcagen.dist.deploy.DeployConfig.placement_of>`) says which host runs each instance and
    which is each one's parent: the node uses it to build and check keys, to turn a lost
    child into ``fail(child)`` and a lost parent into :attr:`orphaned`. ``collect`` makes the
    node keep every node's trace (the runner does). ``epoch`` is the wall-clock time trace
    times count from. ``inline_events`` lets supervisors react to events on Zenoh's threads
    (see the module docs; ignored unless ``clock`` is a :class:`WallClock`): the node then
    binds only the runtime (``""``) and supervisors, the instances named in ``groups``.
    """

    def __init__(
        self,
        session: zenoh.Session,
        system: str,
        node: str,
        clock: Clock,
        *,
        local: Iterable[str],
        placement: Placement,
        groups: Iterable[str] = (),
        sinks: Sequence[TraceSink] = (),
        collect: bool = False,
        epoch: float | None = None,
        request_timeout: float = 10.0,
        inline_events: bool = False,
    ) -> None:
        self.session = session
        self.system = system
        self.node = node
        self.clock = clock
        self.local = frozenset(local)
        self.placement = placement
        up: Mapping[str, str] = placement.parents
        self.link = Link(session, system, node, clock, request_timeout, placement)
        self.data = DataPlane(self.link, self.local)
        self.tracing = TracePlane(
            self.link, sinks=sinks, collect=collect, epoch=time.time() if epoch is None else epoch
        )
        self.groups = frozenset(groups)
        self.inline_events = inline_events and isinstance(clock, WallClock)
        trace = self.tracing.trace
        self.control: ControlPlane
        if isinstance(clock, WallClock) and inline_events:
            self.control = InlineEventsPlane(self.link, clock, parents=up, groups=self.groups, trace=trace)
        else:
            self.control = EventPlane(self.link, parents=up, groups=self.groups, trace=trace)
        self.liveness = Liveness(self.link, self.control, up)
        self.liveness.announce_node()

    def close(self) -> None:
        """Undeclare everything (the session itself is the caller's)."""
        self.liveness.close()
        self.link.close()

    # ------------------------------------------------------------ control
    def bind(self, address: str, endpoint: Endpoint) -> None:
        if address not in self.local:
            return  # it lives in another node
        if self.inline_events and address and address not in self.groups:
            raise ValueError(
                f"node {self.node}: {address} is no supervisor, and this node lets supervisors "
                "react on Zenoh's threads (inline_events), where no controller may run: "
                "make its transport without inline_events"
            )
        self.control.bind(address, endpoint)
        self.liveness.announce(address)

    def request(self, target: str, msg: Request) -> Reply:
        return self.control.request(target, msg)

    def report(self, target: str, msg: Report) -> None:
        self.control.report(target, msg)

    def event(self, target: str, msg: Report) -> None:
        self.control.event(target, msg)

    # ------------------------------------------------------------ data
    def declare_connection_set(self, set_id: str, routes: Sequence[tuple[str, str]]) -> None:
        self.data.declare_connection_set(set_id, routes)

    def set_active(self, set_id: str, active: bool) -> None:
        self.data.set_active(set_id, active)

    def active_sets(self) -> frozenset[str]:
        return self.data.active_sets()

    def publish(self, src: str, value: object) -> None:
        self.data.publish(src, value)

    def subscribe(self, dst: str, deliver: Callable[[object], None]) -> None:
        self.data.subscribe(dst, deliver)

    def pull(self, dst: str) -> tuple[bool, object]:
        return self.data.pull(dst)

    def is_fed(self, dst: str) -> bool:
        return self.data.is_fed(dst)

    # ------------------------------------------------------------ trace
    def trace(
        self, kind: EventKind, instance: str, *, reason: str = "", value: str = "", note: str = ""
    ) -> None:
        self.tracing.trace(kind, instance, reason=reason, value=value, note=note)

    def add_sink(self, sink: TraceSink) -> None:
        self.tracing.add_sink(sink)

    def merged_trace(self) -> list[TraceEvent]:
        """Every node's labels in one order (see :meth:`TracePlane.merged_trace`)."""
        return self.tracing.merged_trace()

    # ------------------------------------------------------------ liveness and shutdown
    @property
    def orphaned(self) -> str:
        """Why this node has lost its parent (``""`` while it has not)."""
        return self.liveness.orphaned

    @property
    def shutdown_requested(self) -> bool:
        return self.liveness.shutdown_requested

    def wait_alive(self, paths: Iterable[str], timeout: float) -> set[str]:
        """Wait until every path's token is up; returns the ones still missing."""
        return self.liveness.wait_alive(paths, timeout)

    def check_parents(self, *, since: float, grace: float) -> None:
        """See :meth:`Liveness.check_parents`."""
        self.liveness.check_parents(since=since, grace=grace)

    def request_shutdown(self) -> None:
        """Tell every node of the run to exit."""
        self.liveness.request_shutdown()

    # ------------------------------------------------------------ counters (tests and benchmarks)
    @property
    def messages(self) -> int:
        """Control messages this node sent to other nodes."""
        return self.control.messages

    @property
    def data_sent(self) -> int:
        return self.data.data_sent

    @property
    def data_received(self) -> int:
        return self.data.data_received

    @property
    def pulls_served(self) -> int:
        return self.data.pulls_served
