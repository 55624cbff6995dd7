"""Deadlock by a reduced exploration: stubborn sets of controller events (Valmari).

:func:`por_explore` builds the part of the flat LTS (:func:`semantics.explore.explore`)
that the enabled events of a stubborn set (:mod:`dcaverify.compose.por_stubborn`) reach
from each stable configuration: the same configurations, chains and state annotations as
the flat explorer's, only fewer of them (states are numbered in its own breadth-first
order). :func:`por_deadlock` runs the flat deadlock check
(:func:`dcaverify.checks.deadlock.check_deadlock`) on it.

Why the verdict is the flat engine's (``docs/compositional.md``, "Interacting operands:
stubborn sets"): every deadlock reachable in the flat LTS is reachable in the reduced one
(Valmari's theorem for D1 and D2), and at the same distance — a flat run ``u t v`` to a
deadlock, ``t`` the first stubborn event on it, becomes ``t u v`` of the same length
(D1: the same reactions, so the same chains), and so on from the state after ``t``. So
for each set of blocked controllers the nearest deadlock is as near, and its witness is as
short as the flat engine's; it is a run of the flat LTS (the chains are the flat ones).
Where several deadlocks with one blocked set are equally near, the one shown may differ
from the flat engine's (the states are numbered differently), as may the order of equally
near findings.
"""

from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass

from dcaverify.checks.deadlock import check_deadlock
from dcaverify.verdict import CheckResult
from semantics.enabled import annotate, event_pos
from semantics.explore_ref import bin_pos, exploring, prepare
from semantics.lts import (
    Label,
    LabelKind,
    Lts,
    Preemption,
    RootStatus,
    StateInfo,
    Transition,
    new_transition,
)
from semantics.model import Model
from semantics.reaction_memo import Outcome, ReactionMemo
from semantics.terms import RUNNING, Layout

from .por_stubborn import Event, Stubborn, Tables

__all__ = ["Builder", "PorDeadlock", "PorStats", "Queued", "por_deadlock", "por_explore"]

_EMPTY: frozenset[str] = frozenset()


@dataclass(frozen=True)
class PorStats:
    """How much the reduced exploration did: ``states`` (all, chain states included),
    ``stable`` states expanded or not, and over the expanded ones the controller events
    enabled (``enabled``) against those explored (``explored``)."""

    states: int
    stable: int
    enabled: int
    explored: int


@dataclass(frozen=True)
class PorDeadlock:
    """The deadlock verdicts of one root from its reduced LTS (``lts``), and the counts."""

    results: tuple[CheckResult, ...]
    lts: Lts
    stats: PorStats


#: A stable state waiting to be expanded: (state, configuration, its fed ports, its enabled events).
Queued = tuple[int, int, frozenset[str], tuple[Event, ...]]


