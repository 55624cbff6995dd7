"""Which operands of a group's term interact, and so must be explored together.

:func:`interacting_clusters` splits the operands of ``group``'s term — the ``,`` chain, or
both sides' ``,`` chains of a ``#`` (left side first), the same operands
:func:`dcaverify.compose.structure.decompose` looks at — into the smallest groups closed
under *interaction*: two operands interact when an instance occurs in both (a shared
instance), or when one connection set of ``group`` has its owner or an endpoint in each
(data flows between them). Operands of different clusters are independent: the
compositional engine decides their checks without their product; the operands of one
cluster must be explored together (reduced by stubborn sets, :mod:`dcaverify.compose`'s
``por*`` modules). A term that is not a ``,`` nor a ``#`` is one operand, one cluster.

Shared resources (``uses``) are no interaction: they change no behaviour.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from dcaverify.checks.term_walk import leaves, nodes
from semantics.model import Bin, ConnectionSet, Model, TermNode
from semantics.operators import Op

__all__ = [
    "Cluster",
    "clusters_of",
    "interacting_clusters",
    "joined",
    "par_operands",
    "term_operands",
    "touched_parts",
]


@dataclass(frozen=True)
class Cluster:
    """Operands of one group's term that must be explored together.

    ``operands`` are indices into :func:`term_operands` (left to right), ``terms`` their
    terms, ``children`` the group's children they run (paths, sorted), ``reasons`` why they
    interact (empty for a cluster of one operand)."""

    operands: tuple[int, ...]
    terms: tuple[TermNode, ...]
    children: tuple[str, ...]
    reasons: tuple[str, ...]


def par_operands(term: TermNode) -> list[TermNode]:
    """The operands of a ``,`` chain, left to right (a term that is no ``,``: itself)."""
    out: list[TermNode] = []
    stack = [term]
    while stack:
        n = stack.pop()
        if isinstance(n, Bin) and n.op is Op.PAR:
            stack.append(n.right)
            stack.append(n.left)
        else:
            out.append(n)
    return out


def term_operands(term: TermNode) -> tuple[list[TermNode], int | None]:
    """The operands of ``term`` and, for a ``#``, how many form its left side."""
    if isinstance(term, Bin) and term.op is Op.DIS:
        left = par_operands(term.left)
        return [*left, *par_operands(term.right)], len(left)
    return par_operands(term), None


def touched_parts(cs: ConnectionSet, owner_of: Mapping[str, int]) -> set[int]:
    """The parts that connection set ``cs`` touches (its owner, its endpoints): ``owner_of``
    maps each of a group's children (paths) to its part; an instance lies in the part of the
    child it is, or lies below."""

    def part_of(path: str) -> int | None:
        for child, k in owner_of.items():
            if path == child or path.startswith(child + "."):
                return k
        return None

    ends = [cs.owner, *(c.src.instance for c in cs.connections), *(c.dst.instance for c in cs.connections)]
    return {k for k in map(part_of, ends) if k is not None}


def interacting_clusters(model: Model, group: str) -> tuple[Cluster, ...]:
    """The interacting clusters of ``group``'s operands, ordered by their first operand
    (see the module docstring); ``()`` for a group without a term."""
    term = model.term_of(group)
    if term is None:
        return ()
    return clusters_of(model, group, term_operands(term)[0])


def clusters_of(model: Model, group: str, parts: Sequence[TermNode]) -> tuple[Cluster, ...]:
    """The interacting clusters of ``parts``, operands of (a part of) ``group``'s term."""
    parent = list(range(len(parts)))
    reasons: dict[int, list[str]] = {}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(i: int, j: int, why: str) -> None:
        a, b = find(i), find(j)
        if a != b:
            parent[max(a, b)] = min(a, b)
        reasons.setdefault(i, []).append(why)

    owner_of: dict[str, int] = {}
    for k, part in enumerate(parts):
        for leaf in leaves(part):
            path = f"{group}.{leaf.child}"
            first = owner_of.setdefault(path, k)
            if first != k:
                union(first, k, f"`{path}` occurs in operands {first + 1} and {k + 1}")

    for cs in model.connection_sets:
        if cs.group != group:
            continue
        ks = sorted(touched_parts(cs, owner_of))
        for k in ks[1:]:
            union(
                ks[0],
                k,
                f"the connection set `{cs.owner}[{cs.label}]` links operands {ks[0] + 1} and {k + 1}",
            )
    groups: dict[int, list[int]] = {}
    for k in range(len(parts)):
        groups.setdefault(find(k), []).append(k)
    out: list[Cluster] = []
    for members in sorted(groups.values()):
        children = sorted({f"{group}.{lf.child}" for k in members for lf in leaves(parts[k])})
        why = tuple(w for k in members for w in reasons.get(k, ()))
        out.append(Cluster(tuple(members), tuple(parts[k] for k in members), tuple(children), why))
    return tuple(out)


def joined(term: TermNode, members: Sequence[TermNode]) -> TermNode | None:
    """The ``,`` of ``members`` — operands of ``term``'s ``,`` chain, next to each other, in
    order — as a node of ``term`` where one has exactly them, else built from the chain's own
    ``,`` nodes (each member after the first joined at its parent's position, so positions
    stay those of the spec); ``None`` where those positions would repeat."""
    for n in nodes(term):
        if isinstance(n, Bin) and n.op is Op.PAR:
            ops = par_operands(n)
            if len(ops) == len(members) and all(a is b for a, b in zip(ops, members, strict=True)):
                return n
    parent: dict[int, Bin] = {}
    for n in nodes(term):
        if isinstance(n, Bin):
            parent[id(n.left)] = n
            parent[id(n.right)] = n
    acc = members[0]
    used: set[int] = set()
    for m in members[1:]:
        up = parent.get(id(m))
        if up is None or up.pos in used:
            return None
        used.add(up.pos)
        acc = Bin(up.pos, Op.PAR, acc, m)
    return acc

