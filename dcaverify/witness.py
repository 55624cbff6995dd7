"""Witnesses: runs of an LTS as transition indices, and their mapping to the source.

A :class:`Witness` is what a check or a property finds: a ``path`` of transitions from
the initial state, then, for an infinite run, a ``cycle`` repeated for ever (a lasso).
:func:`steps_of` maps transitions to :class:`~dcaverify.verdict.WitnessStep` s, each with
the source span of the term position that caused it, so a report can print the line;
:func:`steps_json` is the same for ``dca-check --json`` (each check's ``"steps"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from dcaverify.verdict import WitnessStep
from semantics.lts import Lts
from semantics.model import Model, Position
from semantics.span import Span

__all__ = ["Witness", "pos_span", "position", "steps_json", "steps_of"]


@dataclass(frozen=True)
class Witness:
    """A witness as transition indices: ``path`` from the initial state, then ``cycle`` (a lasso) if any."""

    path: tuple[int, ...]
    cycle: tuple[int, ...] = ()


def position(model: Model, pos: int | None) -> Position | None:
    """The term position numbered ``pos`` (``None``: none, or no such position)."""
    if pos is None:
        return None
    if 0 <= pos < len(model.positions) and model.positions[pos].pos == pos:
        return model.positions[pos]
    for p in model.positions:
        if p.pos == pos:
            return p
    return None


def pos_span(model: Model, pos: int | None) -> Span | None:
    """The source span of term position ``pos``, if it has one."""
    p = position(model, pos)
    return None if p is None else p.span


def steps_of(model: Model, lts: Lts, path: Sequence[int]) -> tuple[WitnessStep, ...]:
    """The witness steps of ``path``; the root's steps point at the root's declaration."""
    out: list[WitnessStep] = []
    root_span = model.instances[lts.root].span if lts.root in model.instances else None
    for ti in path:
        t = lts.transitions[ti]
        span = pos_span(model, t.pos)
        if span is None and t.label.instance == lts.root:
            span = root_span if root_span is not None and root_span != Span.unknown() else None
        out.append(WitnessStep(str(t.label), ti, t.pos, span))
    return tuple(out)


def steps_json(steps: Sequence[WitnessStep]) -> list[dict[str, object]]:
    """The steps of a witness for ``--json``: ``{"label", "file", "line", "column",
    "end_line", "end_column"}`` each, at the place the text report prints (the positions
    ``null`` for a step that no term causes and that has no declaration to point at)."""
    out: list[dict[str, object]] = []
    for step in steps:
        sp = step.span
        place: dict[str, object]
        if sp is None or not sp.located or sp == Span.unknown():
            place = dict.fromkeys(("file", "line", "column", "end_line", "end_column"))
        else:
            place = {"file": sp.file, "line": sp.line, "column": sp.column,
                     "end_line": sp.end_line, "end_column": sp.end_column}
        out.append({"label": step.label, **place})
    return out
