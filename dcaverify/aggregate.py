"""Findings at scale: many findings of one kind reported as one.

A fleet of 100 door systems has 400 preemption warnings, four per robot, each with its
witness; 1,000 instances of a group type with dead code are 1,000 warnings. The checks
report every one (``--accept`` names them one by one, and the verdicts are the same whatever
the size); :func:`aggregate` groups them for the report, one root's results at a time:

* findings of :data:`AGGREGATED` checks with the same check, status, ``intended`` and
  ``partial`` and the same *shape* — for ``preemption`` the same ``#`` text and message
  (every instance of a group type has them), for the others the same source spans (the
  same term position, declaration or controller types) — are one :class:`Aggregate` when
  there are more than :data:`~dcaverify.verdict.AGGREGATE_ABOVE` of them;
* if a check and status then still has more than ``AGGREGATE_ABOVE`` rows, all of them are
  one :class:`Aggregate` (1,000 different ``#`` composites are one line too).

An aggregate stands where its first member stood; its witness is the first member's
(listed once), its members' subjects are listed up to :data:`~dcaverify.verdict.MAX_LISTED`
and counted. Fewer findings than that are left as they are, so small specs report exactly
what the checks found.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import assert_never

from dcaverify.verdict import AGGREGATE_ABOVE, MAX_LISTED, CheckName, CheckResult, Status

__all__ = ["AGGREGATED", "Aggregate", "Row", "aggregate", "shown_subjects"]

#: The checks whose findings can number in the thousands.
AGGREGATED = frozenset(
    {CheckName.PREEMPTION, CheckName.CONCURRENT_USE, CheckName.RESOURCE_CONFLICT, CheckName.DEAD_CODE}
)
#: How many subjects the text report names before "and N more".
SHOWN = 3


@dataclass(frozen=True)
class Aggregate:
    """More than ``AGGREGATE_ABOVE`` findings of one kind: ``members`` in report order (the
    first one's witness stands for all)."""

    members: tuple[CheckResult, ...]

    @property
    def first(self) -> CheckResult:
        return self.members[0]

    @property
    def check(self) -> CheckName:
        return self.first.check

    @property
    def status(self) -> Status:
        return self.first.status

    @property
    def subject(self) -> str:
        """``"<# text> (in 100 groups)"`` for one ``#`` of a group type, else ``"400 findings"``."""
        n = len(self.members)
        tails = {_tail(m) for m in self.members}
        if self.check is CheckName.PREEMPTION and len(tails) == 1:
            return f"{next(iter(tails))} (in {n:,} groups)"
        return f"{n:,} {_noun(self.check)}"

    @property
    def message(self) -> str:
        """The members (the first few named), then the first member's message."""
        shown = shown_subjects(self.members)
        if len({m.message for m in self.members}) == 1:
            return f"in {shown}: {self.first.message}"
        return f"{shown}; as for `{self.first.subject}`: {self.first.message}"

    def to_json(self) -> dict[str, object]:
        """The first member's object with the aggregate's subject and message, and
        ``"members": {"total", "listed", "subjects"}`` (at most ``MAX_LISTED`` subjects)."""
        out = self.first.to_json()
        listed = [m.subject for m in self.members[:MAX_LISTED]]
        out["subject"] = self.subject
        out["message"] = self.message
        out["members"] = {"total": len(self.members), "listed": len(listed), "subjects": listed}
        return out


Row = CheckResult | Aggregate


def shown_subjects(members: Sequence[CheckResult]) -> str:
    """``"`a`, `b`, `c` and 97 more"``: the first :data:`SHOWN` distinct subjects (a
    preemption's group), the rest counted."""
    subjects = list(dict.fromkeys(_head(m) for m in members))
    text = ", ".join(f"`{s}`" for s in subjects[:SHOWN])
    if len(subjects) > SHOWN:
        text += f" and {len(subjects) - SHOWN:,} more"
    return text


def _noun(check: CheckName) -> str:
    match check:
        case CheckName.PREEMPTION:
            return "`#` composites"
        case CheckName.CONCURRENT_USE:
            return "instances started while running"
        case CheckName.RESOURCE_CONFLICT:
            return "resource conflicts"
        case CheckName.DEAD_CODE:
            return "instances never started"
        case CheckName.DEADLOCK | CheckName.NON_TERMINATION | CheckName.PROPERTY:
            return "findings"
        case _:
            assert_never(check)


def _head(r: CheckResult) -> str:
    """The part of a subject that differs between the members (a preemption's group)."""
    return r.subject.partition(": ")[0] if r.check is CheckName.PREEMPTION else r.subject


def _tail(r: CheckResult) -> str:
    return r.subject.partition(": ")[2]


def _shape(r: CheckResult) -> Hashable:
    if r.check is CheckName.PREEMPTION:
        return (_tail(r), r.message)
    return r.spans


def _merge(rows: list[Row], key: tuple[object, ...], groups: dict[tuple[object, ...], list[int]]) -> None:
    """Replace the rows at ``groups[key]`` by one aggregate at the first one's place."""
    at = groups[key]
    members: list[CheckResult] = []
    for i in at:
        row = rows[i]
        members.extend(row.members if isinstance(row, Aggregate) else (row,))
    rows[at[0]] = Aggregate(tuple(members))
    for i in at[1:]:
        rows[i] = _GONE


_GONE = Aggregate(())


def aggregate(results: Sequence[CheckResult]) -> list[Row]:
    """One root's results with the many findings of one kind as one (see the module docs)."""
    rows: list[Row] = list(results)
    shapes: dict[tuple[object, ...], list[int]] = {}
    for i, r in enumerate(results):
        if r.check in AGGREGATED:
            shapes.setdefault((r.check, r.status, r.intended, r.partial, _shape(r)), []).append(i)
    for key, at in shapes.items():
        if len(at) > AGGREGATE_ABOVE:
            _merge(rows, key, shapes)
    kinds: dict[tuple[object, ...], list[int]] = {}
    for i, row in enumerate(rows):
        if row is _GONE:
            continue
        r = row.first if isinstance(row, Aggregate) else row
        if r.check in AGGREGATED:
            kinds.setdefault((r.check, r.status, r.intended, r.partial), []).append(i)
    for key, at in kinds.items():
        if len(at) > AGGREGATE_ABOVE:
            _merge(rows, key, kinds)
    return [row for row in rows if row is not _GONE]
