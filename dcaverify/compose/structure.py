"""Where a root's term splits into independent operands, and the sub-model of each.

:func:`decompose` looks at the term of a root group — or, when the root runs one group
instance alone (and that one the next, …), at the term of the first group down that chain
that does not (:attr:`Decomposition.group`; the groups above it only frame its runs with
their ``start`` and ``done``/``fail``): when it is a ``,`` chain
``o1 , o2 , … , ok`` (k >= 2), or a ``#`` whose sides are such chains (``X # (o1 , …)``,
a side may be a single operand), whose operands are **independent** — no instance occurs in
two operands, no connection set owned by an instance of one operand has an endpoint in
another (and no connection crosses operands at all) — it returns
a :class:`Decomposition`; otherwise ``None`` with the reason (:class:`NotDecomposable`).
Resources (``uses``) may be shared: they change no behaviour, only the resource-conflict
check, which composes them (:mod:`dcaverify.compose.engine`).

:func:`operand_model` is the model whose root has the same name and the same instance
paths but runs only one operand: its LTS's labels are the flat LTS's labels. Operands of
the same *shape* (the same term tree, corresponding instances of the same types, no
connection set of the root owned by them) have LTSs equal up to renaming, so each shape
is explored once (:attr:`Operand.shape`); :class:`Renaming` maps the representative's
instance paths and term positions to another operand's. Resources change no behaviour:
controller types that differ only in their name and the resources they use (``Place1``
using ``arm1``, ``Place2`` using ``arm2``) are one type for the shape, which keeps only
which controllers of the operand share a resource (its resources numbered in order of
first use), and :class:`Renaming` maps the resources too.

**Nesting.** An operand that is a group instance (no connection set activated) whose own
term is again a ``,`` of independent parts — recursively, through groups that run one
group alone — is replaced by those parts (:func:`dcaverify.compose.nest.expand`): the
operands are then the *leaves* of that tree, each with the groups between the split group
and it (:attr:`Operand.nest`). A leaf's sub-model runs the nest groups, each running only
the next, so its labels are still the flat labels; leaves of the same shape in nest groups
alike (the same ``runs forever``; a fleet of robots with N branches each) share one
exploration.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from dcaverify.checks.term_walk import leaves, nodes
from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.operators import Op

from .clusters import clusters_of, joined, term_operands, touched_parts
from .nest import expand

__all__ = ["Decomposition", "NotDecomposable", "Operand", "Renaming", "decompose", "operand_model"]


@dataclass(frozen=True)
class NotDecomposable:
    """Why a root is left to the flat engine."""

    reason: str
    too_large: bool = False  # an operand alone exceeds the state limit


@dataclass(frozen=True)
class Operand:
    """One operand of the root's ``,``: its term, the root's children it runs (paths), and a
    hashable shape (equal shapes: LTSs equal up to :class:`Renaming`)."""

    term: TermNode
    children: tuple[str, ...]
    shape: tuple[object, ...]
    nest: tuple[str, ...] = ()  # the groups between the split group and ``term`` (outermost first)
    frame: tuple[Leaf, ...] = ()  # the leaf naming each of them in its parent's term
    #: per nest group, the side of its ``#`` the operand lies in (``-1``: a ``,`` group)
    sides: tuple[int, ...] = ()
    #: for a cluster of operands that interact, explored as one (their ``,``): the term
    #: positions of each of them, in the order of the term (its first chain is theirs, one by
    #: one; each step of it lies at a position of one of them)
    members: tuple[frozenset[int], ...] = ()

    def parent(self, group: str) -> str:
        """The group whose term holds :attr:`term` (``group``: the split group)."""
        return self.nest[-1] if self.nest else group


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
    #: for a split group whose term is ``P1 ; P2 ; … ; Pm`` (or ``P1 : P2 : … : Pm``): each
    #: phase's decomposition, a ``,`` chain or a ``#`` of them (then :attr:`operands` is
    #: empty; :mod:`dcaverify.compose.seq`)
    phases: tuple[Decomposition, ...] = ()
    #: the phases are joined by ``:``: a part that ends ✗ ends the root ✗, only ✓ goes on
    cond: bool = False
    #: the two phases are ``P :; Q`` (then :attr:`cond` too): Q's end starts P again, fresh
    loop: bool = False
    #: the flat first chain's order: per operand of the term, left to right, the operand
    #: (index) that runs it and which of its :attr:`Operand.members` it is (``()``: the
    #: operands' own order)
    slots: tuple[tuple[int, int], ...] = ()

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
    """Instance paths, term positions and resources of a representative operand -> another
    operand's."""

    paths: Mapping[str, str]
    positions: Mapping[int, int]
    resources: Mapping[str, str] = field(default_factory=dict)

    def path(self, p: str) -> str:
        return self.paths.get(p, p)

    def resource(self, r: str) -> str:
        return self.resources.get(r, r)

    def pos(self, p: int | None) -> int | None:
        return None if p is None else self.positions.get(p, p)


