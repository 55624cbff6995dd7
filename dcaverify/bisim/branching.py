"""Branching bisimulation and its divergence-preserving variant.

Branching bisimulation (van Glabbeek and Weijland, "Branching time and abstraction in
bisimulation semantics", JACM 43(3), 1996): a step ``s -a-> s'`` is matched by
``t -τ*-> t'' -a-> t'`` with ``t''`` related to ``s`` and ``t'`` to ``s'``, or, for
``a = τ``, by doing nothing when ``s'`` is related to ``t``. It abstracts from internal
steps but keeps the branching structure, so it preserves every property the verifier
checks except divergence. The divergence-preserving variant (van Glabbeek, Luttik and
Trčka, "Branching bisimilarity with explicit divergence", Fundamenta Informaticae 93,
2009) also requires that a state with an infinite τ-path inside its class is related only
to such states; it is the one that keeps non-termination.

Algorithm: τ-cycles are collapsed first (their states are branching bisimilar; a cycle
becomes a *divergent* state), after which inert τ-steps form a DAG and the signature of a
state — its non-inert ``(label, block)`` pairs plus those of its inert τ-successors, plus
a divergence mark — is computed in one pass in reverse topological order (Blom and Orzan,
"Distributed branching bisimulation reduction of state spaces", ENTCS 89(1), 2003).
"""

from __future__ import annotations

from collections.abc import Sequence

from dcaverify.bisim.generic import TAU, GenericLts
from dcaverify.bisim.refine import SigEntry, Signature


def tau_sccs(lts: GenericLts) -> tuple[list[int], int]:
    """Strongly connected components of the τ-graph (iterative Tarjan).

    Returns ``(component of each state, number of components)``; components are numbered
    in the order Tarjan completes them, so a component's τ-successors have smaller numbers.
    """
    n = lts.n_states
    tau_succ: list[list[int]] = [[t for a, t in row if a == TAU] for row in lts.out]
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    comp = [-1] * n
    stack: list[int] = []
    counter = 0
    n_comp = 0
    for root in range(n):
        if index[root] != -1:
            continue
        work: list[tuple[int, int]] = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack[v] = True
            succ = tau_succ[v]
            recursed = False
            while i < len(succ):
                w = succ[i]
                i += 1
                if index[w] == -1:
                    work.append((v, i))
                    work.append((w, 0))
                    recursed = True
                    break
                if on_stack[w]:
                    low[v] = min(low[v], index[w])
            if recursed:
                continue
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp[w] = n_comp
                    if w == v:
                        break
                n_comp += 1
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return comp, n_comp


class BranchingRefiner:
    """Signatures for (divergence-preserving) branching bisimulation.

    Its states are the τ-SCCs of the LTS (``state_map[s]`` is the component of ``s``).
    """

    def __init__(self, lts: GenericLts, divergence: bool = False) -> None:
        self.lts = lts
        self.divergence = divergence
        comp, n_comp = tau_sccs(lts)
        self.state_map = comp
        self._n = n_comp
        edges: set[tuple[int, str, int]] = set()
        divergent = [False] * n_comp
        for s, a, t in lts.transitions:
            cs, ct = comp[s], comp[t]
            if a == TAU and cs == ct:
                divergent[cs] = True  # a τ-cycle (or τ-self-loop) inside the component
                continue
            edges.add((cs, a, ct))
        self.divergent = divergent
        out: list[list[tuple[str, int]]] = [[] for _ in range(n_comp)]
        preds: list[list[int]] = [[] for _ in range(n_comp)]
        silent: list[list[int]] = [[] for _ in range(n_comp)]
        for cs, a, ct in sorted(edges):
            out[cs].append((a, ct))
            preds[ct].append(cs)
            if a == TAU:
                silent[ct].append(cs)
        self.out = out
        self.preds = preds
        self.silent_preds = silent

    @property
    def n(self) -> int:
        return self._n

    def signatures(self, block: Sequence[int]) -> list[Signature]:
        sigs: list[Signature] = [frozenset()] * self._n
        # Components are numbered so that τ-successors come first: one pass suffices.
        for c in range(self._n):
            sigs[c] = self.sig_of(c, block, sigs)
        return sigs

    def sig_of(self, c: int, block: Sequence[int], sigs: Sequence[Signature]) -> Signature:
        bc = block[c]
        own: set[SigEntry] = set()
        if self.divergence and self.divergent[c]:
            own.add((None, bc))
        for a, d in self.out[c]:
            bd = block[d]
            if a == TAU and bd == bc:
                own |= sigs[d]  # inert: c can do whatever d can, silently
            else:
                own.add((a, bd))
        return frozenset(own)

    def quotient_transitions(self, block: Sequence[int]) -> set[tuple[int, str, int]]:
        trans: set[tuple[int, str, int]] = set()
        for c in range(self._n):
            bc = block[c]
            if self.divergence and self.divergent[c]:
                trans.add((bc, TAU, bc))
            for a, d in self.out[c]:
                bd = block[d]
                if not (a == TAU and bd == bc):
                    trans.add((bc, a, bd))
        return trans
