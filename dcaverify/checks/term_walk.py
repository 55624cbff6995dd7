"""Walking an elaborated term (:data:`semantics.model.TermNode`): its nodes, its leaves, its
recurrences. Iterative (an explicit stack), so a term of any depth is fine; the order is
the pre-order of the tree, left before right."""

from __future__ import annotations

from semantics.model import Bin, Leaf, TermNode
from semantics.syntax import Op

__all__ = ["leaves", "nodes", "recurrences"]


def nodes(node: TermNode) -> list[TermNode]:
    """Every node of a term, pre-order."""
    out: list[TermNode] = []
    stack: list[TermNode] = [node]
    while stack:
        n = stack.pop()
        out.append(n)
        if isinstance(n, Bin):
            stack.append(n.right)
            stack.append(n.left)
    return out


def leaves(node: TermNode) -> list[Leaf]:
    """The leaves of a term, left to right."""
    return [n for n in nodes(node) if isinstance(n, Leaf)]


def recurrences(node: TermNode | None) -> list[Bin]:
    """The ``:;`` nodes of a term (none for ``None``, a group without a term), pre-order."""
    return [] if node is None else [n for n in nodes(node) if isinstance(n, Bin) and n.op is Op.REC]
