"""``dcaverify.graph.scc.sccs`` answers an acyclic graph without Tarjan's pass, and the same.

The short cut (Kahn's topological sort, :func:`dcaverify.graph.scc._acyclic`) must say
"acyclic" exactly when there is no cycle in the graph of allowed transitions within the
scope, self-loops included; the components are checked against mutual reachability.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from dcaverify.graph.scc import _acyclic, sccs
from semantics.lts import Label, LabelKind, Lts, RootStatus, StateInfo, Transition

_N = 7


def _lts(edges: list[tuple[int, int]]) -> Lts:
    states = tuple(StateInfo(stable=True, root=RootStatus.RUNNING) for _ in range(_N))
    tau = Label(LabelKind.TAU)
    return Lts("main", 0, states, tuple(Transition(a, tau, b) for a, b in edges))


def _reach(edges: list[tuple[int, int]], scope: set[int]) -> list[set[int]]:
    """Per state, the states reachable in one or more steps within ``scope``."""
    reach = [set[int]() for _ in range(_N)]
    for a, b in edges:
        if a in scope and b in scope:
            reach[a].add(b)
    for _ in range(_N):
        for a in range(_N):
            for b in list(reach[a]):
                reach[a] |= reach[b]
    return reach


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    st.lists(st.tuples(st.integers(0, _N - 1), st.integers(0, _N - 1)), max_size=12),
    st.one_of(st.none(), st.sets(st.integers(0, _N - 1))),
    st.sets(st.integers(0, 11)),
)
def test_sccs_are_the_sets_of_mutually_reachable_states(
    edges: list[tuple[int, int]], states: set[int] | None, banned: set[int]
) -> None:
    lts = _lts(edges)
    scope = set(range(_N)) if states is None else states
    allowed_edges = [e for i, e in enumerate(edges) if i not in banned]
    reach = _reach(allowed_edges, scope)
    want = {frozenset({s} | {t for t in reach[s] if s in reach[t]}) for s in scope if s in reach[s]}
    got = sccs(lts, lambda ti: ti not in banned, states)
    assert len(got) == len(set(got)) and set(got) == want
    succ: list[list[int]] = [[] for _ in range(_N)]
    for a, b in allowed_edges:
        if a in scope and b in scope:
            succ[a].append(b)
    assert _acyclic(succ, len(scope)) == (not want)


def test_a_self_loop_is_a_cycle() -> None:
    assert sccs(_lts([(0, 1), (1, 1)]), None) == [frozenset({1})]
    assert sccs(_lts([(0, 1), (1, 2)]), None) == []