def _resources(model: Model, root: str, term: TermNode) -> tuple[str, ...]:
    """The resources the operand's controllers use, in order of first use (leaves in term
    order, each with its descendants in instance order)."""
    out: dict[str, None] = {}
    for lf in leaves(term):
        for d in model.descendants(f"{root}.{lf.child}"):
            if model.instances[d].kind is Kind.CONTROLLER:
                for r in model.controller_type_of(d).uses:
                    out.setdefault(r)
    return tuple(out)


def _type_key(model: Model, path: str, number: Mapping[str, int]) -> object:
    """What of an instance's type decides its behaviour: a controller type without its name
    and with its resources numbered (``number``); a group type by its name."""
    inst = model.instances[path]
    if inst.kind is not Kind.CONTROLLER:
        return inst.type_name
    ct = model.controller_type_of(path)
    return (replace(ct, name="", uses=()), tuple(number[r] for r in ct.uses))


def _shape(model: Model, root: str, term: TermNode, owned: frozenset[str]) -> tuple[object, ...]:
    """The operand's tree with instances replaced by their types (:func:`_type_key`; and,
    for an instance that owns a connection set of the root, its path: such operands are
    never shared), and which resources the controllers inside its group instances use."""
    number = {r: i for i, r in enumerate(_resources(model, root, term))}
    out: list[object] = []
    if any(isinstance(n, Bin) and n.op is Op.DIS for n in nodes(term)):
        # the text of a `#` in the root's term names its operand's instances: not shared
        out.append(tuple(leaf.child for leaf in leaves(term)))
    for n in nodes(term):
        if isinstance(n, Leaf):
            path = f"{root}.{n.child}"
            inside = tuple(
                tuple(number[r] for r in model.controller_type_of(d).uses)
                for d in model.descendants(path)
                if d != path and model.instances[d].kind is Kind.CONTROLLER
            )
            out.append(
                ("leaf", _type_key(model, path, number), inside, n.labels, path if path in owned else None)
            )
        else:
            out.append(("bin", n.op.value))
    return tuple(out)


def _wrapped(model: Model, root: str) -> tuple[str, ...] | NotDecomposable:
    """The root, then each group that the one before runs alone (its term is one instance,
    no connection set activated, no connection set of its own)."""
    chain = [root]
    while True:
        g = chain[-1]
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


def decompose(model: Model, root: str, nested_dis: bool = False) -> Decomposition | NotDecomposable:
    """The independent operands of ``root``'s term, or of the term of the group it runs alone
    (see the module docstring); ``nested_dis``: nest groups whose term is a ``#`` are
    followed too."""
    chain = _wrapped(model, root)
    if isinstance(chain, NotDecomposable):
        return chain
    group = chain[-1]
    term = model.term_of(group)
    assert term is not None
    steps, joint = _seq_operands(term, Op.SEQ), ";"
    if len(steps) < 2:
        steps, joint = _seq_operands(term, Op.COND), ":"
    if len(steps) < 2 and isinstance(term, Bin) and term.op is Op.REC:
        # `P :; Q` = `P : (Q ; (P :; Q))`: P's ✓ end goes on into Q, Q's end starts P again
        steps, joint = [term.left, term.right], ":;"
    if len(steps) < 2:
        return split_term(model, root, chain, term, nested_dis=nested_dis)
    # `P1 ; … ; Pm` (or `P1 : … : Pm`): each phase on its own (its instances its own: they
    # never run together)
    seen: dict[str, int] = {}
    phases: list[Decomposition] = []
    for i, step in enumerate(steps):
        for leaf in leaves(step):
            if seen.setdefault(leaf.child, i) != i:
                return NotDecomposable(f"`{group}.{leaf.child}` occurs in two parts of `{joint}`")
        got = split_term(model, root, chain, step, single=True, nested_dis=nested_dis)
        if isinstance(got, NotDecomposable):
            return NotDecomposable(f"part {i + 1} of `{joint}`: {got.reason}")
        phases.append(got)  # a `,` chain, or a `#` of them (a watchdog around a phase)
    return Decomposition(root, (), None, None, chain, tuple(phases), joint != ";", joint == ":;")


