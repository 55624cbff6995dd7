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
from semantics.gcpause import gc_paused
from semantics.lts import Label, LabelKind, Lts

__all__ = ["Analysis", "analysis"]


class Analysis:
    """Derived tables of one LTS (each a ``cached_property``, computed when first asked; the
    large ones with the cyclic collector paused, :mod:`semantics.gcpause`)."""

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
        srcs = self.lts.table.src
        best: tuple[int, int] | None = None
        for ti in transitions:
            d = dist[srcs[ti]]
            if d >= 0 and (best is None or (d, ti) < best):
                best = (d, ti)
        return None if best is None else best[1]

    def path_through(self, ti: int) -> list[int]:
        """A shortest path that ends with transition ``ti``."""
        return [*self.path_to(self.lts.table.src[ti]), ti]

    @cached_property
    @gc_paused()
    def final(self) -> frozenset[int]:
        """States where the root has ended."""
        return frozenset(i for i, s in enumerate(self.lts.states) if s.root.ended)

    @cached_property
    @gc_paused()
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
    @gc_paused()
    def label_ids(self) -> tuple[dict[Label, int], tuple[int, ...]]:
        """``(index, ids)``: a number per distinct label, and the label number of each transition
        (comparing numbers is much cheaper than comparing :class:`~semantics.lts.Label` s)."""
        table = self.lts.table
        index: dict[Label, int] = {}
        # The table's own label numbers, renumbered in order of first use.
        renumber = [-1] * len(table.labels)
        for lid in table.label:
            if renumber[lid] < 0:
                renumber[lid] = index.setdefault(table.labels[lid], len(index))
        return index, tuple(renumber[lid] for lid in table.label)

    @cached_property
    @gc_paused()
    def enabled_done(self) -> tuple[frozenset[Label], ...]:
        """Per state, the ``done(x)`` labels of the controller events that can happen there."""
        lts = self.lts
        tt = lts.table
        done = [lab.kind is LabelKind.DONE for lab in tt.labels]
        table: list[set[Label] | None] = [None] * lts.n_states
        labels, srcs, lids = tt.labels, tt.src, tt.label
        for ti in (i for i, w in enumerate(tt.world) if w):
            lid = lids[ti]
            if done[lid]:
                s = srcs[ti]
                row = table[s]
                if row is None:
                    row = table[s] = set()
                row.add(labels[lid])
        empty: frozenset[Label] = frozenset()
        return tuple(empty if row is None else frozenset(row) for row in table)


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
