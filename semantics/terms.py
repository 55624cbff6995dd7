"""Configurations of the operational semantics (``docs/language.md`` §4.1), integer-coded.

A configuration is the term tree of every running group with the status of every
node, plus the root's status. It is stored as one ``bytes`` value, a *status vector*,
indexed by the **flat nodes** of a static :class:`Layout` computed once per model and
root:

* flat node ``0`` is a virtual leaf for the root instance (its status is the root's);
* every group instance that some term can start has a **region**: its type's term laid
  out in pre-order, so the subtree of a node ``n`` is the contiguous range
  ``n .. end[n]-1`` and resetting a subtree (a fresh copy of a term, §4.1) is one slice
  assignment.

Node statuses (:data:`IDLE`, :data:`RUNNING`, :data:`OK`, :data:`FAILED`): idle nodes have
not started; ``OK`` is ended ✓, ``FAILED`` ended ✗. A leaf's status is the status of
the instance *as bound to that leaf*: an instance is running exactly when some leaf
bound to it is running, so instance state is derived, never stored twice.

The vector is kept canonical so that equal behaviour gives equal bytes: a region is
all ``IDLE`` while its group is not running, and the descendants of an ended node are
reset to ``IDLE`` (an ended node's subtree is never consulted again).

Chains of a reassociable operator (``,``, ``;`` and ``:``, per
:data:`semantics.operators.OPERATORS`; ``a1, a2, …, a1000``) are laid out as balanced
trees: their nesting changes no reaction, and a balanced chain keeps every walk from a
leaf to the root logarithmic. ``#`` keeps its nesting (it fixes the order of an abort's
stops).

The phase of every operator is derived from its children's statuses (``P ; Q`` is in
``Q`` once ``P`` has ended), so no other state is needed. ``P :; Q`` restarts by
resetting its subtree.

Everything here is immutable; the mutable working copy used during one reaction lives
in :mod:`semantics.rules`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import assert_never

from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.operators import Op

#: Node statuses in a status vector.
IDLE = 0
RUNNING = 1
OK = 2
FAILED = 3

#: Node kinds. Leaves first; operator kinds follow :class:`semantics.operators.Op`.
K_CTRL = 0  #: a leaf naming a controller instance
K_GROUP = 1  #: a leaf naming a group instance (flat node 0, the root, is one)
K_PAR = 2
K_SEQ = 3
K_DIS = 4
K_COND = 5
K_REC = 6



def _kind_of(op: Op) -> int:
    """The kind code of an operator (exhaustive: mypy names an operator left out)."""
    match op:
        case Op.PAR:
            return K_PAR
        case Op.SEQ:
            return K_SEQ
        case Op.DIS:
            return K_DIS
        case Op.COND:
            return K_COND
        case Op.REC:
            return K_REC
        case _:
            assert_never(op)


#: The kind code of each operator.
OP_KIND: dict[Op, int] = {op: _kind_of(op) for op in Op}

STATUS_NAMES = ("idle", "running", "ok", "failed")


@dataclass(frozen=True)
class Feed:
    """One connection that can feed an input: it is live when one of ``activators`` (leaves
    bound to the set's owner that named the set's label) runs and one of ``sources`` (leaves
    bound to the source controller) runs."""

    activators: tuple[int, ...]
    sources: tuple[int, ...]
    port: str  # "path.Port" of the fed input

    def live(self, config: bytes) -> bool:
        """Whether this connection feeds its input in ``config`` (§4.4)."""
        return any(config[a] == RUNNING for a in self.activators) and any(
            config[s] == RUNNING for s in self.sources
        )


@dataclass(frozen=True)
class Layout:
    """Static tables for one model and root; per flat node unless said otherwise.

    ``instances`` lists every instance below the root (root included) in pre-order;
    ``inst`` maps a leaf to its instance index, ``inst_leaves`` an instance to the leaves
    bound to it (``(0,)`` for the root). ``up`` is the parent node (``-1`` at the root leaf
    and at a region's term root); ``owner`` names, for a region's term root, the group
    instance whose region it is (``-1`` elsewhere). ``term_root`` gives, per group
    instance, its region's first node (``-1`` if its term is empty or it has no region).
    """

    root: str
    size: int
    kind: tuple[int, ...]
    left: tuple[int, ...]
    right: tuple[int, ...]
    end: tuple[int, ...]
    up: tuple[int, ...]
    owner: tuple[int, ...]
    inst: tuple[int, ...]
    pos: tuple[int | None, ...]
    group_of: tuple[int, ...]  # group instance whose term the node belongs to (-1 for node 0)
    leaf_labels: tuple[tuple[str, ...], ...]
    leaves: tuple[int, ...]  # every leaf node, in flat order
    instances: tuple[str, ...]
    inst_is_group: tuple[bool, ...]
    inst_leaves: tuple[tuple[int, ...], ...]
    term_root: tuple[int, ...]
    region_end: tuple[int, ...]  # per group instance: end of its region (== term_root if none)
    controllers: tuple[int, ...]  # controller instance indices, pre-order
    can_done: tuple[bool, ...]  # per instance: a controller whose type may terminate
    may_fail: tuple[bool, ...]  # per instance
    needs: tuple[tuple[str, ...], ...]  # per instance: needed input ports as "path.Port"
    feeds: tuple[Feed, ...]
    depth: int = 1  # the deepest nesting of nodes, across regions (bounds the recursion)

    def running(self, config: bytes) -> list[int]:
        """Indices of the running instances, in pre-order."""
        seen = {self.inst[m] for m in self.leaves if config[m] == RUNNING}
        return sorted(seen)

    def fed(self, config: bytes) -> frozenset[str]:
        """The input ports fed in ``config`` (§4.4)."""
        out: set[str] = set()
        for f in self.feeds:
            if f.port not in out and f.live(config):
                out.add(f.port)
        return frozenset(out)

    def describe(self, config: bytes) -> str:
        """A readable dump of a configuration (for debugging and test messages)."""
        parts = [f"{self.instances[0]}={STATUS_NAMES[config[0]]}"]
        for n in range(1, self.size):
            if config[n] != IDLE:
                parts.append(f"n{n}[{self.kind[n]}]={STATUS_NAMES[config[n]]}")
        return " ".join(parts)


def _balanced(node: Bin, synthetic: dict[int, Bin]) -> Bin:
    """``node``'s maximal chain of same-operator operands, in order, as a balanced tree whose
    inner nodes carry ``node``'s position (recorded in ``synthetic`` by id, which also keeps
    them alive while the layout is built)."""
    operands: list[TermNode] = []
    stack: list[TermNode] = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, Bin) and x.op is node.op:
            stack.append(x.right)
            stack.append(x.left)
        else:
            operands.append(x)

    def build(lo: int, hi: int) -> TermNode:
        if hi - lo == 1:
            return operands[lo]
        mid = (lo + hi) // 2
        b = Bin(node.pos, node.op, build(lo, mid), build(mid, hi))
        synthetic[id(b)] = b
        return b

    top = build(0, len(operands))
    assert isinstance(top, Bin)
    return top


def build_layout(model: Model, root: str) -> Layout:
    """Lay out the regions of every group instance reachable from ``root`` through terms."""
    if root not in model.instances:
        known = ", ".join(model.roots) or "none"
        raise ValueError(f"no instance {root!r} to explore (roots of this model: {known})")
    if model.instances[root].kind is not Kind.GROUP:
        raise ValueError(f"{root!r} is a controller, not a process group: only a group can be explored")

    instances = tuple(model.descendants(root))
    index = {p: i for i, p in enumerate(instances)}
    n_inst = len(instances)
    is_group = tuple(model.instances[p].kind is Kind.GROUP for p in instances)

    kind: list[int] = [K_GROUP]
    left: list[int] = [-1]
    right: list[int] = [-1]
    end: list[int] = [1]
    up: list[int] = [-1]
    owner: list[int] = [-1]
    inst: list[int] = [0]
    pos: list[int | None] = [None]
    group_of: list[int] = [-1]
    labels: list[tuple[str, ...]] = [()]
    inst_leaves: list[list[int]] = [[] for _ in range(n_inst)]
    inst_leaves[0].append(0)
    term_root = [-1] * n_inst
    region_end = [-1] * n_inst

    synthetic: dict[int, Bin] = {}

    def lay(term: TermNode, g: int, gpath: str) -> int:
        """Append ``term`` in pre-order (iteratively: terms may be thousands deep)."""
        first = len(kind)
        stack: list[tuple[TermNode, int, bool]] = [(term, -1, False)]
        while stack:
            node, parent, is_right = stack.pop()
            n = len(kind)
            kind.append(0)
            left.append(-1)
            right.append(-1)
            end.append(-1)
            up.append(parent)
            owner.append(-1)
            inst.append(-1)
            group_of.append(g)
            pos.append(node.pos)
            if parent >= 0:
                if is_right:
                    right[parent] = n
                else:
                    left[parent] = n
            if isinstance(node, Leaf):
                child = index[f"{gpath}.{node.child}"]
                kind[n] = K_GROUP if is_group[child] else K_CTRL
                inst[n] = child
                labels.append(tuple(node.labels))
                inst_leaves[child].append(n)
            else:
                assert isinstance(node, Bin)
                # A chain of an operator whose nesting changes no reaction (the table's
                # `reassociable`) is laid out balanced: ``a1, ..., a1000`` is then 10
                # deep, not 1,000, and a reaction walks O(log n) nodes.
                if node.op.reassociable and id(node) not in synthetic:
                    node = _balanced(node, synthetic)
                kind[n] = OP_KIND[node.op]
                labels.append(())
                stack.append((node.right, n, True))
                stack.append((node.left, n, False))
        # A subtree ends where its right child's subtree ends.
        for n in range(len(kind) - 1, first - 1, -1):
            end[n] = n + 1 if right[n] < 0 else end[right[n]]
        return first

    # Regions in discovery order from the root (breadth-first over group leaves), so that
    # groups never started by any term get no region at all.
    todo = [0]
    laid = {0}
    while todo:
        nxt: list[int] = []
        for g in todo:
            gpath = instances[g]
            term = model.term_of(gpath)
            start = len(kind)
            if term is not None:
                r = lay(term, g, gpath)
                owner[r] = g
                term_root[g] = r
            region_end[g] = len(kind)
            for m in range(start, len(kind)):
                c = inst[m]
                if kind[m] == K_GROUP and c not in laid:
                    laid.add(c)
                    nxt.append(c)
        todo = nxt

    controllers = tuple(i for i in range(n_inst) if not is_group[i])
    can_done = [False] * n_inst
    may_fail = [False] * n_inst
    needs: list[tuple[str, ...]] = [()] * n_inst
    for i in controllers:
        ct = model.controller_type_of(instances[i])
        can_done[i] = ct.can_terminate
        may_fail[i] = ct.may_fail
        needs[i] = tuple(f"{instances[i]}.{p}" for p in ct.needs)

    feeds: list[Feed] = []
    for cs in model.connection_sets:
        if cs.owner not in index:
            continue
        acts = tuple(m for m in inst_leaves[index[cs.owner]] if cs.label in labels[m])
        if not acts:
            continue
        for conn in cs.connections:
            if conn.src.instance not in index or conn.dst.instance not in index:
                continue
            srcs = tuple(inst_leaves[index[conn.src.instance]])
            if srcs:
                feeds.append(Feed(acts, srcs, str(conn.dst)))

    depth = [1] * len(kind)
    for n in range(1, len(kind)):
        p = up[n]
        if p >= 0:
            depth[n] = depth[p] + 1
        elif owner[n] >= 0:
            depth[n] = 1 + max((depth[m] for m in inst_leaves[owner[n]]), default=0)
    return Layout(
        depth=max(depth),
        root=root,
        size=len(kind),
        kind=tuple(kind),
        left=tuple(left),
        right=tuple(right),
        end=tuple(end),
        up=tuple(up),
        owner=tuple(owner),
        inst=tuple(inst),
        pos=tuple(pos),
        group_of=tuple(group_of),
        leaf_labels=tuple(labels),
        leaves=tuple(m for m in range(len(kind)) if kind[m] <= K_GROUP),
        instances=instances,
        inst_is_group=is_group,
        inst_leaves=tuple(tuple(x) for x in inst_leaves),
        term_root=tuple(term_root),
        region_end=tuple(region_end),
        controllers=controllers,
        can_done=tuple(can_done),
        may_fail=tuple(may_fail),
        needs=tuple(needs),
        feeds=tuple(feeds),
    )