def _seq_operands(term: TermNode, op: Op) -> list[TermNode]:
    """The parts of a chain of ``op`` (``;`` is associative, ``:`` associates to the right)."""
    if isinstance(term, Bin) and term.op is op:
        return [*_seq_operands(term.left, op), *_seq_operands(term.right, op)]
    return [term]


def split_term(
    model: Model,
    root: str,
    chain: tuple[str, ...],
    term: TermNode,
    single: bool = False,
    nested_dis: bool = False,
) -> Decomposition | NotDecomposable:
    """The independent operands of ``term`` (the term of ``chain[-1]``, or a part of it);
    ``single``: a term that is one operand is one too; ``nested_dis``: nest groups whose
    term is a ``#`` are followed too (:func:`~dcaverify.compose.nest.expand`)."""
    group = chain[-1]
    # `L # R`: the operands of both sides' `,` chains (a side may be one operand)
    parts, split = term_operands(term)
    dis = term if split is not None and isinstance(term, Bin) else None
    if split is None and len(parts) < 2 and not single:
        return NotDecomposable(f"the term of `{group}` is neither a `,` of several operands nor a `#`")
    got = _merged(model, group, term, parts, split)
    if isinstance(got, NotDecomposable):
        return got
    parts, split, members, where = got
    if split is None and len(parts) < 2 and not single:
        return NotDecomposable(f"every operand of `{group}`'s term interacts with another: one cluster")
    owner_of: dict[str, int] = {}
    for k, part in enumerate(parts):
        for leaf in leaves(part):
            path = f"{group}.{leaf.child}"
            if owner_of.setdefault(path, k) != k:
                return NotDecomposable(f"`{path}` occurs in two operands of `,`/`#`")

    owned: set[str] = set()
    for cs in model.connection_sets:
        if cs.group != group:
            continue
        owned.add(cs.owner)
        if len(touched_parts(cs, owner_of)) > 1:
            return NotDecomposable(f"the connection set `{cs.owner}[{cs.label}]` links operands of `,`/`#`")
    ops: list[Operand] = []
    cut = split
    first_op: list[range] = []
    for k, part in enumerate(parts):
        if k == cut:
            split = len(ops)  # the left side's leaves
        start = len(ops)
        if len(members[k]) > 1:
            # a cluster: one operand, its members' children kept for its first chain
            runs = tuple(frozenset(n.pos for n in nodes(m)) for m in members[k])
            shape = _shape(model, group, part, frozenset(owned))
            children = tuple(sorted({f"{group}.{lf.child}" for lf in leaves(part)}))
            ops.append(Operand(part, children, shape, members=runs))
            first_op.append(range(start, len(ops)))
            continue
        for parent, term_k, nest, frame, at in expand(model, group, part, (), (), (), nested_dis):
            own = frozenset(owned) if parent == group else _owned(model, parent)
            shape = _shape(model, parent, term_k, own)
            if nest:
                # a nest group runs only the next one in the leaf's sub-model (`operand_model`):
                # of its type only `runs forever` reaches the leaf's checks
                shape = (tuple(g in model.runs_forever for g in nest), *shape)
            children = tuple(sorted({f"{parent}.{lf.child}" for lf in leaves(term_k)}))
            ops.append(Operand(term_k, children, shape, nest, frame, at))
        first_op.append(range(start, len(ops)))
    slots = tuple(
        (first_op[p].start, j) if len(members[p]) > 1 else (o, 0) for p, j in where for o in first_op[p]
    )
    return Decomposition(root, tuple(ops), split, dis, chain, slots=slots)


