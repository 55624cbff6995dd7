"""The static structure of the Promela export: every region laid out once.

Node 0 is the root instance; every group instance that a term reachable from the root
can start gets a region, its type's term laid out in pre-order. Chains of a
reassociable operator (:data:`semantics.operators.OPERATORS`) are laid out as balanced
trees, as :mod:`semantics.terms` lays them out, so that both encode a configuration
alike. See :mod:`dcaverify.promela` for the whole translation.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import assert_never

from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.operators import Op

__all__ = ["IDLE", "KO", "OK", "RUN", "STATUS", "Layout", "Node", "PromelaError"]

IDLE, RUN, OK, KO = 0, 1, 2, 3
#: The Promela spelling of each status.
STATUS = {OK: "OK", KO: "KO", RUN: "RUN", IDLE: "0"}


class PromelaError(ValueError):
    """The model cannot be translated (an unknown root)."""


# ------------------------------------------------------------ static structure
@dataclass(eq=False)
class Node:
    """A node of a region (or node 0, the root instance)."""

    id: int
    kind: str  # "ctrl" (controller leaf), "group" (group leaf; node 0 is the root), "bin"
    region: str  # the group instance whose term this node belongs to ("" for node 0)
    op: Op | None = None
    pos: int | None = None
    instance: str = ""  # leaves: the instance bound to the leaf
    labels: tuple[str, ...] = ()
    children: list[Node] = field(default_factory=list)  # bin: [P, Q]
    parent: Node | None = None  # None at node 0 and at a region's term root

    @property
    def s(self) -> str:
        return f"s{self.id}"

    @property
    def d(self) -> str:
        return f"d{self.id}"

    def subtree(self) -> Iterator[Node]:
        """This node and its descendants in the same region, pre-order."""
        yield self
        for c in self.children:
            yield from c.subtree()


class Layout:
    """Regions of every group instance that some term reachable from ``root`` can start."""

    def __init__(self, model: Model, root: str) -> None:
        self.model = model
        self.nodes: list[Node] = []
        self.root = self._new("group", "", instance=root)
        self.term_root: dict[str, Node | None] = {}
        self.inst_leaves: dict[str, list[Node]] = {root: [self.root]}
        todo = [root]
        while todo:
            nxt: list[str] = []
            for g in todo:
                term = model.term_of(g)
                start = len(self.nodes)
                self.term_root[g] = None if term is None else self._lay(term, g)
                for n in self.nodes[start:]:
                    if n.kind == "group" and n.instance not in self.term_root and n.instance not in nxt:
                        nxt.append(n.instance)
            todo = nxt
        self.instant: dict[int, bool] = {}
        self.divergent: list[str] = []
        for g in reversed(list(self.term_root)):  # children's regions were laid out after parents'
            r = self.term_root[g]
            if r is not None:
                self._instant(r)

    def _new(
        self,
        kind: str,
        region: str,
        *,
        instance: str = "",
        op: Op | None = None,
        pos: int | None = None,
        labels: tuple[str, ...] = (),
    ) -> Node:
        n = Node(len(self.nodes), kind, region, op=op, pos=pos, instance=instance, labels=labels)
        self.nodes.append(n)
        return n

    def _lay(self, t: TermNode, g: str) -> Node:
        if isinstance(t, Leaf):
            path = f"{g}.{t.child}"
            kind = "group" if self.model.instance(path).kind is Kind.GROUP else "ctrl"
            n = self._new(kind, g, instance=path, pos=t.pos, labels=tuple(t.labels))
            self.inst_leaves.setdefault(path, []).append(n)
            return n
        assert isinstance(t, Bin)
        if t.op.reassociable:
            return self._lay_chain(t, g)
        return self._bin(t.op, t.pos, t.left, t.right, g)

    def _bin(self, op: Op, pos: int, left: TermNode | list[TermNode], right: TermNode | list[TermNode],
             g: str) -> Node:
        n = self._new("bin", g, op=op, pos=pos)
        for side in (left, right):
            c = self._lay(side, g) if not isinstance(side, list) else self._balanced(op, pos, side, g)
            c.parent = n
            n.children.append(c)
        return n

    def _lay_chain(self, t: Bin, g: str) -> Node:
        """A maximal chain of one reassociable operator, laid out as a balanced tree."""
        operands: list[TermNode] = []
        stack: list[TermNode] = [t]
        while stack:
            x = stack.pop()
            if isinstance(x, Bin) and x.op is t.op:
                stack += [x.right, x.left]
            else:
                operands.append(x)
        return self._balanced(t.op, t.pos, operands, g)

    def _balanced(self, op: Op, pos: int, operands: list[TermNode], g: str) -> Node:
        if len(operands) == 1:
            return self._lay(operands[0], g)
        mid = len(operands) // 2
        return self._bin(op, pos, operands[:mid], operands[mid:], g)

    def _instant(self, n: Node) -> bool:
        """Does a fresh start of ``n`` end within its first reaction (empty groups only)?"""
        if n.kind == "ctrl":
            out = False
        elif n.kind == "group":
            r = self.term_root.get(n.instance)
            out = r is None or self.instant.get(r.id, False)
        else:
            assert n.op is not None
            p, q = (self._instant(c) for c in n.children)
            match n.op:
                case Op.PAR | Op.SEQ | Op.COND:
                    out = p and q
                case Op.DIS:
                    out = p or q
                case Op.REC:
                    out = False  # never ends ✓; restarts for ever when both sides are instant
                    if p and q:
                        self.divergent.append(
                            f"the `:;` at term position {n.pos} in {n.region} reacts for ever: both of "
                            "its sides end as soon as they start"
                        )
                case _:
                    assert_never(n.op)
        self.instant[n.id] = out
        return out
