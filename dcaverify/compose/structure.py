"""Where a root's term splits into independent operands, and the sub-model of each.

:func:`decompose` looks at the term of a root group — or, when the root runs one group
instance alone (and that one the next, …), at the term of the first group down that chain
that does not (:attr:`Decomposition.group`; the groups above it only frame its runs with
their ``start`` and ``done``/``fail``): when it is a ``,`` chain
``o1 , o2 , … , ok`` (k >= 2), or a ``#`` whose sides are such chains (``X # (o1 , …)``,
a side may be a single operand), whose operands are **independent** — no instance occurs in
two operands, no connection set owned by an instance of one operand has an endpoint in
another (and no connection crosses operands at all), no property of the root — it returns
a :class:`Decomposition`; otherwise ``None`` with the reason (:class:`NotDecomposable`).
Resources (``uses``) may be shared: they change no behaviour, only the resource-conflict
check, which composes them (:mod:`dcaverify.compose.engine`).

:func:`operand_model` is the model whose root has the same name and the same instance
paths but runs only one operand: its LTS's labels are the flat LTS's labels. Operands of
the same *shape* (the same term tree, corresponding instances of the same types, no
connection set of the root owned by them) have LTSs equal up to renaming, so each shape
is explored once (:attr:`Operand.shape`); :class:`Renaming` maps the representative's
instance paths and term positions to another operand's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from dcaverify.checks.term_walk import leaves, nodes
from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.operators import Op

__all__ = ["Decomposition", "NotDecomposable", "Operand", "Renaming", "decompose", "operand_model"]


@dataclass(frozen=True)
class NotDecomposable:
    """Why a root is left to the flat engine."""

    reason: str


@dataclass(frozen=True)
class Operand:
    """One operand of the root's ``,``: its term, the root's children it runs (paths), and a
    hashable shape (equal shapes: LTSs equal up to :class:`Renaming`)."""

    term: TermNode
    children: tuple[str, ...]
    shape: tuple[object, ...]


@dataclass(frozen=True)
class Decomposition:
    """A root whose term is a ``,`` of independent :attr:`operands`, left to right, or a
    ``#`` whose sides are ``,`` chains of them: then :attr:`split` operands form the left
    side and :attr:`dis` is the root's ``#`` node."""

    root: str
    operands: tuple[Operand, ...]
    split: int | None = None
    dis: Bin | None = None
    prefix: tuple[str, ...] = ()  # the root, then each group down to the one split (see `group`)

    @property
    def group(self) -> str:
        """The group whose term is split: the root, or the group instance that the root's
        term names alone (and so on down: ``main`` runs ``team``, ``team`` runs the fleet)."""
        return self.prefix[-1] if self.prefix else self.root

    @property
    def chain(self) -> tuple[str, ...]:
        """The groups started before the operands, outermost first (the root included)."""
        return self.prefix or (self.root,)

    def side(self, k: int) -> int:
        """0 for an operand of the left side (or of a plain ``,``), 1 for the right side."""
        return 0 if self.split is None or k < self.split else 1


@dataclass(frozen=True)
class Renaming:
    """Instance paths and term positions of a representative operand -> another operand's."""

    paths: Mapping[str, str]
    positions: Mapping[int, int]

    def path(self, p: str) -> str:
        return self.paths.get(p, p)

    def pos(self, p: int | None) -> int | None:
        return None if p is None else self.positions.get(p, p)


def _par_operands(term: TermNode) -> list[TermNode]:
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


def _shape(model: Model, root: str, term: TermNode, owned: frozenset[str]) -> tuple[object, ...]:
    """The operand's tree with instances replaced by their types (and, for an instance that
    owns a connection set of the root, its path: such operands are never shared)."""
    out: list[object] = []
    if any(isinstance(n, Bin) and n.op is Op.DIS for n in nodes(term)):
        # the text of a `#` in the root's term names its operand's instances: not shared
        out.append(tuple(leaf.child for leaf in leaves(term)))
    for n in nodes(term):
        if isinstance(n, Leaf):
            path = f"{root}.{n.child}"
            inst = model.instances[path]
            out.append(("leaf", inst.type_name, n.labels, path if path in owned else None))
        else:
            out.append(("bin", n.op.value))
    return tuple(out)


