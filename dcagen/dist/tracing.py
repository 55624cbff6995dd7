"""The trace of a distributed run: each node stamps its labels, the runner merges them.

Every label a node records goes to its own sinks and, stamped with the link's hybrid
logical clock, either to the runner (a put on ``<prefix>/trace/<host>/<node>``) or — in
the runner itself, ``collect=True`` — into :attr:`TracePlane.collected`, which also gathers
the other nodes' samples.

The runner takes a record only from the host it names: the routers let a host put only
under its own name, and the record must name that host and the node of its key, carry a
valid clock value (:func:`~dcagen.dist.wire.check_lc`) and be about an instance that host
runs or supervises (:meth:`~dcagen.dist.acl.Placement.may_trace`). Anything else is
dropped and counted in :attr:`TracePlane.refused`.

:meth:`TracePlane.merged_trace` orders them by stamp, then node name, then the node's own
order: for one reaction chain that is the embedded run's order, because a reaction that
crosses nodes runs depth first and carries the clock along.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import zenoh

from dcagen.dist.link import Link
from dcagen.dist.wire import WireError, check_lc
from dcagen.runtime.trace import EventKind, TraceEvent, TraceSink

log = logging.getLogger("dca.dist")


@dataclass(frozen=True)
class StampedEvent:
    """A trace event with the Lamport stamp and node that ordered it."""

    lc: int
    node: str
    seq: int
    event: TraceEvent


class TracePlane:
    """One node's labels (see the module docs). ``epoch`` is the wall-clock time trace times
    count from."""

    def __init__(self, link: Link, *, sinks: Sequence[TraceSink], collect: bool, epoch: float) -> None:
        self.link = link
        self.epoch = epoch
        self.collected: list[StampedEvent] = []
        self.refused: list[str] = []  #: why each refused trace record was refused
        self._collect = collect
        self._sinks = list(sinks)
        self._seq = 0
        self._lock = threading.Lock()
        #: replaces every secret's text in a label's strings before a sink or the runner sees
        #: it (the node sets it to its Runtime's ``redact``); None: labels go out as they are
        self.redact: Callable[[str], str] | None = None
        if collect:
            link.keep(link.session.declare_subscriber(link.key("trace", "**"), self._on_sample))

    def add_sink(self, sink: TraceSink) -> None:
        self._sinks.append(sink)

    def trace(
        self, kind: EventKind, instance: str, *, reason: str = "", value: str = "", note: str = ""
    ) -> None:
        lc = self.link.tick()
        if self.redact is not None:
            reason, value, note = self.redact(reason), self.redact(value), self.redact(note)
        ev = TraceEvent(self._seq, time.time() - self.epoch, kind, instance, reason, value, note)
        self._seq += 1
        for sink in self._sinks:
            sink(ev)
        node = self.link.node
        if self._collect:
            with self._lock:
                self.collected.append(StampedEvent(lc, node, ev.seq, ev))
        else:
            body = {"lc": lc, "host": self.link.host, "node": node, "ev": ev.to_json()}
            key = self.link.key("trace", self.link.host, node)
            self.link.session.put(key, json.dumps(body).encode())

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            (host,), node = self.link.split(sample.key_expr, "trace", 1)
            body = json.loads(sample.payload.to_bytes())
            if not isinstance(body, dict) or not isinstance(body.get("ev"), str):
                raise ValueError("not a trace record")
            if body.get("host") != host or body.get("node") != node:
                said = f"{body.get('node')!r} on {body.get('host')!r}"
                raise ValueError(f"a record of {said} under {host}/{node}")
            ev = TraceEvent.from_json(body["ev"])
            if not self.link.placement.may_trace(host, ev.instance):
                raise ValueError(f"host {host} does not run or supervise {ev.instance}")
            st = StampedEvent(check_lc(body.get("lc")), node, ev.seq, ev)
        except (WireError, ValueError, KeyError, TypeError) as e:
            why = f"{sample.key_expr}: {e}"
            log.warning("%s: refused a trace record: %s", self.link.node, why)
            with self._lock:
                self.refused.append(why)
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
