"""One reaction, with the rule of §4.2 behind each step (``docs/language.md`` §4.2).

:class:`TracingReactor` is the semantics' own :class:`semantics.rules.Reactor`, watched:
it records, for every label the reaction emits, the chain of ``react``/``abort`` calls it
was emitted in (from the root down to the leaf), and every operator that ended. The
labels and the configuration are exactly the reactor's; :func:`explain` only reads
what was recorded and turns it into :class:`Step` s, each with the rule in words, e.g.
"`#` (1:5): its left side ended ✓ first, so its right side is stopped".

How a rule is read off the call chain: a leaf started in this reaction was reached
through a chain of operator nodes; the **activator** is the deepest of them that was
already running before the reaction (it decided to start something new: a ``;`` whose
left side has just ended, a ``:;`` looping); the nodes below it started in this same
reaction. A ``stop`` is emitted inside an ``abort`` called by a ``#``; a group's
``done``/``fail`` by its leaf once its term has ended.

The watch uses the reactor's two public entry points per node, ``react`` and ``abort``;
the rules call them for every child. (Should the reactor ever call its rules without
them, the steps lose their rule; ``tests/animate`` checks every label has one.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from semantics.lts import LabelKind
from semantics.model import Model
from semantics.operators import Op
from semantics.rules import Reactor
from semantics.terms import (
    FAILED,
    IDLE,
    K_COND,
    K_DIS,
    K_GROUP,
    K_PAR,
    K_REC,
    K_SEQ,
    OK,
    OP_KIND,
    RUNNING,
    Layout,
)

__all__ = ["Step", "TracingReactor", "explain", "short_name", "where_of"]

_SYMBOL = {OP_KIND[op]: op.symbol for op in Op}
_MARK = {OK: "✓", FAILED: "✗", RUNNING: "", IDLE: ""}


@dataclass
class _Frame:
    """One ``react`` (``abort=False``) or ``abort`` call: its node, the node's status on
    entry, and the status each child's last ``react`` returned."""

    node: int
    abort: bool
    entry: int
    results: dict[int, int] = field(default_factory=dict)


@dataclass(frozen=True)
class _Emission:
    """A label and the call chain it was emitted in (root first)."""

    index: int
    chain: tuple[_Frame, ...]


@dataclass(frozen=True)
class _Ending:
    """Operator ``node`` ended with ``status`` after ``at`` labels; its children's results."""

    at: int
    node: int
    status: int
    results: dict[int, int]


class TracingReactor(Reactor):
    """A :class:`~semantics.rules.Reactor` that records what :func:`explain` needs."""

    def __init__(self, layout: Layout) -> None:
        super().__init__(layout)
        self.frames: list[_Frame] = []
        self.emissions: list[_Emission] = []
        self.endings: list[_Ending] = []

    def _sync(self) -> None:
        # Labels appended since the last call boundary were emitted in the current chain.
        while len(self.emissions) < len(self.labels):
            self.emissions.append(_Emission(len(self.emissions), tuple(self.frames)))

    def reset_trace(self) -> None:
        self.frames, self.emissions, self.endings = [], [], []

    def react(self, n: int) -> int:
        self._sync()
        frame = _Frame(n, False, self.s[n])
        self.frames.append(frame)
        try:
            status = super().react(n)
        finally:
            self._sync()
            self.frames.pop()
        if self.frames and not self.frames[-1].abort:
            self.frames[-1].results[n] = status
        if frame.entry < OK <= status and self.lay.kind[n] > K_GROUP:
            self.endings.append(_Ending(len(self.labels), n, status, dict(frame.results)))
        return status

    def abort(self, n: int) -> None:
        self._sync()
        self.frames.append(_Frame(n, True, self.s[n]))
        try:
            super().abort(n)
        finally:
            self._sync()
            self.frames.pop()


@dataclass(frozen=True)
class Step:
    """One step of a reaction: ``label`` (``None`` for an operator ending, which emits
    nothing), the ``rule`` that produced it in words, and where in the source."""

    label: str | None
    rule: str
    where: str | None = None


def short_name(path: str, root: str) -> str:
    """``root.a.b`` -> ``a.b``; the root itself is called ``main`` (as ``dca equiv`` does)."""
    if path == root:
        return "main"
    return path[len(root) + 1 :] if path.startswith(root + ".") else path