def _merged(
    model: Model, group: str, term: TermNode, parts: list[TermNode], split: int | None
) -> (
    tuple[list[TermNode], int | None, list[list[TermNode]], list[tuple[int, int]]] | NotDecomposable
):
    """``parts`` with each cluster of operands that interact (a shared instance, a
    connection between them: :func:`~dcaverify.compose.clusters.clusters_of`) made one
    operand, their ``,`` — so that only those are explored together — on one side of a
    ``#``; the new parts, the new split, each new part's members, and per operand of the
    term (left to right) its new part and its place among that part's members (the flat
    first chain starts the operands left to right: a cluster's first chain is read piece by
    piece, :attr:`Decomposition.slots`)."""
    out: list[TermNode] = []
    members: list[list[TermNode]] = []
    where: list[tuple[int, int]] = [(0, 0)] * len(parts)
    cut: int | None = None
    for cl in clusters_of(model, group, parts):
        ks = list(cl.operands)
        if len({split is not None and k >= split for k in ks}) > 1:
            why = "; ".join(cl.reasons)
            return NotDecomposable(f"operands on both sides of the `#` interact ({why})")
        if split is not None and ks[0] == split:
            cut = len(out)
        node = parts[ks[0]] if len(ks) == 1 else joined(term, [parts[k] for k in ks])
        if node is None:
            at = ", ".join(str(k + 1) for k in ks)
            why = f"operands {at} interact and their `,` has no place of its own in the term"
            return NotDecomposable(why)
        for j, k in enumerate(ks):
            where[k] = (len(out), j)
        out.append(node)
        members.append([parts[k] for k in ks])
    return out, (cut if split is not None else None), members, where


def _owned(model: Model, group: str) -> frozenset[str]:
    return frozenset(cs.owner for cs in model.connection_sets if cs.group == group)


def renaming(model: Model, root: str, rep: Operand, other: Operand) -> Renaming:
    """How ``rep``'s instance paths and positions read in ``other`` (equal shapes)."""
    paths: dict[str, str] = dict(zip(rep.nest, other.nest, strict=True))
    positions: dict[int, int] = {a.pos: b.pos for a, b in zip(rep.frame, other.frame, strict=True)}
    ra, rb = rep.parent(root), other.parent(root)
    resources = dict(zip(_resources(model, ra, rep.term), _resources(model, rb, other.term), strict=True))
    for a, b in zip(nodes(rep.term), nodes(other.term), strict=True):
        positions[a.pos] = b.pos
        if isinstance(a, Leaf) and isinstance(b, Leaf):
            pa, pb = f"{ra}.{a.child}", f"{rb}.{b.child}"
            for d in model.descendants(pa):
                paths[d] = pb + d[len(pa) :]
    return Renaming(paths, positions, resources)


def operand_model(model: Model, dec: Decomposition, operand: Operand) -> Model:
    """``model`` with ``dec.group`` running only ``operand`` (same root, same paths): each
    group of :attr:`Operand.nest` runs only the next one, the last one ``operand.term``."""
    root, group = dec.root, dec.group
    keep: set[str] = set(model.descendants(root)) - set(model.descendants(group))
    levels = (group, *operand.nest)
    keep.update(levels)
    for child in operand.children:
        keep.update(model.descendants(child))
    instances = {p: i for p, i in model.instances.items() if p in keep}
    group_types = dict(model.group_types)
    for g, term in zip(levels, (*operand.frame, operand.term), strict=True):
        inst = model.instances[g]
        gt = model.group_type_of(g)
        local = {lf.child for lf in leaves(term)}
        group_types[inst.type_name] = replace(
            gt, term=term, instances=tuple(i for i in gt.instances if i[0] in local)
        )
        instances[g] = replace(inst, children=tuple(c for c in inst.children if c in keep))
    return replace(
        model,
        roots=(root,),
        instances=instances,
        group_types=group_types,
        connection_sets=tuple(cs for cs in model.connection_sets if cs.owner in keep),
        properties=tuple(
            p for p in model.properties if p.group in keep and p.group not in (*dec.chain, *operand.nest)
        ),
        runs_forever=frozenset(g for g in model.runs_forever if g in keep),
    )
