"""Verdicts: what a check found, with the witness that shows it.

A :class:`CheckResult` is data: which check (:class:`CheckName`), how it came out
(:class:`Status`), about what (``subject``: an instance path, the text of a ``#``
composite, a property's name), a one-paragraph ``message`` and, when something is
wrong, the **witness**: the shortest trace from the initial state, as §3 labels
(``trace``) and as :class:`WitnessStep` s that carry the source span of the term
position that caused each step. A lasso (an infinite run) is ``trace[:cycle_start]``
followed by ``trace[cycle_start:]`` repeated for ever.

``to_json()`` is the object of ``dca-check --json`` (``checks[]``).

At scale findings aggregate: more than :data:`AGGREGATE_ABOVE` findings of one kind are
reported as one, listing at most :data:`MAX_LISTED` of their subjects (or pairs) and
counting them all (:mod:`dcaverify.checks.resource_conflict`, :mod:`dcaverify.aggregate`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from semantics.span import Span

__all__ = ["AGGREGATE_ABOVE", "MAX_LISTED", "CheckName", "CheckResult", "Status", "WitnessStep", "span_json"]

#: More findings of one kind than this are reported as one aggregated finding.
AGGREGATE_ABOVE = 10
#: An aggregated finding lists at most this many of its members (and counts them all).
MAX_LISTED = 1_000


class CheckName(enum.Enum):
    """The checks of ``docs/language.md`` §4.6, plus user properties."""

    DEADLOCK = "deadlock"
    """A stable configuration, root not ended, nothing can happen, a controller blocked on an unfed input."""
    NON_TERMINATION = "non-termination"
    """The root can never end from some reachable configuration, or a weakly fair run never ends it."""
    PREEMPTION = "preemption"
    """For each ``P # Q``: which side can win, and the winner/loser rule."""
    CONCURRENT_USE = "concurrent-use"
    """An instance started while it is already running."""
    RESOURCE_CONFLICT = "resource-conflict"
    """Two running controllers that ``use`` the same resource."""
    DEAD_CODE = "dead-code"
    """An instantiated process that is never started on any run."""
    PROPERTY = "property"
    """A property the author stated in a ``properties`` section."""

    @staticmethod
    def parse(text: str) -> CheckName:
        """``"dead-code"`` -> ``CheckName.DEAD_CODE``; raises ``ValueError`` naming the valid ones."""
        for c in CheckName:
            if c.value == text.strip():
                return c
        valid = ", ".join(c.value for c in CheckName)
        raise ValueError(f"unknown check {text!r} (the checks are: {valid})")


class Status(enum.Enum):
    """How a check came out."""

    PASS = "pass"
    """Nothing found (on the whole LTS)."""
    FAIL = "fail"
    """A defect, shown by the witness. Makes ``dca-check`` exit with 1."""
    WARN = "warn"
    """Worth reading but not a defect: intended non-termination, dead code, a partial result."""

    @property
    def symbol(self) -> str:
        return {"pass": "✓", "fail": "✗", "warn": "!"}[self.value]


@dataclass(frozen=True)
class WitnessStep:
    """One step of a witness: its label, the transition index in the LTS, and the span of
    the term position that caused it (``None`` for steps of the root, which no term causes)."""

    label: str
    transition: int | None = None
    pos: int | None = None
    span: Span | None = None


def span_json(span: Span) -> dict[str, object]:
    return {
        "file": span.file,
        "line": span.line,
        "column": span.column,
        "end_line": span.end_line,
        "end_column": span.end_column,
    }


@dataclass(frozen=True)
class CheckResult:
    """One verdict. ``trace`` and ``steps`` describe the same witness (empty when there is none);
    ``cycle_start`` is set for a lasso; ``intended`` marks a finding the author declared intended
    (``properties { runs forever; }``), reported as ``warn``; ``partial`` marks a verdict drawn
    from an exploration stopped by the state limit, which may change on the whole LTS (a ``fail``
    with a witness stays real: the witness is a run of the spec). An aggregated finding (one
    resource conflict for many pairs) lists at most :data:`MAX_LISTED` pairs in ``overlaps`` and
    counts them all in ``overlaps_total``."""

    check: CheckName
    status: Status
    subject: str
    message: str
    trace: tuple[str, ...] = ()
    steps: tuple[WitnessStep, ...] = ()
    spans: tuple[Span, ...] = ()
    intended: bool = False
    cycle_start: int | None = None
    partial: bool = False
    overlaps: tuple[tuple[str, str], ...] = ()
    overlaps_total: int = 0

    @property
    def failed(self) -> bool:
        return self.status is Status.FAIL

    def to_json(self) -> dict[str, object]:
        """``{"check", "status", "subject", "message", "trace", "spans", "intended", "cycle_start",
        "partial"}``, and ``"overlaps"``, ``"overlaps_listed"``, ``"overlaps_total"`` for an
        aggregated finding."""
        out: dict[str, object] = {
            "check": self.check.value,
            "status": self.status.value,
            "subject": self.subject,
            "message": self.message,
            "trace": list(self.trace),
            "spans": [span_json(s) for s in self.spans],
            "intended": self.intended,
            "cycle_start": self.cycle_start,
            "partial": self.partial,
        }
        if self.overlaps_total:
            out["overlaps"] = [list(p) for p in self.overlaps]
            out["overlaps_listed"] = len(self.overlaps)
            out["overlaps_total"] = self.overlaps_total
        return out
