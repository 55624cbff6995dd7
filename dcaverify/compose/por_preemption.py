"""Preemption by a goal-directed reduced exploration: stubborn sets that keep visible events.

The preemption check (:func:`dcaverify.checks.preemption.check_preemption`) reads, of each
``P # Q`` of each group instance, only whether certain **visible events** occur on some run
and how near the nearest occurrence is:

* a ``start`` of a leaf of the composite (is it reached; the witness of "neither side
  wins" is the nearest such start), of a leaf of each side (does the side ever start),
  and of a leaf of each part sequenced after it (does what follows ever start);
* a **decision** of the composite won by each side (a preemption record; the witness of
  "this side never wins" is the nearest decision won by the other side, measured at the
  stable state before its chain).

Each of these is a *goal*. :func:`preemption_explore` builds the part of the flat LTS that
stubborn sets of *question-guided* form reach (Valmari; Kristensen, Schmidt & Valmari,
*Question-guided stubborn set methods for state properties*, FMSD 2006 — the same as
Godefroid's persistent sets with a visibility condition): in each stable configuration
``s`` the set ``T`` of controllers whose enabled events are explored is

* closed under the rules of :class:`~dcaverify.compose.por_stubborn.Stubborn` (**D1**:
  for ``t`` in ``T`` and a run ``u`` of events outside ``T``, ``u t`` runs only if ``t u``
  runs, to the same configuration, with the same reactions), and
* an **up-set** of every goal still open: every run from ``s`` whose last event's chain
  holds the goal holds an event of ``T`` (the goal's visible event cannot happen before
  some event of ``T``).

Then every goal occurrence is kept **at its flat distance**: a shortest flat run ``w`` from
``s`` to an occurrence holds an event of ``T``; with ``t`` the first, ``w = u t v`` becomes
``t u v`` (D1), the same events with the same reactions, the occurrence no later; ``t`` is
explored from ``s``, and the argument repeats from the state after it on a shorter run.
The induction is on the length of ``w``, so no cycle proviso is needed (the proviso of the
classical visible-event conditions guards against an event being ignored for ever round a
cycle; here every step of the induction makes progress on ``w`` itself).

The up-sets come from the term (docs/compositional.md, "Preemption by stubborn sets"): a
subtree of a running node changes only by events of controllers running below it, or by
an abort from the other side of a ``#`` above it. So a start of a leaf below an idle node
needs a first step below its lowest running ancestor (and, under a ``:;`` that could
restart it, on the other sides of the ``#`` s above that ancestor); a decision won by side
``S`` of a running composite needs an event below ``S`` (below the whole composite and its
guards, under a ``:;``); of an idle composite, a start of it first.

**Goals close.** States are expanded in order of their distance from the initial state
(:class:`~dcaverify.compose.por.Builder` with ``ordered=True``). Once a state at distance
``d`` is popped and a goal's nearest occurrence found so far is at most ``d``, no state
expanded later can give a nearer one; the goal is closed and no longer asks for an up-set.
When every goal is closed, nothing more needs exploring. (A goal that nothing reaches
keeps its up-set, which empties once no run can reach it: a side that cannot end.)

The verdicts on the reduced LTS equal the flat ones: each is a statement about which goals
occur and about the nearest occurrence, and the winner/loser rule, checked on every
decision, is a property of each decision's reaction, the same reactions as the flat
engine's (the reduced LTS holds fewer decisions, so the count in a ``pass`` message is of
the decisions it holds, and it says so).
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass, replace
from typing import assert_never

from dcaverify.checks.preemption import check_preemption
from dcaverify.checks.term_walk import leaves as term_leaves
from dcaverify.verdict import CheckResult, Status
from semantics.explore_ref import exploring, prepare
from semantics.lts import LabelKind, Lts, Side
from semantics.model import Bin, Leaf, Model, TermNode
from semantics.operators import Op
from semantics.reaction_memo import Outcome
from semantics.terms import K_CTRL, K_DIS, K_GROUP, RUNNING, Layout

from .por import Builder, PorStats
from .por_stubborn import Event, Stubborn

__all__ = ["Goal", "GoalKind", "PorPreemption", "goals_of", "por_preemption", "preemption_explore"]


class GoalKind(enum.Enum):
    """What a goal waits for."""

    START = "start"
    """A ``start`` of one of the goal's leaves."""
    WIN = "win"
    """A decision of the goal's ``#`` won by the goal's side."""


