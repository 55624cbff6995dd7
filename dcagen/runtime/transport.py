"""How supervisors, controllers and connections reach each other.

:class:`Transport` is the one interface they use, so that they can live in one
process (:class:`EmbeddedTransport`, the default) or in several (a networked
transport implements the same methods over its own wire; every control message is a
plain dataclass of :mod:`dcagen.runtime.messages`).

Three planes:

* **control** — :meth:`Transport.request` (init/start/stop a child, with its reply),
  :meth:`Transport.report` (a group's end, to its parent's supervisor) and
  :meth:`Transport.event` (a controller's ``done``/``fail``: an event from the world).
* **data** — connection sets are declared up front (:meth:`declare_connection_set`),
  inactive; supervisors switch them (:meth:`set_active`); controllers
  :meth:`publish` on output ports and read inputs that were pushed to them
  (:meth:`subscribe`) or :meth:`pull` the latest value of the connected output. Data
  goes from controller to controller: no supervisor is on its path.
* **trace** — :meth:`trace` records a §3 label with the transport's time.

Implementing a networked transport (supervisors, controllers and connections in
different processes): ``request`` is a remote call that returns the reply (a query);
``report`` and ``event`` are one-way messages; every message is a frozen dataclass
of ``str``/``int``/``float`` fields (:mod:`dcagen.runtime.messages`), so
``dataclasses.asdict`` + JSON (or any codec) carries it. An endpoint must receive its
messages one at a time, in order (a supervisor's reaction is not reentrant): queue
reports that arrive while it is inside a request. Data samples are opaque objects
here; a networked transport needs a codec for them. The labels then come from
several processes, so their global order is only the order of §4.2 within each
supervisor (time stamps order the rest).

Embedded delivery and the order of §4.2: requests and group reports are delivered by
direct call, depth first, so a reaction that spans several supervisors emits its
labels in exactly the order of ``react`` from the root. Controller events are queued
on the clock while a reaction is in progress (or when they come from another thread)
and delivered one at a time afterwards: run-to-completion, as §4 requires.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from dcagen.runtime.clock import Clock, TimerHandle
from dcagen.runtime.messages import Reply, Report, Request
from dcagen.runtime.trace import EventKind, TraceEvent, TraceSink


class Endpoint(Protocol):
    """What a transport delivers to: a supervisor or a controller's process."""

    def handle(self, msg: Request) -> Reply: ...

    def on_report(self, msg: Report) -> None: ...


@dataclass(frozen=True)
class Route:
    """One connection of a connection set: output port ``src`` -> input port ``dst`` (``path.Port``)."""

    set_id: str
    src: str
    dst: str


class Transport(ABC):
    """The interface between the parts of a run (see the module docs)."""

    clock: Clock

    # -- control
    @abstractmethod
    def bind(self, address: str, endpoint: Endpoint) -> None:
        """Make ``endpoint`` reachable as ``address`` (an instance path)."""

    @abstractmethod
    def request(self, target: str, msg: Request) -> Reply:
        """Deliver ``msg`` to ``target`` and return its reply."""

    @abstractmethod
    def report(self, target: str, msg: Report) -> None:
        """A group's supervisor reports its end to its parent's supervisor ``target``."""

    @abstractmethod
    def event(self, target: str, msg: Report) -> None:
        """A controller reports ``done``/``fail`` to its supervisor ``target`` (thread-safe)."""

    # -- timers
    def call_later(self, delay: float, fn: Callable[[], None]) -> TimerHandle:
        return self.clock.call_later(delay, fn)

    def now(self) -> float:
        return self.clock.now()

    # -- data
    @abstractmethod
    def declare_connection_set(self, set_id: str, routes: Sequence[tuple[str, str]]) -> None:
        """Wire a connection set (inactive) from ``(src port, dst port)`` pairs."""

    @abstractmethod
    def set_active(self, set_id: str, active: bool) -> None: ...

    @abstractmethod
    def publish(self, src: str, value: object) -> None:
        """Output port ``src`` was written: push to every input it reaches through an active set."""

    @abstractmethod
    def subscribe(self, dst: str, deliver: Callable[[object], None]) -> None:
        """Call ``deliver(value)`` whenever a value is pushed to input port ``dst``."""

    @abstractmethod
    def pull(self, dst: str) -> tuple[bool, object]:
        """The latest value written to any output connected to ``dst`` by an active set:
        ``(True, value)``, or ``(False, None)`` when ``dst`` is not fed."""

    @abstractmethod
    def is_fed(self, dst: str) -> bool:
        """Whether some active set connects an output to ``dst`` (§4.4, without the running test)."""

    # -- trace
    @abstractmethod
    def trace(
        self, kind: EventKind, instance: str, *, reason: str = "", value: str = "", note: str = ""
    ) -> None:
        """Record one label at the current time."""


