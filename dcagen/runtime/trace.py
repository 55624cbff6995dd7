"""The event trace of a run: every §3 label, time-stamped, in the order it happened.

Supervisors emit :class:`TraceEvent` records through their transport; a run hands
them to its sinks in order: a :class:`TraceRecorder` (kept in memory), a
:class:`JsonlWriter` (one JSON object per line), a live printer, an online monitor.
A sink that wants the run to end calls the ``halt`` it was given (see
:class:`dcagen.runtime.deployment.Runtime`); sinks never raise into a reaction.
"""

from __future__ import annotations

import enum
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO


class EventKind(enum.Enum):
    """The observable event kinds (``docs/language.md`` §3)."""

    START = "start"  #: a supervisor activated the instance
    STOP = "stop"  #: a supervisor aborted the instance (it was preempted)
    DONE = "done"  #: the instance terminated normally
    FAIL = "fail"  #: the instance aborted by itself


@dataclass(frozen=True)
class TraceEvent:
    """One label of the run. ``seq`` counts from 0; ``time`` is the clock's time."""

    seq: int
    time: float
    kind: EventKind
    instance: str
    reason: str = ""  #: fail: why (for a controller hook that raised: ``Type: message``)
    value: str = ""  #: done: the value as JSON text ("" when none)
    note: str = ""  #: anything else worth keeping (e.g. an exception in a stop hook)

    @property
    def label(self) -> str:
        """The §3 label text, e.g. ``done(main.task.a)``."""
        return f"{self.kind.value}({self.instance})"

    def to_json(self) -> str:
        obj: dict[str, object] = {
            "seq": self.seq,
            "t": round(self.time, 9),
            "label": self.label,
            "kind": self.kind.value,
            "instance": self.instance,
        }
        if self.reason:
            obj["reason"] = self.reason
        if self.value and self.value != "null":
            obj["value"] = self.value
        if self.note:
            obj["note"] = self.note
        return json.dumps(obj, sort_keys=False, ensure_ascii=False)

    @staticmethod
    def from_json(line: str) -> TraceEvent:
        obj = json.loads(line)
        return TraceEvent(
            seq=int(obj["seq"]),
            time=float(obj["t"]),
            kind=EventKind(obj["kind"]),
            instance=str(obj["instance"]),
            reason=str(obj.get("reason", "")),
            value=str(obj.get("value", "")),
            note=str(obj.get("note", "")),
        )


TraceSink = Callable[[TraceEvent], None]


class TraceRecorder:
    """Keeps every event in memory (``events``, ``labels()``)."""

    def __init__(self) -> None:
        self.events: list[TraceEvent] = []

    def __call__(self, ev: TraceEvent) -> None:
        self.events.append(ev)

    def labels(self) -> list[str]:
        return [e.label for e in self.events]


class JsonlWriter:
    """Writes each event as one JSON line to ``stream`` and flushes it (a crash loses nothing)."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream

    def __call__(self, ev: TraceEvent) -> None:
        self.stream.write(ev.to_json() + "\n")
        self.stream.flush()


def format_event(ev: TraceEvent) -> str:
    """One human-readable line: ``  12.500000  done(main.a)  value=3``."""
    extra = ""
    if ev.reason:
        extra += f"  reason={ev.reason!r}"
    if ev.value and ev.value != "null":
        extra += f"  value={ev.value}"
    if ev.note:
        extra += f"  note={ev.note!r}"
    return f"{ev.time:12.6f}  {ev.label}{extra}"


def read_jsonl(stream: IO[str]) -> list[TraceEvent]:
    return [TraceEvent.from_json(line) for line in stream if line.strip()]