class Builder:
    """Mutable accumulator of one reduced exploration: the states, transitions and
    preemption records of the part of the flat LTS it builds, and the stable states still
    to expand. ``ordered=False`` expands them breadth-first by controller events (as the
    flat explorer does); ``ordered=True`` by their distance in transitions from the initial
    state (Dijkstra's order, chains weighing their length), which the goal-directed
    reduction (:mod:`dcaverify.compose.por_preemption`) needs to know when a goal's nearest
    occurrence has been found. ``dist`` is, per state, the length of the shortest path to
    it found so far (final for a stable state once it is popped)."""

    def __init__(self, lay: Layout, ordered: bool = False) -> None:
        self.lay = lay
        self.tab = Tables.of(lay)
        self.memo = ReactionMemo(lay)
        self.states: list[StateInfo] = [StateInfo(stable=False, root=RootStatus.IDLE)]
        self.dist: list[int] = [0]
        self.transitions: list[Transition] = []
        self.preemptions: list[Preemption] = []
        self.index: dict[int, int] = {}
        self.ordered = ordered
        self.queue: deque[Queued] = deque()
        self._heap: list[tuple[int, int, Queued]] = []
        self._waiting: dict[int, Queued] = {}  # ordered: stable states not expanded yet
        self.inst_index = {p: i for i, p in enumerate(lay.instances)}
        self.stable_count = 0
        self.enabled = 0
        self.explored = 0

    def label(self, kind: LabelKind, inst: int) -> Label:
        return Label(kind, self.lay.instances[inst])

    def pop(self) -> Queued | None:
        """The next stable state to expand (``None``: none is left)."""
        if not self.ordered:
            return self.queue.popleft() if self.queue else None
        while self._heap:
            d, sid, item = heapq.heappop(self._heap)
            if sid in self._waiting and d == self.dist[sid]:
                del self._waiting[sid]
                return item
        return None

    def stable(self, config: int, running: frozenset[str], dist: int) -> int:
        """The state of stable ``config`` (annotated as the flat explorer does:
        :func:`semantics.enabled.annotate`), queued on first sight when its root runs; a
        state still waiting is queued again when ``dist`` is shorter than its own."""
        sid = self.index.get(config)
        if sid is not None:
            if self.ordered and dist < self.dist[sid] and sid in self._waiting:
                self.dist[sid] = dist
                heapq.heappush(self._heap, (dist, sid, self._waiting[sid]))
            return sid
        lay = self.lay
        sid = len(self.states)
        self.index[config] = sid
        self.stable_count += 1
        vec = config.to_bytes(lay.size, "little")
        fed = lay.fed(vec) if lay.feeds else _EMPTY
        info, events = annotate(lay, vec[0], running, fed, self.inst_index)
        self.states.append(info)
        self.dist.append(dist)
        if vec[0] == RUNNING:
            item = (sid, config, fed, events)
            if self.ordered:
                self._waiting[sid] = item
                heapq.heappush(self._heap, (dist, sid, item))
            else:
                self.queue.append(item)
        return sid

    def chain(self, src: int, config: int, first: tuple[Label, int | None] | None, out: Outcome) -> None:
        """The chain ``first?, out.labels…`` from ``src`` (configuration ``config``) to the next
        stable configuration or, for a divergent reaction, back into the chain; its
        preemptions are recorded as the flat explorer records them (at the chain's first
        transition)."""
        lay, states = self.lay, self.states
        names = lay.instances
        for pe in out.preemptions:
            self.preemptions.append(
                Preemption(
                    len(self.transitions), bin_pos(lay, pe.node), names[lay.group_of[pe.node]], pe.winner
                )
            )
        steps: list[tuple[Label, int | None, bool]] = []
        if first is not None:
            steps.append((first[0], first[1], True))
        steps.extend((self.label(k, i), pos, False) for k, i, pos in out.labels)
        run, root = states[src].running, states[src].root
        d0 = self.dist[src]
        after: list[int] = []
        cur = src
        for j, (lab, pos, world) in enumerate(steps):
            if lab.kind is LabelKind.START:
                run = run | {lab.instance}
                if lab.instance == names[0]:
                    root = RootStatus.RUNNING
            else:
                run = run - {lab.instance}
                if lab.instance == names[0]:
                    root = RootStatus.DONE if lab.kind is LabelKind.DONE else RootStatus.FAILED
            if j < len(steps) - 1:
                nxt = len(states)
                states.append(StateInfo(False, root, run))
                self.dist.append(d0 + j + 1)
            elif out.cycle_start is None:
                nxt = self.stable((config & out.keep) | out.bits, run, d0 + j + 1)
            else:
                back = out.cycle_start + (1 if first is not None else 0) - 1
                nxt = after[back] if back >= 0 else src
            self.transitions.append(new_transition(cur, lab, nxt, pos, world))
            after.append(nxt)
            cur = nxt

    def follow(self, sid: int, config: int, vec: bytes, ev: Event, out: Outcome) -> None:
        """The chain of controller event ``ev`` (reaction ``out``) from stable state ``sid``."""
        x, ok = ev
        lab = self.label(LabelKind.DONE if ok else LabelKind.FAIL, x)
        self.chain(sid, config, (lab, event_pos(self.lay, vec, x)), out)

    def expand(self, sid: int, config: int, fed: frozenset[str], events: tuple[Event, ...]) -> None:
        """The chains of the stubborn enabled events of stable state ``sid`` (deadlock)."""
        lay = self.lay
        vec = config.to_bytes(lay.size, "little")
        stub = Stubborn(lay, self.tab, self.memo, config, vec, fed, events)
        chosen = stub.reduced()
        self.enabled += len(events)
        self.explored += len(chosen)
        for ev in chosen:
            self.follow(sid, config, vec, ev, stub.outcome(ev))

    def lts(self, root: str, complete: bool) -> Lts:
        return Lts(
            root=root,
            initial=0,
            states=tuple(self.states),
            transitions=tuple(self.transitions),
            preemptions=tuple(self.preemptions),
            complete=complete,
        )

    def stats(self) -> PorStats:
        return PorStats(len(self.states), self.stable_count, self.enabled, self.explored)


def por_explore(
    model: Model, root: str | None = None, *, max_states: int = 1_000_000
) -> tuple[Lts, PorStats]:
    """The reduced LTS of ``model`` from ``root`` (default: ``model.roots[0]``) and its counts.

    Every state and transition of it is one of the flat LTS's (up to numbering); it keeps
    every reachable deadlock at its flat distance. Expansion stops once ``max_states``
    states exist (``complete=False``), as :func:`semantics.explore.explore` does. Raises
    ``ValueError`` when the root is not a group instance of the model."""
    lay, root = prepare(model, root, max_states)
    with exploring(lay):
        b = Builder(lay)
        b.chain(0, 0, None, b.memo.initial())
        complete = True
        while b.queue:
            if len(b.states) >= max_states:
                complete = False
                break
            b.expand(*b.queue.popleft())
    return b.lts(root, complete), b.stats()


def por_deadlock(model: Model, root: str | None = None, max_states: int = 1_000_000) -> PorDeadlock:
    """The deadlock verdicts of ``root`` (:func:`dcaverify.checks.deadlock.check_deadlock` on
    the reduced LTS of :func:`por_explore`): the flat engine's verdicts, with witnesses that
    are flat runs as short as the flat engine's (see the module docstring)."""
    lts, stats = por_explore(model, root, max_states=max_states)
    return PorDeadlock(tuple(check_deadlock(model, lts)), lts, stats)
