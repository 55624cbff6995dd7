"""Strongly connected components of an LTS (Tarjan's algorithm, iterative).

R. E. Tarjan, *Depth-first search and linear graph algorithms*, SIAM J. Comput. 1(2),
1972. One depth-first pass, time and memory linear in the states and transitions in
scope; an explicit stack instead of recursion, so an LTS of any depth is fine.

Only the *non-trivial* components are returned (two states or more, or one with a
self-loop): those are the places where a run can stay for ever, which is what the
non-termination check and the response properties look for.

Why not networkx: ``networkx.strongly_connected_components`` needs a ``DiGraph`` of the
LTS first. On the LTS of ``(a0, …, a16) :; x`` (seventeen concurrent ``terminates``
controllers: 131,124 states, 1,114,165 transitions) this function took 0.86 s, while
building the ``DiGraph`` took 1.42 s and networkx's SCCs 0.74 s more (2.16 s in all;
CPython 3.11, networkx 3.6). Breadth-first search is the same story (0.08 s here against
0.12 s for networkx, graph not counted), so :mod:`dcaverify.graph.search` is ours too.
"""

from __future__ import annotations

from collections.abc import Iterable

from dcaverify.graph.search import TransitionFilter
from semantics.gcpause import gc_paused
from semantics.lts import Lts

__all__ = ["sccs"]


def _acyclic(succ: list[list[int]], size: int) -> bool:
    """Whether the graph ``succ`` (``size`` states in scope; rows outside it are empty) has no
    cycle: Kahn's topological sort removes every state. A few list operations per edge,
    against Tarjan's stack work, and most LTSs of terminating tasks are acyclic; on a cyclic
    one, :func:`sccs` goes on with Tarjan's algorithm, so its result and order are unchanged."""
    indeg = [0] * len(succ)
    for row in succ:
        for d in row:
            indeg[d] += 1
    ready = [s for s, row in enumerate(succ) if row and not indeg[s]]
    # States in scope without edges in or out are trivially acyclic; count them as removed.
    removed = size - sum(1 for s, row in enumerate(succ) if row or indeg[s])
    while ready:
        s = ready.pop()
        removed += 1
        for d in succ[s]:
            indeg[d] -= 1
            if not indeg[d]:
                ready.append(d)
    return removed == size


@gc_paused()  # it allocates per state and frees nothing: the collector would only rescan
def sccs(
    lts: Lts, allowed: TransitionFilter | None, states: Iterable[int] | None = None
) -> list[frozenset[int]]:
    """The non-trivial strongly connected components of the graph of ``allowed`` transitions
    (``None``: all) restricted to ``states`` (``None``: every state), in the order Tarjan's
    algorithm completes them (roots visited in increasing state number)."""
    n = lts.n_states
    scope = None if states is None else set(states)
    out, dsts = lts.out, lts.table.dst
    succ: list[list[int]] = [[] for _ in range(n)]
    self_loop = [False] * n
    for s in range(n) if scope is None else scope:
        row = succ[s]
        for ti in out[s]:
            if allowed is None or allowed(ti):
                d = dsts[ti]
                if scope is None or d in scope:
                    row.append(d)
                    if d == s:
                        self_loop[s] = True
    if _acyclic(succ, n if scope is None else len(scope)):
        return []
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    result: list[frozenset[int]] = []
    counter = 0
    for root in range(n) if scope is None else sorted(scope):
        if index[root] >= 0:
            continue
        work: list[tuple[int, int]] = [(root, 0)]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            v, i = work[-1]
            if i < len(succ[v]):
                work[-1] = (v, i + 1)
                w = succ[v][i]
                if index[w] < 0:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, 0))
                elif on_stack[w]:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                comp: list[int] = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or self_loop[v]:
                    result.append(frozenset(comp))
    return result
