"""Breadth-first search on an LTS: BFS trees, shortest paths, backward closure.

Every function walks :attr:`semantics.lts.Lts.out` / :attr:`~semantics.lts.Lts.into`
(transition indices per state) and the ends of transitions in
:attr:`~semantics.lts.Lts.table` (integer arrays, no ``Transition`` objects), and returns
transition indices, so that a path is also a
witness (:class:`dcaverify.witness.Witness`). A :data:`TransitionFilter` restricts the
transitions a search may take. All run in time linear in the states and transitions
they visit.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable

from semantics.gcpause import gc_paused
from semantics.lts import Lts

__all__ = ["TransitionFilter", "backward_closure", "bfs_path", "bfs_tree", "tree_path"]

#: Whether a search may take the transition with this index.
TransitionFilter = Callable[[int], bool]


@gc_paused()  # see :mod:`semantics.gcpause`: per-state tables, nothing to collect
def bfs_tree(lts: Lts, start: int) -> tuple[list[int], list[int]]:
    """``(dist, parent)``: the BFS distance of every state from ``start`` (-1: unreachable)
    and the transition that first reached it (-1 for ``start`` and unreachable states).
    Successors are visited in transition order, so the tree, and every path read off it,
    is deterministic."""
    n = lts.n_states
    dist = [-1] * n
    parent = [-1] * n
    dist[start] = 0
    frontier = deque([start])
    out, dsts = lts.out, lts.table.dst
    while frontier:
        s = frontier.popleft()
        d = dist[s] + 1
        for ti in out[s]:
            t = dsts[ti]
            if dist[t] < 0:
                dist[t] = d
                parent[t] = ti
                frontier.append(t)
    return dist, parent


def tree_path(lts: Lts, parent: list[int], start: int, state: int) -> list[int]:
    """The transitions from ``start`` to ``state`` along the tree ``parent`` of :func:`bfs_tree`
    (a shortest path); raises ``ValueError`` when the tree does not reach ``state``."""
    path: list[int] = []
    cur = state
    srcs = lts.table.src
    while cur != start:
        ti = parent[cur]
        if ti < 0:
            raise ValueError(f"state {state} is not reachable")
        path.append(ti)
        cur = srcs[ti]
    return path[::-1]


@gc_paused()
def backward_closure(lts: Lts, seeds: Iterable[int], allowed: TransitionFilter | None) -> frozenset[int]:
    """Every state that reaches a seed through ``allowed`` transitions (``None``: all; seeds included)."""
    seen = set(seeds)
    work = list(seen)
    into, srcs = lts.into, lts.table.src
    while work:
        s = work.pop()
        for ti in into[s]:
            if allowed is not None and not allowed(ti):
                continue
            src = srcs[ti]
            if src not in seen:
                seen.add(src)
                work.append(src)
    return frozenset(seen)


def bfs_path(
    lts: Lts,
    start: int,
    goal: Callable[[int], bool],
    allowed: TransitionFilter,
    *,
    within: frozenset[int] | None = None,
    nonempty: bool = False,
) -> list[int] | None:
    """Shortest path of ``allowed`` transitions (staying ``within`` a state set if given) from
    ``start`` to a state satisfying ``goal``; ``nonempty`` asks for at least one step (so
    ``goal = start.__eq__`` finds a shortest cycle through ``start``). ``None``: there is none."""
    if not nonempty and goal(start):
        return []
    parent: dict[int, int] = {}
    seen = {start} if not nonempty else set()
    frontier = deque([start])
    out, dsts, srcs = lts.out, lts.table.dst, lts.table.src
    while frontier:
        s = frontier.popleft()
        for ti in out[s]:
            if not allowed(ti):
                continue
            d = dsts[ti]
            if d in seen or (within is not None and d not in within):
                continue
            seen.add(d)
            parent[d] = ti
            if goal(d):
                path: list[int] = []
                cur = d
                while True:
                    t = parent[cur]
                    path.append(t)
                    cur = srcs[t]
                    if cur == start:
                        break
                return path[::-1]
            frontier.append(d)
    return None