@dataclass(frozen=True)
class Goal:
    """One visible event the preemption check asks about. ``START``: ``leaves`` are the
    layout leaves any of whose starts is the event, ``node`` the ``#`` it belongs to;
    ``WIN``: ``node`` is the ``#`` node and ``side`` the winner."""

    kind: GoalKind
    node: int
    side: Side | None = None
    leaves: tuple[int, ...] = ()


@dataclass(frozen=True)
class PorPreemption:
    """The preemption verdicts of one root from its reduced LTS (``lts``), and the counts;
    ``goals`` is how many visible events were asked about."""

    results: tuple[CheckResult, ...]
    lts: Lts
    stats: PorStats
    goals: int


def _region_leaves(lay: Layout, n: int) -> tuple[int, ...]:
    """The leaves of ``n``'s subtree in its own region (laid out contiguously, pre-order)."""
    return tuple(m for m in range(n, lay.end[n]) if lay.kind[m] in (K_CTRL, K_GROUP))


def _after(term: TermNode, target_pos: int | None) -> tuple[Bin, list[TermNode]] | None:
    """The ``#`` at ``target_pos`` in ``term`` and the parts sequenced after it there (the
    flat check's ``_after``: right operands of ``;``, ``:``, ``:;`` whose left holds it)."""
    stack: list[tuple[TermNode, list[TermNode]]] = [(term, [])]
    while stack:
        n, pending = stack.pop()
        if isinstance(n, Leaf):
            continue
        if n.op is Op.DIS and n.pos == target_pos:
            return n, pending
        seq = n.op in (Op.SEQ, Op.COND, Op.REC)
        stack.append((n.right, pending))
        stack.append((n.left, [n.right, *pending] if seq else pending))
    return None


def goals_of(model: Model, lay: Layout) -> list[Goal]:
    """Every goal of the preemption check of ``lay``'s root (see the module docstring)."""
    out: list[Goal] = []
    for g, first in enumerate(lay.term_root):
        if first < 0:
            continue
        term = model.term_of(lay.instances[g])
        by_pos = {lay.pos[m]: m for m in range(first, lay.region_end[g]) if lay.kind[m] in (K_CTRL, K_GROUP)}
        for d in range(first, lay.region_end[g]):
            if lay.kind[d] != K_DIS:
                continue
            out.append(Goal(GoalKind.START, d, None, _region_leaves(lay, d)))
            for side, n in ((Side.LEFT, lay.left[d]), (Side.RIGHT, lay.right[d])):
                out.append(Goal(GoalKind.START, d, side, _region_leaves(lay, n)))
                out.append(Goal(GoalKind.WIN, d, side))
            found = None if term is None else _after(term, lay.pos[d])
            for part in [] if found is None else found[1]:
                part_leaves = tuple(by_pos[leaf.pos] for leaf in term_leaves(part) if leaf.pos in by_pos)
                out.append(Goal(GoalKind.START, d, None, part_leaves))
    return out


