"""Minimisation and equivalence of LTSs modulo bisimulation (mCRL2's ``lts_equivalence``).

* :class:`Equivalence` — the equivalences offered, with parse/print/description;
* :func:`minimise` — the quotient of an LTS modulo one of them;
* :func:`equivalent` — whether two LTSs are equivalent, with a checked counterexample.

Everything works on :class:`~dcaverify.bisim.generic.GenericLts` (labels are strings,
``tau`` internal), so it applies to any LTS: one explored from a spec
(:func:`~dcaverify.bisim.generic.from_lts`) or one read from an ``.aut`` file.
The algorithms and the papers they come from are in :mod:`dcaverify.bisim`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from dcaverify.bisim.branching import BranchingRefiner
from dcaverify.bisim.explain import FormulaBuilder, has_trace, trace_search
from dcaverify.bisim.formula import Checker, Formula, distinguishes, leading_trace, show, simplify
from dcaverify.bisim.generic import TAU, GenericLts, disjoint_union, from_lts
from dcaverify.bisim.refine import refine, refine_incremental
from dcaverify.bisim.strong import StrongRefiner
from dcaverify.refinement.check import TraceKind, trace_equivalent

__all__ = [
    "TAU",
    "EquivResult",
    "Equivalence",
    "GenericLts",
    "Relation",
    "TraceKind",
    "equivalent",
    "from_lts",
    "minimise",
    "parse_relation",
    "quotient",
]


class Equivalence(enum.Enum):
    """The equivalences of :func:`minimise` and :func:`equivalent`."""

    #: Strong bisimulation (Park 1981, Milner 1989): τ is an ordinary label.
    STRONG = "strong"
    #: Branching bisimulation (van Glabbeek and Weijland, JACM 43(3), 1996): abstracts
    #: from τ-steps, keeps branching structure; does not see divergence.
    BRANCHING = "branching"
    #: Divergence-preserving branching bisimulation (van Glabbeek, Luttik and Trčka,
    #: Fundamenta Informaticae 93, 2009): branching, and keeps infinite τ-runs, so
    #: non-termination is preserved.
    DIVBRANCHING = "divbranching"

    @staticmethod
    def parse(text: str) -> Equivalence:
        """From the short name (also mCRL2's: ``bisim``, ``branching-bisim``,
        ``dpbranching-bisim``); ``ValueError`` naming the choices otherwise."""
        key = text.strip().lower()
        aliases = {
            "strong": Equivalence.STRONG,
            "bisim": Equivalence.STRONG,
            "branching": Equivalence.BRANCHING,
            "branching-bisim": Equivalence.BRANCHING,
            "divbranching": Equivalence.DIVBRANCHING,
            "dpbranching": Equivalence.DIVBRANCHING,
            "dpbranching-bisim": Equivalence.DIVBRANCHING,
            "divergence-preserving": Equivalence.DIVBRANCHING,
        }
        if key not in aliases:
            choices = ", ".join(e.value for e in Equivalence)
            raise ValueError(f"unknown equivalence {text!r}; choose one of: {choices}")
        return aliases[key]

    def __str__(self) -> str:
        return self.value

    @property
    def description(self) -> str:
        return {
            Equivalence.STRONG: "strong bisimulation",
            Equivalence.BRANCHING: "branching bisimulation",
            Equivalence.DIVBRANCHING: "divergence-preserving branching bisimulation",
        }[self]

    @property
    def weak(self) -> bool:
        """Whether τ-steps are abstracted from."""
        return self is not Equivalence.STRONG


def _refiner(lts: GenericLts, equivalence: Equivalence) -> StrongRefiner | BranchingRefiner:
    if equivalence is Equivalence.STRONG:
        return StrongRefiner(lts)
    return BranchingRefiner(lts, divergence=equivalence is Equivalence.DIVBRANCHING)


#: What ``dca equiv`` can compare modulo: a bisimulation or a trace equivalence.
Relation = Equivalence | TraceKind


def parse_relation(text: str) -> Relation:
    """A bisimulation (:meth:`Equivalence.parse`) or ``trace`` / ``weak-trace``;
    ``ValueError`` naming every choice otherwise."""
    key = text.strip().lower()
    for kind in TraceKind:
        if key == kind.value:
            return kind
    try:
        return Equivalence.parse(text)
    except ValueError:
        choices = ", ".join([*(e.value for e in Equivalence), *(k.value for k in TraceKind)])
        raise ValueError(f"unknown equivalence {text!r}; choose one of: {choices}") from None


def minimise(lts: GenericLts, equivalence: Equivalence = Equivalence.BRANCHING) -> GenericLts:
    """The quotient of the reachable part of ``lts`` modulo ``equivalence``: one state per
    class, numbered breadth-first from the initial state (0). Deterministic: equal inputs
    give equal outputs. Inert τ-steps disappear under the branching variants; under
    divergence-preserving branching bisimulation a divergent class keeps a τ-self-loop."""
    return quotient(lts, equivalence)[0]


def quotient(
    lts: GenericLts, equivalence: Equivalence = Equivalence.BRANCHING
) -> tuple[GenericLts, list[int]]:
    """:func:`minimise`, and for each state of ``lts`` its state in the quotient (``-1``:
    unreachable), so that pictures can say what a class stands for."""
    lts.validate()
    reach = lts.reachable()
    refiner = _refiner(reach, equivalence)
    block = refine_incremental(refiner)
    trans = refiner.quotient_transitions(block)
    n_blocks = max(block) + 1 if block else 1
    initial = block[refiner.state_map[reach.initial]]
    # Number the classes breadth-first from the initial one, as `GenericLts.reachable` does.
    q = GenericLts(initial, n_blocks, tuple(sorted(trans)))
    order, index = [initial], {initial: 0}
    i = 0
    while i < len(order):
        for _a, t in q.out[order[i]]:
            if t not in index:
                index[t] = len(order)
                order.append(t)
        i += 1
    moved = ((index[s], a, index[t]) for s, a, t in q.transitions if s in index)
    result = GenericLts(0, len(order), tuple(sorted(moved)))
    # `reachable` numbered reach's states breadth-first from lts.initial: redo it for the map.
    bfs, seen = [lts.initial], {lts.initial: 0}
    i = 0
    while i < len(bfs):
        for _a, t in lts.out[bfs[i]]:
            if t not in seen:
                seen[t] = len(bfs)
                bfs.append(t)
        i += 1
    mapping = [-1] * lts.n_states
    for s, r in seen.items():
        mapping[s] = index.get(block[refiner.state_map[r]], -1)
    return result, mapping


@dataclass(frozen=True)
class EquivResult:
    """The answer of :func:`equivalent`.

    When not equivalent: ``trace`` is the run the counterexample is about and
    ``explanation`` says what differs at its end, in words; ``formula`` is set when no
    single trace shows the difference (the branching structure or divergence differs), or
    when asked for, and is a modal formula that the first LTS satisfies and the second
    does not (or the reverse: ``formula_holder`` says which, 0 or 1); ``holder`` is the
    side that can do the trace. Every counterexample has been checked on both LTSs.
    """

    equivalent: bool
    equivalence: Relation
    trace: list[str] | None = None
    explanation: str | None = None
    formula: Formula | None = None
    holder: int = 0
    formula_holder: int = 0


def equivalent(
    a: GenericLts,
    b: GenericLts,
    equivalence: Relation = Equivalence.BRANCHING,
    names: tuple[str, str] = ("the first", "the second"),
    with_formula: bool = False,
) -> EquivResult:
    """Whether the initial states of ``a`` and ``b`` are equivalent; if not, a checked
    counterexample (see :class:`EquivResult`). ``with_formula``: for a bisimulation, also
    a distinguishing Hennessy–Milner formula when a trace already shows the difference
    (as ``ltscompare --counter-example`` gives)."""
    a.validate()
    b.validate()
    a, b = a.reachable(), b.reachable()
    if isinstance(equivalence, TraceKind):
        return _trace_equivalent(a, b, equivalence, names)
    union, shift = disjoint_union(a, b)
    refiner = _refiner(union, equivalence)
    final = refine_incremental(refiner)
    sa, sb = refiner.state_map[a.initial], refiner.state_map[b.initial + shift]
    if final[sa] == final[sb]:
        return EquivResult(True, equivalence)

    weak = equivalence.weak
    tw, complete = trace_search(a, b, weak, 20000)
    if tw is not None:
        lts_yes, lts_no = (a, b) if tw.side == 0 else (b, a)
        # Re-check the claim on both sides: the can-side has the trace, the other not.
        assert has_trace(lts_yes, tw.trace, weak) and not has_trace(lts_no, tw.trace, weak)
        yes, no = names[tw.side], names[1 - tw.side]
        prefix = ", ".join(tw.trace[:-1])
        where = f"after {prefix}" if prefix else "initially"
        steps = " (τ-steps aside)" if weak else ""
        explanation = f"{where}{steps}, {yes} can do {tw.trace[-1]} and {no} cannot"
        f = _formula(refiner, a, b, sa, sb, weak) if with_formula else None
        return EquivResult(False, equivalence, list(tw.trace), explanation, f, tw.side, 0)

    f = _formula(refiner, a, b, sa, sb, weak)
    same = "both have the same traces, but " if complete else ""
    explanation = f"{same}{names[0]} satisfies {show(f)} and {names[1]} does not ({legend(weak)})"
    return EquivResult(False, equivalence, leading_trace(f), explanation, f, 0, 0)


def legend(weak: bool) -> str:
    """How to read the formulas of :func:`show`."""
    if weak:
        return (
            "<<x>>φ: can do x, after internal steps, and reach φ; (ψ)<<x>>φ: the same, passing only "
            "through states satisfying ψ; <<diverge>>: can run internally for ever"
        )
    return "<x>φ: can do x and reach φ"


def _formula(
    refiner: StrongRefiner | BranchingRefiner, a: GenericLts, b: GenericLts, sa: int, sb: int, weak: bool
) -> Formula:
    """A formula ``a`` satisfies and ``b`` does not, from the splitter history (plain
    refinement, which keeps every round's partition), checked and shrunk."""
    history = refine(refiner, keep_history=True)
    builder = FormulaBuilder(refiner, history, branching=weak)
    f = builder.between(sa, sb)
    ca, cb = Checker(a), Checker(b)
    if not distinguishes(f, ca, cb):  # pragma: no cover - would be a bug in the construction
        raise AssertionError("internal error: the distinguishing formula does not distinguish")
    return simplify(f, lambda g: distinguishes(g, ca, cb))


def _trace_equivalent(a: GenericLts, b: GenericLts, kind: TraceKind, names: tuple[str, str]) -> EquivResult:
    r = trace_equivalent(a, b, kind)
    if r.equivalent:
        return EquivResult(True, kind)
    yes, no = names[r.side], names[1 - r.side]
    prefix = ", ".join(r.trace[:-1])
    where = f"after {prefix}" if prefix else "initially"
    steps = " (τ-steps aside)" if kind.weak else ""
    explanation = f"{where}{steps}, {yes} can do {r.trace[-1]} and {no} cannot"
    return EquivResult(False, kind, list(r.trace), explanation, None, r.side)