class _Explainer:
    def __init__(self, lay: Layout, model: Model) -> None:
        self.lay = lay
        self.model = model

    def name(self, inst: int) -> str:
        return short_name(self.lay.instances[inst], self.lay.root)

    def where(self, n: int) -> str | None:
        pos = self.lay.pos[n]
        if pos is None:
            return None
        span = self.model.positions[pos].span
        return f"{span.line}:{span.column}"

    def op_where(self, n: int) -> str | None:
        """Where the operator symbol of node ``n`` is written: between its operands."""
        lay, pos = self.lay, self.model.positions
        lp, rp = lay.pos[lay.left[n]], lay.pos[lay.right[n]]
        if lp is None or rp is None:
            return self.where(n)
        a, b = pos[lp].span, pos[rp].span
        text = self.model.sources.get(a.file)
        symbol = _SYMBOL[lay.kind[n]]
        if text is None or a.file != b.file:
            return self.where(n)
        lines = text.splitlines()
        for line in range(a.end_line, b.line + 1):
            if line - 1 >= len(lines):
                break
            row = lines[line - 1]
            lo = a.end_column - 1 if line == a.end_line else 0
            hi = b.column - 1 if line == b.line else len(row)
            col = row.find(symbol, lo, hi)
            # `:` inside `:;` is the other operator: look for the exact symbol.
            while col >= 0 and symbol == ":" and row[col : col + 2] == ":;":
                col = row.find(symbol, col + 2, hi)
            if col >= 0:
                return f"{line}:{col + 1}"
        return self.where(n)

    def op(self, n: int) -> str:
        where = self.op_where(n)
        return f"`{_SYMBOL[self.lay.kind[n]]}`" + (f" ({where})" if where else "")

    def side(self, p: int, c: int) -> str:
        return "left" if self.lay.left[p] == c else "right"

    def entering(self, f: _Frame, child: int, activator: bool) -> str:
        """Why the call of ``f`` went on into ``child`` (``activator``: ``f`` was running before)."""
        lay, p = self.lay, f.node
        k = lay.kind[p]
        if k == K_GROUP:
            if p == 0:
                return "the run begins: the root starts its term"
            return f"group {self.name(lay.inst[p])} starts its term (a fresh copy)"
        other = lay.left[p]
        done = _MARK.get(f.results.get(other, IDLE), "")
        side = self.side(p, child)
        o = self.op(p)
        if k == K_PAR:
            return f"{o} runs both sides at once ({side})"
        if k == K_DIS:
            return f"{o} runs both sides, the first to end wins ({side})"
        if k == K_SEQ:
            if side == "left":
                return f"{o} begins with its left side"
            return f"{o}: its left side has ended {done}, so its right side starts".replace("  ", " ")
        if k == K_COND:
            if side == "left":
                return f"{o} begins with its left side"
            return f"{o}: its left side ended ✓, so its right side starts (with its value)"
        if k == K_REC:
            if side == "left":
                if activator:
                    return f"{o}: its right side ended, so the loop starts again from its left side"
                return f"{o} begins with its left side"
            return f"{o}: its left side ended ✓, so its right side runs"
        raise AssertionError(f"not an operator or group node: kind {k}")

    def start(self, chain: tuple[_Frame, ...]) -> str:
        """Why the leaf at the end of ``chain`` starts: the activator's rule, then the rule of
        each node below it that started in this same reaction."""
        reacts = [f for f in chain if not f.abort]
        if len(reacts) < 2:
            return "the run begins: the root is started"
        act = next((i for i in range(len(reacts) - 2, -1, -1) if reacts[i].entry == RUNNING), -1)
        phrases = [
            self.entering(reacts[i], reacts[i + 1].node, i == act)
            for i in range(max(act, 0), len(reacts) - 1)
        ]
        return "; then ".join(phrases)

    def stop(self, chain: tuple[_Frame, ...]) -> str:
        # The react frame just below the outermost abort is the `#` that aborted.
        for i, f in enumerate(chain):
            if f.abort:
                d = chain[i - 1].node if i > 0 else -1
                if d < 0 or self.lay.kind[d] != K_DIS:
                    break
                loser = f.node
                winner = self.lay.right[d] if self.lay.left[d] == loser else self.lay.left[d]
                mark = _MARK.get(chain[i - 1].results.get(winner, IDLE), "")
                groups = [
                    self.name(self.lay.inst[g.node])
                    for g in chain[i + 1 : -1]
                    if self.lay.kind[g.node] == K_GROUP
                ]
                inside = f" (inside group {', '.join(groups)}: its children first)" if groups else ""
                return (
                    f"{self.op(d)}: its {self.side(d, winner)} side ended {mark} first, so its "
                    f"{self.side(d, loser)} side is stopped, children before their group, "
                    f"left to right{inside}"
                ).replace("  ", " ")
        return "aborted: a preemption stops it"

    def group_end(self, chain: tuple[_Frame, ...], leaf: int, ok: bool) -> str:
        g = self.lay.inst[leaf]
        mark = "✓" if ok else "✗"
        verb = "done" if ok else "fail"
        if self.lay.term_root[g] < 0:
            what = f"{self.name(g)} has no event actions, so it ends ✓ at once"
        else:
            what = f"the term of {self.name(g)} has ended {mark}"
        if leaf == 0:
            return f"{what}: the root reports {verb} and the run is over"
        return f"{what}, so {self.name(g)} reports {verb} to its parent"

    def ending(self, e: _Ending) -> str:
        lay, n = self.lay, e.node
        k, o = lay.kind[n], self.op(n)
        mark = _MARK[e.status]
        left, right = lay.left[n], lay.right[n]
        lr, rr = _MARK.get(e.results.get(left, IDLE), ""), _MARK.get(e.results.get(right, IDLE), "")
        if k == K_PAR:
            why = f"both sides have ended ({lr} {rr})" + ("" if e.status == OK else ": not both ✓")
        elif k == K_SEQ:
            why = f"its right side ended {rr}"
        elif k == K_COND:
            if e.results.get(left) == FAILED:
                why = "its left side failed, so its right side never starts"
            else:
                why = f"its right side ended {rr}"
        elif k == K_DIS:
            won = "left" if e.results.get(left, IDLE) >= OK else "right"
            why = f"its {won} side won; it ends with that side's result"
        elif k == K_REC:
            why = "its left side failed, which ends the loop"
        else:
            raise AssertionError(f"not an operator: kind {k}")
        return f"{o} ends {mark}: {why}"