class _Search:
    """The goals, which are still open, and where each one's nearest occurrence lies."""

    def __init__(self, lay: Layout, goals: list[Goal]) -> None:
        self.lay = lay
        self.goals = goals
        self.best: list[int | None] = [None] * len(goals)
        self.open: set[int] = set(range(len(goals)))
        self.by_leaf: dict[int, list[int]] = {}
        self.by_win: dict[tuple[int, Side], int] = {}
        for gi, goal in enumerate(goals):
            if goal.kind is GoalKind.START:
                for m in goal.leaves:
                    self.by_leaf.setdefault(m, []).append(gi)
            else:
                assert goal.side is not None
                self.by_win[(goal.node, goal.side)] = gi
        self.leaf_of: dict[tuple[int, int | None], int] = {}
        for i, ls in enumerate(lay.inst_leaves):
            for m in ls:
                self.leaf_of[(i, lay.pos[m])] = m

    def _found(self, gi: int, at: int) -> None:
        b = self.best[gi]
        if b is None or at < b:
            self.best[gi] = at

    def observe(self, dist: int, offset: int, out: Outcome) -> None:
        """Record the goals that a chain from a stable state at ``dist`` holds (its reaction
        ``out``, after ``offset`` steps: 1 for a controller event, 0 for the first reaction)."""
        for j, (k, i, pos) in enumerate(out.labels):
            if k is LabelKind.START and pos is not None:
                m = self.leaf_of.get((i, pos))
                for gi in self.by_leaf.get(m, ()) if m is not None else ():
                    self._found(gi, dist + offset + j)
        for pe in out.preemptions:
            won = self.by_win.get((pe.node, pe.winner))
            if won is not None:
                self._found(won, dist)

    def close(self, dist: int) -> None:
        """Close the goals whose nearest occurrence is no farther than ``dist`` (see the
        module docstring): every state expanded from now on lies at least that far."""
        self.open = {gi for gi in self.open if (b := self.best[gi]) is None or b > dist}

    def upset(self, stub: Stubborn, vec: bytes) -> set[int] | None:
        """The controllers that an up-set of every open goal holds in configuration ``vec``;
        ``None`` where none is bounded (then every enabled event is explored)."""
        lay, tab = self.lay, stub.tab
        out: set[int] = set()
        for gi in self.open:
            goal = self.goals[gi]
            d = goal.node
            if goal.kind is GoalKind.START:
                if any(vec[m] == RUNNING for m in goal.leaves):
                    # started on every run here, so found before and closed at this distance:
                    # an open one means an unexpected order; explore everything then
                    return None
                if not stub.could_start(list(goal.leaves), out):
                    return None
            elif goal.kind is GoalKind.WIN:
                if vec[d] == RUNNING:
                    side = lay.left[d] if goal.side is Side.LEFT else lay.right[d]
                    stub.below(side, out)
                    if tab.rec_above[d]:
                        # the composite may be aborted or end, and a `:;` start it again
                        stub.below(d, out)
                        stub.guards(d, out)
                elif not stub.could_start([d], out):
                    return None
            else:
                assert_never(goal.kind)
        return out


def preemption_explore(
    model: Model, root: str | None = None, *, max_states: int = 1_000_000
) -> tuple[Lts, PorStats, int]:
    """The goal-directed reduced LTS of ``model`` from ``root`` (default: ``model.roots[0]``),
    its counts and the number of goals: a part of the flat LTS (up to numbering) that holds,
    for every goal of the preemption check, an occurrence at the flat engine's distance
    when it has one. Expansion stops once ``max_states`` states exist (``complete=False``).
    Raises ``ValueError`` when the root is not a group instance of the model."""
    lay, root = prepare(model, root, max_states)
    with exploring(lay):
        b = Builder(lay, ordered=True)
        search = _Search(lay, goals_of(model, lay))
        first = b.memo.initial()
        search.observe(0, 0, first)
        b.chain(0, 0, None, first)
        complete = True
        while search.open:
            item = b.pop()
            if item is None:
                break
            if len(b.states) >= max_states:
                complete = False
                break
            sid, config, fed, events = item
            search.close(b.dist[sid])
            if not search.open:
                break
            vec = config.to_bytes(lay.size, "little")
            stub = Stubborn(lay, b.tab, b.memo, config, vec, fed, events)
            seeds = search.upset(stub, vec)
            chosen: tuple[Event, ...] | None = None if seeds is None else stub.closed(seeds)
            if chosen is None:
                chosen = events
            b.enabled += len(events)
            b.explored += len(chosen)
            for ev in chosen:
                out = stub.outcome(ev)
                search.observe(b.dist[sid], 1, out)
                b.follow(sid, config, vec, ev, out)
    return b.lts(root, complete), b.stats(), len(search.goals)


_COUNT = re.compile(r"in all (\d+) decisions$")


def por_preemption(model: Model, root: str | None = None, max_states: int = 1_000_000) -> PorPreemption:
    """The preemption verdicts of ``root`` (:func:`dcaverify.checks.preemption.check_preemption`
    on the reduced LTS of :func:`preemption_explore`): the flat engine's verdicts, each
    witness a flat run whose decisive step is as near as the flat engine's (see the module
    docstring). A ``pass`` counts the decisions of the reduced LTS, and says so."""
    lts, stats, goals = preemption_explore(model, root, max_states=max_states)
    results = []
    for r in check_preemption(model, lts):
        if r.status is Status.PASS and _COUNT.search(r.message):
            r = replace(
                r, message=_COUNT.sub(r"in all \1 decisions the reduced exploration holds", r.message)
            )
        results.append(r)
    return PorPreemption(tuple(results), lts, stats, goals)
