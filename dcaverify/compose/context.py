"""What every composed check of one root shares: the operands as
:class:`~dcaverify.compose.local.Component` s, the sides of a root ``#``, and the flat
witness prefix (``start(root)`` and every operand's first chain, left to right)."""

from __future__ import annotations

from dcaverify.checks.term_walk import leaves
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from dcaverify.witness import pos_span
from semantics.lts import RootStatus
from semantics.model import Kind, Model, TermNode

from .local import Component
from .structure import Decomposition

__all__ = ["Ctx", "make_result"]


def make_result(
    check: CheckName,
    status: Status,
    subject: str,
    message: str,
    steps: list[WitnessStep] | None = None,
    **kw: object,
) -> CheckResult:
    """A result whose trace is ``steps``' labels."""
    st = tuple(steps or ())
    return CheckResult(check, status, subject, message, tuple(s.label for s in st), st, **kw)  # type: ignore[arg-type]


class Ctx:
    """One decomposed root: its operands, their sides (:meth:`Decomposition.side`) and the head."""

    def __init__(self, model: Model, dec: Decomposition, comps: list[Component]) -> None:
        self.model, self.root, self.comps, self.dec = model, dec.root, comps, dec
        self.sides = [dec.side(k) for k in range(len(comps))]
        self.group = dec.group
        self.w = len(dec.chain)  # the starts of the root and of the groups down to the split one
        self.head = comps[0].prefix_steps()
        for c in comps:
            self.head.extend(c.init_steps())
        self.offset: list[int] = []  # where each operand's first chain starts in the head
        at = self.w
        for c in comps:
            self.offset.append(at)
            at += c.local.init - self.w

    def run(self, k: int, path: list[int], settle: bool = False) -> list[WitnessStep]:
        """The flat run of operand ``k``'s local ``path`` (from its initial state), the others
        staying where their first chain left them. ``settle``: ``path`` is followed to the end
        of its reaction, and so is the flat run (for a path to the end of the first chain: the
        whole first chain of the flat LTS, every operand's part)."""
        c = self.comps[k]
        if settle and len(path) == c.local.init:
            return list(self.head)
        if len(path) <= c.local.init:
            return (
                self.head[: self.offset[k] + len(path) - self.w]
                if len(path) > self.w
                else self.head[: len(path)]
            )
        steps = self.witness([c.segment(path)])
        end = c.local.lts.states[c.local.lts.transitions[path[-1]].dst].root
        if end.ended and self.dec.dis is not None and self.sides.count(self.sides[k]) == 1:
            # the operand is its side of the root's `#`: its end decides it
            steps.extend(self.decision(self.sides[k], end is RootStatus.DONE))
        return steps

    def decision(self, side: int, ok: bool) -> list[WitnessStep]:
        """The end of the decision's chain once every operand of ``side`` has ended (the others
        where their first chain left them): ``stop`` of every running instance of the other
        side (post-order, left to right), then ``done``/``fail`` of the split group (the
        winner's result) and of each group above it."""
        running: set[str] = set()
        losers = [k for k, s in enumerate(self.sides) if s != side]
        for k in losers:
            c = self.comps[k]
            running.update(c.ren.path(x) for x in c.local.lts.states[c.first_stable].running)
        out: list[WitnessStep] = []
        for k in losers:
            self._stops(self.group, self.dec.operands[k].term, running, out)
        end = "done" if ok else "fail"
        for g in reversed(self.dec.chain):
            out.append(WitnessStep(f"{end}({g})", None, None, self.model.instances[g].span))
        return out

    def _stops(self, group: str, term: TermNode, running: set[str], out: list[WitnessStep]) -> None:
        model = self.model
        for leaf in leaves(term):
            path = f"{group}.{leaf.child}"
            if path not in running:
                continue
            running.discard(path)
            if model.instances[path].kind is Kind.GROUP:
                sub = model.term_of(path)
                if sub is not None:
                    self._stops(path, sub, running, out)
            out.append(WitnessStep(f"stop({path})", None, leaf.pos, pos_span(model, leaf.pos)))

    def flat_index(self, k: int, t: int, at: int) -> int:
        """Steps of the flat witness up to operand ``k``'s local transition ``t`` (its segment
        placed at flat step ``at``)."""
        init = self.comps[k].local.init
        if t < self.w:
            return t + 1
        if t < init:
            return self.offset[k] + t - self.w + 1
        return at + t - init + 1

    def head_upto(self, n: int) -> list[WitnessStep]:
        return self.head[:n]

    def through_states(self, at: list[tuple[Component, int]]) -> list[WitnessStep]:
        """The flat run that moves each ``(operand, local state)`` there, in this order."""
        return self.witness([c.to_state(s) for c, s in at])

    def witness(self, parts: list[list[WitnessStep]]) -> list[WitnessStep]:
        out = list(self.head)
        for p in parts:
            out.extend(p)
        return out