class EmbeddedTransport(Transport):
    """Everything in one process; see the module docs for the delivery order."""

    def __init__(self, clock: Clock, sink: TraceSink | None = None) -> None:
        self.clock = clock
        self._sink = sink
        self._endpoints: dict[str, Endpoint] = {}
        self._depth = 0
        self._loop_thread: int | None = None
        self._seq = 0
        self._routes_from: dict[str, list[Route]] = {}
        self._routes_to: dict[str, list[Route]] = {}
        self._active: dict[str, bool] = {}
        self._latest: dict[str, tuple[int, object]] = {}
        self._write_seq = 0
        self._subscribers: dict[str, list[Callable[[object], None]]] = {}
        self.messages = 0  #: control messages delivered (for benchmarks)
        self.data_messages = 0  #: data samples pushed (for benchmarks)

    def set_sink(self, sink: TraceSink | None) -> None:
        self._sink = sink

    # -- control
    def bind(self, address: str, endpoint: Endpoint) -> None:
        if address in self._endpoints:
            raise ValueError(f"address {address!r} is bound twice")
        self._endpoints[address] = endpoint

    def _endpoint(self, target: str) -> Endpoint:
        try:
            return self._endpoints[target]
        except KeyError:
            raise LookupError(f"no supervisor or controller is bound at {target!r}") from None

    def request(self, target: str, msg: Request) -> Reply:
        ep = self._endpoint(target)
        self.messages += 1
        self._depth += 1
        try:
            return ep.handle(msg)
        finally:
            self._depth -= 1

    def report(self, target: str, msg: Report) -> None:
        ep = self._endpoint(target)
        self.messages += 1
        self._depth += 1
        try:
            ep.on_report(msg)
        finally:
            self._depth -= 1

    def event(self, target: str, msg: Report) -> None:
        if self._depth == 0 and threading.get_ident() == self._loop_ident():
            self.report(target, msg)
        else:
            self.clock.post(lambda: self.report(target, msg))

    def _loop_ident(self) -> int:
        if self._loop_thread is None:
            self._loop_thread = threading.get_ident()
        return self._loop_thread

    def adopt_thread(self) -> None:
        """Declare the calling thread the one that runs the clock (default: the first caller)."""
        self._loop_thread = threading.get_ident()

    # -- data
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
        self._active[set_id] = active

    def active_sets(self) -> frozenset[str]:
        return frozenset(k for k, v in self._active.items() if v)

    def publish(self, src: str, value: object) -> None:
        self._write_seq += 1
        self._latest[src] = (self._write_seq, value)
        for r in self._routes_from.get(src, ()):
            if self._active[r.set_id]:
                for deliver in self._subscribers.get(r.dst, ()):
                    self.data_messages += 1
                    deliver(value)

    def subscribe(self, dst: str, deliver: Callable[[object], None]) -> None:
        self._subscribers.setdefault(dst, []).append(deliver)

    def pull(self, dst: str) -> tuple[bool, object]:
        best: tuple[int, object] | None = None
        for r in self._routes_to.get(dst, ()):
            if self._active[r.set_id] and r.src in self._latest:
                cand = self._latest[r.src]
                if best is None or cand[0] > best[0]:
                    best = cand
        if best is None:
            return False, None
        return True, best[1]

    def is_fed(self, dst: str) -> bool:
        return any(self._active[r.set_id] for r in self._routes_to.get(dst, ()))

    # -- trace
    def trace(
        self, kind: EventKind, instance: str, *, reason: str = "", value: str = "", note: str = ""
    ) -> None:
        ev = TraceEvent(self._seq, self.clock.now(), kind, instance, reason, value, note)
        self._seq += 1
        if self._sink is not None:
            self._sink(ev)
