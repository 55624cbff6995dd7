"""One operand's behaviour, explored alone, and its witness segments in the flat labels.

A :class:`Local` is the flat LTS of :func:`~dcaverify.compose.structure.operand_model`
(explored once per operand shape) with the length of its initial chain. A
:class:`Component` is an operand of the root: a :class:`Local` and the
:class:`~dcaverify.compose.structure.Renaming` that turns the representative's labels and
positions into this operand's.

Why segments compose: in the flat semantics the root's ``,`` reacts its operands left to
right, and an operand that is stable emits nothing, so (docs/compositional.md)

* the first chain of the flat LTS is ``start(root)`` followed by each operand's first
  chain (without its ``start(root)``), left to right;
* every later chain is one operand's local chain, except that the root's own
  ``done``/``fail`` comes only when the last operand ends.

So a flat run is an interleaving of local runs: :meth:`Component.segment` is a local path
with its first chain and the root's end removed, ready to be concatenated.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

from dcaverify.graph.analysis import Analysis, analysis
from dcaverify.verdict import WitnessStep
from dcaverify.witness import pos_span, steps_of
from semantics.lts import Label, LabelKind, Lts
from semantics.model import Kind, Model

from .structure import Renaming

__all__ = ["Component", "Local", "first_chain", "renamer"]


def first_chain(lts: Lts) -> int | None:
    """Transitions from the initial state to the first stable state; ``None`` when that chain
    ends the root or never reaches a stable state (then the operand does not compose)."""
    s, n, seen = lts.initial, 0, set()
    while not lts.states[s].stable or s == lts.initial:
        if s in seen or len(lts.out[s]) != 1:
            return None
        seen.add(s)
        s = lts.transitions[lts.out[s][0]].dst
        n += 1
    return None if lts.states[s].root.ended else n


@dataclass(frozen=True)
class Local:
    """A representative operand's sub-model, its LTS and its first chain's length."""

    model: Model
    lts: Lts
    init: int
    chain: tuple[str, ...]  # the groups started before the operand (the root first)

    @cached_property
    def an(self) -> Analysis:
        return analysis(self.lts)

    def dist(self, s: int) -> int:
        """Steps from the end of the first chain to ``s`` (``-1``: unreachable)."""
        d = self.an.bfs[0][s]
        return d if d < 0 else d - self.init

    @cached_property
    def controllers(self) -> frozenset[str]:
        return frozenset(p for p, i in self.model.instances.items() if i.kind is Kind.CONTROLLER)


@dataclass(frozen=True)
class Component:
    """An operand of the root: its :class:`Local` and the renaming to its own paths."""

    local: Local
    ren: Renaming
    model: Model  # the whole model (for spans of renamed positions)
    nest: tuple[str, ...] = ()  # the groups between the split group and the operand (its paths)

    def label(self, label: Label) -> str:
        if label.kind is LabelKind.TAU:
            return str(label)
        return str(Label(label.kind, self.ren.path(label.instance)))

    def steps(self, path: Sequence[int]) -> list[WitnessStep]:
        """The steps of local ``path`` in this operand's labels and positions."""
        lts = self.local.lts
        out: list[WitnessStep] = []
        for step, ti in zip(steps_of(self.local.model, lts, path), path, strict=True):
            t = lts.transitions[ti]
            pos = self.ren.pos(t.pos)
            span = pos_span(self.model, pos) if pos is not None else step.span
            out.append(WitnessStep(self.label(t.label), None, pos, span))
        return out

    def first_steps(self) -> list[WitnessStep]:
        """The local first chain (``start`` of the root, of the groups down to the split one,
        of :attr:`nest`, then the operand's own first reaction)."""
        return self.steps(self.local.an.path_to(self.first_stable))

    @cached_property
    def first_stable(self) -> int:
        lts = self.local.lts
        s = lts.initial
        for _ in range(self.local.init):
            s = lts.transitions[lts.out[s][0]].dst
        return s

    def segment(self, path: Sequence[int]) -> list[WitnessStep]:
        """Local ``path`` (from the initial state) after the first chain, without the root's end."""
        chain = self.local.chain
        trans = self.local.lts.transitions
        keep = [
            ti
            for ti in path[self.local.init :]
            if not (
                trans[ti].label.instance in chain and trans[ti].label.kind in (LabelKind.DONE, LabelKind.FAIL)
            )
        ]
        return self.steps(keep)

    def to_state(self, s: int) -> list[WitnessStep]:
        return self.segment(self.local.an.path_to(s))

    def through(self, ti: int) -> list[WitnessStep]:
        return self.segment(self.local.an.path_through(ti))


def renamer(c: Component) -> Callable[[str], str]:
    """Rename instance paths inside a text: only the paths whose new name does not follow
    from their parent's (the operand's top paths, and those of its nest groups)."""
    paths = c.ren.paths
    tops: dict[str, str] = {}
    for p, q in paths.items():
        if p == q:
            continue
        up, _, tail = p.rpartition(".")
        if up in paths and paths[up] + "." + tail == q:
            continue
        tops[p] = q
    if not tops:
        return lambda s: s
    rx = re.compile(
        r"(?<![\w.])(" + "|".join(re.escape(p) for p in sorted(tops, key=len, reverse=True)) + r")(?![\w])"
    )
    return lambda s: rx.sub(lambda m: tops[m.group(1)], s)
