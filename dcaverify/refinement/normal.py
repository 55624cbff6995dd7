"""Normalisation of an LTS: the subset construction over τ-closures, as FDR normalises a
specification before checking a refinement against it.

A *node* of the normal form is the set of states a trace can lead to, closed under
internal steps. From a node, each visible label leads to exactly one node (possibly the
empty set: the trace is impossible), so the normal form is deterministic and a trace
has one node. Each node also records what the failures models need:

* its *acceptances*: the visible labels offered by each of its stable states (a state
  with no internal step); a stable state offering ``A`` can refuse every set disjoint
  from ``A`` (Roscoe, *The Theory and Practice of Concurrency*, 1997, §8.3: the
  normal form of the stable-failures and failures-divergences models);
* whether it is *divergent*: one of its states can do internal steps for ever.

``internal=None`` treats ``tau`` as an ordinary label (strong traces): no closure, no
divergence, every state stable. Nodes are built lazily, on demand, and cached.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from dcaverify.bisim.branching import tau_sccs
from dcaverify.bisim.generic import TAU, GenericLts

__all__ = ["Node", "Normaliser", "divergent_states"]

Node = frozenset[int]


def divergent_states(lts: GenericLts) -> tuple[bool, ...]:
    """For each state, whether an infinite path of ``tau`` steps starts there."""
    comp, n_comp = tau_sccs(lts)
    own = [False] * n_comp
    succ: list[set[int]] = [set() for _ in range(n_comp)]
    for s, a, t in lts.transitions:
        if a != TAU:
            continue
        if comp[s] == comp[t]:
            own[comp[s]] = True  # a τ-cycle or τ-self-loop inside the component
        else:
            succ[comp[s]].add(comp[t])
    # Tarjan numbers a component after its τ-successors: one pass in increasing order.
    div = [False] * n_comp
    for c in range(n_comp):
        div[c] = own[c] or any(div[d] for d in succ[c])
    return tuple(div[comp[s]] for s in range(lts.n_states))


@dataclass(frozen=True)
class _Info:
    acceptances: frozenset[frozenset[str]]
    divergent: bool


class Normaliser:
    """The normal form of ``lts``, node by node (see the module docstring)."""

    def __init__(self, lts: GenericLts, internal: str | None = TAU) -> None:
        self.lts = lts
        self.internal = internal
        self._div = divergent_states(lts) if internal is not None else (False,) * lts.n_states
        self._closure: dict[Node, Node] = {}
        self._step: dict[tuple[Node, str], Node] = {}
        self._info: dict[Node, _Info] = {}

    # ------------------------------------------------------------ states
    def is_internal(self, label: str) -> bool:
        return label == self.internal

    def stable(self, s: int) -> bool:
        return not any(self.is_internal(a) for a, _t in self.lts.out[s])

    def offers(self, s: int) -> frozenset[str]:
        """The visible labels state ``s`` can do now."""
        return frozenset(a for a, _t in self.lts.out[s] if not self.is_internal(a))

    def diverges(self, s: int) -> bool:
        return self._div[s]

    # ------------------------------------------------------------ nodes
    def close(self, states: Iterable[int]) -> Node:
        seed = frozenset(states)
        got = self._closure.get(seed)
        if got is not None:
            return got
        seen = set(seed)
        stack = list(seed)
        while stack:
            s = stack.pop()
            for a, t in self.lts.out[s]:
                if self.is_internal(a) and t not in seen:
                    seen.add(t)
                    stack.append(t)
        got = frozenset(seen)
        self._closure[seed] = got
        return got

    def start(self) -> Node:
        return self.close((self.lts.initial,))

    def after(self, node: Node, label: str) -> Node:
        """The node reached from ``node`` by the visible ``label`` (empty: impossible)."""
        key = (node, label)
        got = self._step.get(key)
        if got is None:
            got = self.close(t for s in node for a, t in self.lts.out[s] if a == label)
            self._step[key] = got
        return got

    def walk(self, trace: Iterable[str]) -> Node:
        node = self.start()
        for a in trace:
            node = self.after(node, a)
        return node

    def initials(self, node: Node) -> frozenset[str]:
        return frozenset(a for s in node for a, _t in self.lts.out[s] if not self.is_internal(a))

    def _node_info(self, node: Node) -> _Info:
        got = self._info.get(node)
        if got is None:
            offers = {self.offers(s) for s in node if self.stable(s)}
            # Only the minimal acceptances matter: a bigger offer refuses less.
            minimal = frozenset(a for a in offers if not any(b < a for b in offers))
            got = _Info(minimal, any(self._div[s] for s in node))
            self._info[node] = got
        return got

    def acceptances(self, node: Node) -> frozenset[frozenset[str]]:
        """The minimal offers of the node's stable states."""
        return self._node_info(node).acceptances

    def divergent(self, node: Node) -> bool:
        return self._node_info(node).divergent

    def can_refuse(self, node: Node, refusal: frozenset[str]) -> bool:
        """Whether a stable state of the node refuses every label of ``refusal``."""
        return any(not (acc & refusal) for acc in self.acceptances(node))

    def normal_form(self, max_nodes: int = 100_000) -> tuple[GenericLts, list[Node]]:
        """The reachable normal form as a deterministic LTS (node 0 the start) and its nodes;
        ``ValueError`` beyond ``max_nodes`` nodes (the subset construction can blow up)."""
        nodes = [self.start()]
        index = {nodes[0]: 0}
        trans: list[tuple[int, str, int]] = []
        i = 0
        while i < len(nodes):
            node = nodes[i]
            for a in sorted(self.initials(node)):
                nxt = self.after(node, a)
                if nxt not in index:
                    if len(nodes) >= max_nodes:
                        raise ValueError(f"the normal form has more than {max_nodes} nodes")
                    index[nxt] = len(nodes)
                    nodes.append(nxt)
                trans.append((i, a, index[nxt]))
            i += 1
        return GenericLts(0, len(nodes), tuple(trans)), nodes
