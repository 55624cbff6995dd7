"""The derived tables of one LTS, computed on first use and cached while the LTS lives.

:class:`Analysis` holds what several checks ask of the same LTS: the breadth-first tree
from the initial state (so that the shortest path to *any* of a set of targets is read
off one tree; the same lengths as :meth:`semantics.lts.Lts.shortest_path`), the final
states, the dead ends and the unexplored frontier, the states that can still end, and
the ``done`` events enabled in each state. It is explicit mutable state kept apart from
the frozen :class:`~semantics.lts.Lts`; :func:`analysis` gives the one per LTS.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable
from functools import cached_property

from dcaverify.graph.search import backward_closure, bfs_tree, tree_path
from semantics.lts import Label, LabelKind, Lts

__all__ = ["Analysis", "analysis"]


class Analysis:
    """Derived tables of one LTS (each a ``cached_property``, computed when first asked)."""

    def __init__(self, lts: Lts) -> None:
        self.lts = lts

    @cached_property
    def bfs(self) -> tuple[list[int], list[int]]:
        """``(dist, parent)`` of :func:`~dcaverify.graph.search.bfs_tree` from the initial state."""
        return bfs_tree(self.lts, self.lts.initial)

    def path_to(self, state: int) -> list[int]:
        """Transition indices of a shortest path from the initial state to ``state``."""
        return tree_path(self.lts, self.bfs[1], self.lts.initial, state)

    def nearest(self, states: Iterable[int]) -> int | None:
        """The reachable target closest to the initial state (ties: the lowest state number)."""
        dist, _ = self.bfs
        best: tuple[int, int] | None = None
        for s in states:
            if dist[s] >= 0 and (best is None or (dist[s], s) < best):
                best = (dist[s], s)
        return None if best is None else best[1]

    def nearest_transition(self, transitions: Iterable[int]) -> int | None:
        """The transition whose source is closest to the initial state (ties: the lowest index)."""
        dist, _ = self.bfs
        trans = self.lts.transitions
        best: tuple[int, int] | None = None
        for ti in transitions:
            d = dist[trans[ti].src]
            if d >= 0 and (best is None or (d, ti) < best):
                best = (d, ti)
        return None if best is None else best[1]

    def path_through(self, ti: int) -> list[int]:
        """A shortest path that ends with transition ``ti``."""
        return [*self.path_to(self.lts.transitions[ti].src), ti]

    @cached_property
    def final(self) -> frozenset[int]:
        """States where the root has ended."""
        return frozenset(i for i, s in enumerate(self.lts.states) if s.root.ended)

    @cached_property
    def dead_ends(self) -> frozenset[int]:
        """States without successors: final states, stuck configurations, and (in a partial LTS)
        the unexplored frontier."""
        return frozenset(i for i, row in enumerate(self.lts.out) if not row)

    @cached_property
    def frontier(self) -> frozenset[int]:
        """States that may be unexplored: on a partial LTS, every dead end whose root has not
        ended (a stuck configuration cannot be told from an unexpanded one); empty otherwise."""
        if self.lts.complete:
            return frozenset()
        return frozenset(s for s in self.dead_ends if not self.lts.states[s].root.ended)

    @cached_property
    def can_end(self) -> frozenset[int]:
        """States from which a final state is reachable (backward reachability)."""
        return backward_closure(self.lts, self.final, None)

    @cached_property
    def may_end(self) -> frozenset[int]:
        """States from which a final state *or the unexplored frontier* is reachable: outside
        this set the root can never end, even on a partial LTS (all that such a state reaches
        has been explored). Equal to :attr:`can_end` on a complete LTS."""
        if self.lts.complete:
            return self.can_end
        return backward_closure(self.lts, self.final | self.frontier, None)

    @cached_property
    def label_ids(self) -> tuple[dict[Label, int], tuple[int, ...]]:
        """``(index, ids)``: a number per distinct label, and the label number of each transition
        (comparing numbers is much cheaper than comparing :class:`~semantics.lts.Label` s)."""
        index: dict[Label, int] = {}
        ids = tuple(index.setdefault(t.label, len(index)) for t in self.lts.transitions)
        return index, ids

    @cached_property
    def enabled_done(self) -> tuple[frozenset[Label], ...]:
        """Per state, the ``done(x)`` labels of the controller events that can happen there."""
        lts = self.lts
        table: list[set[Label]] = [set() for _ in lts.states]
        for t in lts.transitions:
            if t.world and t.label.kind is LabelKind.DONE:
                table[t.src].add(t.label)
        return tuple(frozenset(row) for row in table)


_CACHE: dict[int, Analysis] = {}


def analysis(lts: Lts) -> Analysis:
    """The (cached) :class:`Analysis` of ``lts``; the cache entry goes when the LTS does."""
    key = id(lts)
    found = _CACHE.get(key)
    if found is not None and found.lts is lts:
        return found
    made = Analysis(lts)
    _CACHE[key] = made
    weakref.finalize(lts, _CACHE.pop, key, None)
    return made
