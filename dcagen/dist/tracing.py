"""The trace of a distributed run: each node stamps its labels, the runner merges them.

Every label a node records goes to its own sinks and, stamped with the link's hybrid
logical clock, either to the runner (a put on ``<prefix>/trace/<node>``) or — in the
runner itself, ``collect=True`` — into :attr:`TracePlane.collected`, which also gathers
the other nodes' samples. :meth:`TracePlane.merged_trace` orders them by stamp, then node
name, then the node's own order: for one reaction chain that is the embedded run's order,
because a reaction that crosses nodes runs depth first and carries the clock along.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import zenoh

from dcagen.dist.link import Link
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
        self._collect = collect
        self._sinks = list(sinks)
        self._seq = 0
        self._lock = threading.Lock()
        if collect:
            link.keep(link.session.declare_subscriber(f"{link.prefix}/trace/**", self._on_sample))

    def add_sink(self, sink: TraceSink) -> None:
        self._sinks.append(sink)

    def trace(
        self, kind: EventKind, instance: str, *, reason: str = "", value: str = "", note: str = ""
    ) -> None:
        lc = self.link.tick()
        ev = TraceEvent(self._seq, time.time() - self.epoch, kind, instance, reason, value, note)
        self._seq += 1
        for sink in self._sinks:
            sink(ev)
        node = self.link.node
        if self._collect:
            with self._lock:
                self.collected.append(StampedEvent(lc, node, ev.seq, ev))
        else:
            body = {"lc": lc, "node": node, "ev": ev.to_json()}
            self.link.session.put(f"{self.link.prefix}/trace/{node}", json.dumps(body).encode())

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            body = json.loads(sample.payload.to_bytes())
            ev = TraceEvent.from_json(body["ev"])
            st = StampedEvent(int(body["lc"]), str(body["node"]), ev.seq, ev)
        except (ValueError, KeyError, TypeError):
            log.warning("%s: undecodable trace sample on %s", self.link.node, sample.key_expr)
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