def where_of(lay: Layout, model: Model, n: int) -> str | None:
    """``line:column`` of flat node ``n`` in the source: an operator's symbol, a name."""
    ex = _Explainer(lay, model)
    return ex.op_where(n) if lay.kind[n] > K_GROUP else ex.where(n)


def explain(
    tracer: TracingReactor,
    model: Model,
    event: tuple[int, bool] | None,
    concurrent: frozenset[int] = frozenset(),
) -> list[Step]:
    """The steps of the reaction ``tracer`` has just run (after :meth:`TracingReactor.event`
    for ``event`` = (controller instance, done?), or :meth:`~TracingReactor.initial` for
    ``None``); ``concurrent``: indices of the labels that started a running instance."""
    lay = tracer.lay
    ex = _Explainer(lay, model)
    steps: list[Step] = []
    if event is not None:
        inst, ok = event
        label = f"{'done' if ok else 'fail'}({ex.name(inst)})"
        rule = f"the world: {ex.name(inst)} " + ("terminates ✓" if ok else "fails by itself ✗")
        steps.append(Step(label, rule, ex.where(lay.inst_leaves[inst][0])))
    endings = sorted(tracer.endings, key=lambda e: e.at)
    j = 0
    for i, (kind, inst, _pos) in enumerate(tracer.labels):
        while j < len(endings) and endings[j].at <= i:
            steps.append(Step(None, ex.ending(endings[j]), ex.op_where(endings[j].node)))
            j += 1
        chain = tracer.emissions[i].chain if i < len(tracer.emissions) else ()
        leaf = chain[-1].node if chain else -1
        label = f"{kind.value}({ex.name(inst)})"
        if kind is LabelKind.START:
            rule = ex.start(chain)
            if i in concurrent:
                rule += f" — {ex.name(inst)} is already running: concurrent use, the leaf joins that process"
        elif kind is LabelKind.STOP:
            rule = ex.stop(chain)
        elif kind in (LabelKind.DONE, LabelKind.FAIL):
            rule = ex.group_end(chain, leaf, kind is LabelKind.DONE) if chain else "the group ended"
        else:
            rule = "an internal step"
        steps.append(Step(label, rule, ex.where(leaf) if leaf > 0 else None))
    while j < len(endings):
        steps.append(Step(None, ex.ending(endings[j]), ex.op_where(endings[j].node)))
        j += 1
    return steps
