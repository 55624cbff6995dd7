"""Static event-action terms, as generated supervisor modules write them.

A term is a frozen tree of :class:`Leaf` and :class:`Node`. Generated code builds it
as a literal; :func:`compile_term` turns it into a :class:`CompiledTerm`: flat tables
(operator, children, parent, index in parent) indexed by node number in pre-order.
A supervisor interprets the compiled term with an explicit, mutable
:class:`~dcagen.runtime.interp.TermState` per activation, so the cost of one event is
a walk from the leaf that ended up to the first ancestor that does not end: it grows
with the depth of the term, never with the size of its state space.

Associative chains are flattened into n-ary nodes (``a, b, c`` is one ``PAR`` node with
three children, whatever the parser's nesting), which keeps the depth small. The
flattening is exact: ``,``, ``;`` and ``:`` are associative with the same reaction
order in either nesting; ``#`` is flattened only along its **left** spine, because
``P # (Q # R)`` aborts in a different order than ``(P # Q) # R`` when ``Q`` wins
(``docs/language.md`` §4.2).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import assert_never


class Op(enum.Enum):
    """The composition operators (``docs/language.md`` §2).

    The runtime may not import the compiler, so it keeps this copy of
    :class:`semantics.operators.Op`: the same members with the same symbols
    (``tests/semantics/test_operator_table.py`` checks it, and that :func:`flatten`
    merges a nested operand exactly for the operators the compiler's table calls
    reassociable)."""

    PAR = ","  #: concurrent: ends when every child has; ✓ iff all ✓
    SEQ = ";"  #: sequential: each child after the previous one ended, however it ended
    COND = ":"  #: conditional: each child after the previous one ended ✓; ✗ stops the chain
    DIS = "#"  #: disabling: the first child to end wins, the others are aborted
    REC = ":;"  #: synchronous recurrent: ``P :; Q`` is ``P : (Q ; (P :; Q))`` (binary)


@dataclass(frozen=True)
class Leaf:
    """A child instance of the group (its local name) and the connection sets it activates."""

    child: str
    labels: tuple[str, ...] = ()
    pos: int = -1  #: the model's term position, for tracing back to the source (-1: unknown)


@dataclass(frozen=True)
class Node:
    """``children[0] op children[1] op …``; ``REC`` has exactly two children."""

    op: Op
    children: tuple[Term, ...]
    pos: int = -1

    def __post_init__(self) -> None:
        if self.op is Op.REC and len(self.children) != 2:
            raise ValueError(f"`:;` takes exactly two operands, got {len(self.children)}")
        if len(self.children) < 2:
            raise ValueError(f"`{self.op.value}` needs at least two operands, got {len(self.children)}")


Term = Leaf | Node

LEAF = -1  #: :attr:`CompiledTerm.ops` entry of a leaf


def flatten(term: Term) -> Term:
    """The same term with associative chains merged into n-ary nodes (see module docs).

    Iterative (post-order), so terms nested thousands deep do not hit the recursion limit."""
    done: dict[int, Term] = {}
    stack: list[tuple[Term, bool]] = [(term, False)]
    while stack:
        t, seen = stack.pop()
        if isinstance(t, Leaf):
            done[id(t)] = t
            continue
        if not seen:
            stack.append((t, True))
            stack.extend((c, False) for c in reversed(t.children))
            continue
        done[id(t)] = _merge(t, [done[id(c)] for c in t.children])
    return done[id(term)]


def _merge(term: Node, kids: list[Term]) -> Term:
    match term.op:
        case Op.PAR | Op.SEQ | Op.COND:  # associative, with the same reaction in any nesting
            merged: list[Term] = []
            for k in kids:
                if isinstance(k, Node) and k.op is term.op:
                    merged.extend(k.children)
                else:
                    merged.append(k)
            return Node(term.op, tuple(merged), term.pos)
        case Op.DIS:  # only the left spine: the nesting fixes the order of an abort's stops
            first = kids[0]
            if isinstance(first, Node) and first.op is Op.DIS:
                return Node(Op.DIS, (*first.children, *kids[1:]), term.pos)
            return Node(term.op, tuple(kids), term.pos)
        case Op.REC:  # binary
            return Node(term.op, tuple(kids), term.pos)
        case _:
            assert_never(term.op)


@dataclass(frozen=True)
class CompiledTerm:
    """Flat tables of a term, nodes numbered in pre-order (node 0 is the root).

    ``ops[i]`` is the operator of node ``i`` (``LEAF`` for a leaf); ``children[i]`` its
    children; ``parent[i]`` its parent (-1 for the root); ``index[i]`` its place among
    its parent's children; ``leaf_child[i]`` / ``leaf_labels[i]`` describe leaves
    (empty for inner nodes); ``leaves_of[name]`` lists the leaves naming a child.
    """

    ops: tuple[int | Op, ...]
    children: tuple[tuple[int, ...], ...]
    parent: tuple[int, ...]
    index: tuple[int, ...]
    leaf_child: tuple[str, ...]
    leaf_labels: tuple[tuple[str, ...], ...]
    pos: tuple[int, ...]
    depth: int

    @property
    def size(self) -> int:
        return len(self.ops)


def compile_term(term: Term) -> CompiledTerm:
    """Flatten ``term`` and number its nodes (iteratively: deep terms do not hit the recursion limit)."""
    root = flatten(term)
    ops: list[int | Op] = []
    children: list[list[int]] = []
    parent: list[int] = []
    index: list[int] = []
    leaf_child: list[str] = []
    leaf_labels: list[tuple[str, ...]] = []
    pos: list[int] = []
    depth = 0
    stack: list[tuple[Term, int, int, int]] = [(root, -1, 0, 1)]
    while stack:
        t, par, idx, d = stack.pop()
        me = len(ops)
        depth = max(depth, d)
        parent.append(par)
        index.append(idx)
        pos.append(t.pos)
        children.append([])
        if par >= 0:
            children[par].append(me)
        if isinstance(t, Leaf):
            ops.append(LEAF)
            leaf_child.append(t.child)
            leaf_labels.append(t.labels)
        else:
            ops.append(t.op)
            leaf_child.append("")
            leaf_labels.append(())
            for i in range(len(t.children) - 1, -1, -1):
                stack.append((t.children[i], me, i, d + 1))
    # The stack visits children left to right, so ``children[par]`` is in order already.
    return CompiledTerm(
        ops=tuple(ops),
        children=tuple(tuple(c) for c in children),
        parent=tuple(parent),
        index=tuple(index),
        leaf_child=tuple(leaf_child),
        leaf_labels=tuple(leaf_labels),
        pos=tuple(pos),
        depth=depth,
    )


def term_text(term: Term) -> str:
    """The term in DCA syntax, fully parenthesised (for comments and messages)."""
    if isinstance(term, Leaf):
        return term.child + (f"[{', '.join(term.labels)}]" if term.labels else "")
    inner = f" {term.op.value} ".join(
        term_text(c) if isinstance(c, Leaf) else f"({term_text(c)})" for c in term.children
    )
    return inner
