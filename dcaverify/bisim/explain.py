"""Counterexamples for inequivalence: a distinguishing trace when there is one, else a
distinguishing formula built from the splitter history (see :mod:`dcaverify.bisim.formula`).

Both kinds are re-checked on the two LTSs before they are returned, so a witness is
never wrong, only (for the formula) sometimes long.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from dcaverify.bisim.formula import TRUE, BDia, Dia, Div, Formula, Neg, conj
from dcaverify.bisim.generic import TAU, GenericLts
from dcaverify.bisim.refine import SigEntry, Signature


class HistoryRefiner(Protocol):
    @property
    def n(self) -> int: ...

    def signatures(self, block: Sequence[int]) -> list[Signature]: ...


# ------------------------------------------------------------------ traces
@dataclass(frozen=True)
class TraceWitness:
    """After ``trace[:-1]`` (τ-steps in between when ``weak``), side ``side`` (0 or 1) can do
    ``trace[-1]`` and the other cannot."""

    trace: tuple[str, ...]
    side: int


_Pair = tuple[frozenset[int], frozenset[int]]


class _Runs:
    """Sets of states reached by a trace, τ-closed when ``weak``."""

    def __init__(self, lts: GenericLts, weak: bool) -> None:
        self.lts = lts
        self.weak = weak

    def close(self, states: set[int]) -> frozenset[int]:
        if not self.weak:
            return frozenset(states)
        seen = set(states)
        stack = list(states)
        while stack:
            s = stack.pop()
            for a, t in self.lts.out[s]:
                if a == TAU and t not in seen:
                    seen.add(t)
                    stack.append(t)
        return frozenset(seen)

    def start(self) -> frozenset[int]:
        return self.close({self.lts.initial})

    def step(self, states: frozenset[int], label: str) -> frozenset[int]:
        return self.close({t for s in states for a, t in self.lts.out[s] if a == label})

    def labels(self, states: frozenset[int]) -> set[str]:
        return {a for s in states for a, _t in self.lts.out[s] if not (self.weak and a == TAU)}

    def after(self, trace: Sequence[str]) -> frozenset[int]:
        cur = self.start()
        for a in trace:
            cur = self.step(cur, a)
        return cur


def trace_difference(a: GenericLts, b: GenericLts, weak: bool, max_pairs: int = 20000) -> TraceWitness | None:
    """A shortest trace that one LTS has and the other has not (visible labels only when
    ``weak``), or ``None`` when their trace sets agree (or ``max_pairs`` subset pairs were
    explored without finding one: see :func:`traces_agree`)."""
    return trace_search(a, b, weak, max_pairs)[0]


def traces_agree(a: GenericLts, b: GenericLts, weak: bool, max_pairs: int = 20000) -> bool | None:
    """Whether the trace sets agree; ``None`` when ``max_pairs`` did not suffice to decide."""
    witness, complete = trace_search(a, b, weak, max_pairs)
    if witness is not None:
        return False
    return True if complete else None


def trace_search(
    a: GenericLts, b: GenericLts, weak: bool, max_pairs: int = 20000
) -> tuple[TraceWitness | None, bool]:
    """:func:`trace_difference`, and whether the search was complete (explored every
    reachable pair of state sets)."""
    ra, rb = _Runs(a, weak), _Runs(b, weak)
    start = (ra.start(), rb.start())
    parent: dict[_Pair, tuple[_Pair, str] | None] = {start: None}
    queue = deque([start])

    def path_to(node: _Pair) -> list[str]:
        out: list[str] = []
        cur = parent[node]
        while cur is not None:
            prev, label = cur
            out.append(label)
            cur = parent[prev]
        return out[::-1]

    while queue and len(parent) <= max_pairs:
        node = queue.popleft()
        sa, sb = node
        for label in sorted(ra.labels(sa) | rb.labels(sb)):
            na, nb = ra.step(sa, label), rb.step(sb, label)
            if bool(na) != bool(nb):
                return TraceWitness(tuple([*path_to(node), label]), 0 if na else 1), True
            nxt = (na, nb)
            if nxt not in parent:
                parent[nxt] = (node, label)
                queue.append(nxt)
    return None, not queue


def has_trace(lts: GenericLts, trace: Sequence[str], weak: bool) -> bool:
    """Whether ``lts`` can perform ``trace`` (with τ-steps in between when ``weak``)."""
    return bool(_Runs(lts, weak).after(trace))


# ------------------------------------------------------------------ formulas
class FormulaBuilder:
    """Builds distinguishing formulas from the refinement ``history`` of ``refiner``
    (``history[j][s]``: the block of refiner state ``s`` after round ``j``)."""

    def __init__(self, refiner: HistoryRefiner, history: list[list[int]], branching: bool) -> None:
        self.refiner = refiner
        self.history = history
        self.branching = branching
        self._sigs: dict[int, list[Signature]] = {}
        self._reps: dict[int, dict[int, int]] = {}
        self._chi: dict[tuple[int, int], Formula] = {}
        self._dist: dict[tuple[int, int, int], Formula] = {}

    def _sig(self, level: int) -> list[Signature]:
        if level not in self._sigs:
            self._sigs[level] = self.refiner.signatures(self.history[level])
        return self._sigs[level]

    def _rep(self, level: int) -> dict[int, int]:
        if level not in self._reps:
            reps: dict[int, int] = {}
            for s, b in enumerate(self.history[level]):
                reps.setdefault(b, s)
            self._reps[level] = reps
        return self._reps[level]

    def chi(self, level: int, block: int) -> Formula:
        """Satisfied by exactly the states in ``block`` of round ``level``."""
        key = (level, block)
        if key in self._chi:
            return self._chi[key]
        if level == 0:
            result: Formula = TRUE
        else:
            rep = self._rep(level)[block]
            parent = self.history[level - 1][rep]
            parts = [self.chi(level - 1, parent)]
            for other, orep in sorted(self._rep(level).items()):
                if other != block and self.history[level - 1][orep] == parent:
                    parts.append(self.dist(level, block, other))
            result = conj(parts)
        self._chi[key] = result
        return result

    def dist(self, level: int, block: int, other: int) -> Formula:
        """True on ``block`` and false on ``other``: two blocks of round ``level`` that
        round ``level - 1`` still had together."""
        key = (level, block, other)
        if key in self._dist:
            return self._dist[key]
        reps = self._rep(level)
        s, t = reps[block], reps[other]
        parent = self.history[level - 1][s]
        sigs = self._sig(level - 1)
        mine = sigs[s] - sigs[t]
        if mine:
            result = self._entry(level - 1, parent, min(mine, key=_entry_key))
        else:
            result = Neg(self._entry(level - 1, parent, min(sigs[t] - sigs[s], key=_entry_key)))
        self._dist[key] = result
        return result

    def _entry(self, level: int, own_block: int, entry: SigEntry) -> Formula:
        label, target = entry
        if label is None:
            return Div(self.chi(level, own_block))
        if not self.branching:
            return Dia(label, self.chi(level, target))
        return BDia(self.chi(level, own_block), label, self.chi(level, target))

    def between(self, s: int, t: int) -> Formula:
        """A formula true on refiner state ``s`` and false on ``t`` (they must end in
        different blocks)."""
        for level in range(1, len(self.history)):
            bs, bt = self.history[level][s], self.history[level][t]
            if bs != bt:
                return self.dist(level, bs, bt)
        raise ValueError("the states are bisimilar: nothing distinguishes them")


def _entry_key(e: SigEntry) -> tuple[int, str, int]:
    # Prefer visible actions over τ and divergence: they make the easier explanation.
    label, block = e
    rank = 2 if label is None else (1 if label == TAU else 0)
    return (rank, label or "", block)


__all__ = [
    "FormulaBuilder",
    "TraceWitness",
    "has_trace",
    "trace_difference",
    "trace_search",
    "traces_agree",
]