def _wrapped(model: Model, root: str) -> tuple[str, ...] | NotDecomposable:
    """The root, then each group that the one before runs alone (its term is one instance,
    no connection set activated, no property, no connection set of its own)."""
    chain = [root]
    while True:
        g = chain[-1]
        if any(p.group == g for p in model.properties):
            return NotDecomposable(f"`{g}` declares properties")
        term = model.term_of(g)
        if term is None:
            return NotDecomposable(f"`{g}` has no term")
        if not isinstance(term, Leaf):
            return tuple(chain)
        child = f"{g}.{term.child}"
        if term.labels or model.instances[child].kind is not Kind.GROUP:
            return tuple(chain)
        if any(cs.group == g for cs in model.connection_sets):
            return tuple(chain)
        chain.append(child)


def decompose(model: Model, root: str) -> Decomposition | NotDecomposable:
    """The independent operands of ``root``'s term, or of the term of the group it runs alone
    (see the module docstring)."""
    chain = _wrapped(model, root)
    if isinstance(chain, NotDecomposable):
        return chain
    group = chain[-1]
    term = model.term_of(group)
    assert term is not None
    split: int | None = None
    dis: Bin | None = None
    if isinstance(term, Bin) and term.op is Op.DIS:
        # `L # R`: the operands of both sides' `,` chains (a side may be one operand)
        left = _par_operands(term.left)
        parts = [*left, *_par_operands(term.right)]
        split, dis = len(left), term
    else:
        parts = _par_operands(term)
        if len(parts) < 2:
            return NotDecomposable(f"the term of `{group}` is neither a `,` of several operands nor a `#`")
    owner_of: dict[str, int] = {}
    for k, part in enumerate(parts):
        for leaf in leaves(part):
            path = f"{group}.{leaf.child}"
            if owner_of.setdefault(path, k) != k:
                return NotDecomposable(f"`{path}` occurs in two operands of `,`/`#`")

    def operand_of(path: str) -> int | None:
        # the group's child that ``path`` lies in (or is)
        for child, k in owner_of.items():
            if path == child or path.startswith(child + "."):
                return k
        return None

    owned: set[str] = set()
    for cs in model.connection_sets:
        if cs.group != group:
            continue
        owned.add(cs.owner)
        sides = {operand_of(cs.owner)}
        for c in cs.connections:
            sides.add(operand_of(c.src.instance))
            sides.add(operand_of(c.dst.instance))
        sides.discard(None)
        if len(sides) > 1:
            return NotDecomposable(f"the connection set `{cs.owner}[{cs.label}]` links operands of `,`/`#`")
    ops = tuple(
        Operand(
            part,
            tuple(sorted({f"{group}.{lf.child}" for lf in leaves(part)})),
            _shape(model, group, part, frozenset(owned)),
        )
        for part in parts
    )
    return Decomposition(root, ops, split, dis, chain)


def renaming(model: Model, root: str, rep: Operand, other: Operand) -> Renaming:
    """How ``rep``'s instance paths and positions read in ``other`` (equal shapes)."""
    paths: dict[str, str] = {}
    positions: dict[int, int] = {}
    for a, b in zip(nodes(rep.term), nodes(other.term), strict=True):
        positions[a.pos] = b.pos
        if isinstance(a, Leaf) and isinstance(b, Leaf):
            pa, pb = f"{root}.{a.child}", f"{root}.{b.child}"
            for d in model.descendants(pa):
                paths[d] = pb + d[len(pa) :]
    return Renaming(paths, positions)


def operand_model(model: Model, dec: Decomposition, operand: Operand) -> Model:
    """``model`` with ``dec.group`` running only ``operand`` (same root, same paths)."""
    root, group = dec.root, dec.group
    keep: set[str] = set(model.descendants(root)) - set(model.descendants(group))
    keep.add(group)
    for child in operand.children:
        keep.update(model.descendants(child))
    inst = model.instances[group]
    gt = model.group_type_of(group)
    local = {c[len(group) + 1 :] for c in operand.children}
    sub_type = replace(gt, term=operand.term, instances=tuple(i for i in gt.instances if i[0] in local))
    instances = {p: i for p, i in model.instances.items() if p in keep}
    instances[group] = replace(inst, children=tuple(c for c in inst.children if c in keep))
    group_types = dict(model.group_types)
    group_types[inst.type_name] = sub_type
    return replace(
        model,
        roots=(root,),
        instances=instances,
        group_types=group_types,
        connection_sets=tuple(cs for cs in model.connection_sets if cs.owner in keep),
        properties=tuple(p for p in model.properties if p.group in keep and p.group not in dec.chain),
        runs_forever=frozenset(g for g in model.runs_forever if g in keep),
    )
