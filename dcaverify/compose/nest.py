"""Nested independent operands: an operand of the split group's ``,`` that is itself a
group running a ``,`` of independent parts is replaced by those parts, recursively.

:func:`expand` follows an operand that is a leaf naming a group instance ``g`` — no
connection set activated by the leaf, no user property on ``g``, no connection set outside
``g``'s subtree touching it — whose term is a ``,`` of parts that do not interact
(:func:`dcaverify.compose.clusters.interacting_clusters` gives one cluster per part), or a
single group leaf that does (a chain of groups that each run one group alone). It returns
the leaves of that tree, left to right, each with its parent group, the groups between the
split group and it (``nest``, outermost first) and the leaf nodes naming them (``frame``).
An operand that does not expand into at least two leaves is returned as it is.

With ``dis=True`` a group whose term is ``L # R``, ``L`` and ``R`` ``,`` chains of parts
that do not interact, is followed too (:func:`dcaverify.compose.clusters.term_operands`):
each leaf then also says on which side of each nest group's ``#`` it lies (``sides``, one
entry per nest group: ``-1`` for a ``,`` group, ``0`` left, ``1`` right). So is a group whose
term is a sequence ``P1 ; … ; Pm`` or ``P1 : … : Pm`` (m >= 2, one operator throughout) or
``P :; Q`` (two phases, in rounds), each
phase a ``,`` chain of parts that do not interact, no instance in two phases, no connection
set of the group linking two parts (:func:`seq_phases`): a leaf's entry is then its phase's
index.

Why this is exact (docs/compositional.md, "Nesting"): ``g``'s ``,`` reacts its parts left
to right and a stable part emits nothing, exactly as the split group's ``,`` does, so the
flat runs are still interleavings of the leaves' local runs; ``g`` only adds its
``start(g)`` (in the first chain, before its first leaf's) and its ``done(g)``/``fail(g)``
(when its last leaf ends: ✓ iff every leaf of ``g`` ended ✓, §4.2 ``P , Q``). For a
``#`` group the runs before its decision are still those interleavings (``#`` reacts its
left side, then its right, and its sides' parts do not interact); its decision — every
part of one side ended — stops what runs of the other side and ends ``g`` with the winner's
result (docs/compositional.md, "A `#` inside a nest group"). A sequence group runs one
phase at a time: the runs inside a phase are the interleavings of its parts' local runs;
once every part of a phase has ended, the next phase's first chain follows in the same
chain (for ``:`` only after a ✓ end; a ✗ end ends ``g`` ✗), and the last phase's end ends
``g`` (docs/compositional.md, "A `;` inside a nest group").
"""

from __future__ import annotations

from dcaverify.checks.term_walk import leaves
from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.operators import Op

from .clusters import interacting_clusters, term_operands, touched_parts

__all__ = ["Nested", "expand", "seq_chain", "seq_phases"]

#: (parent group, term, nest groups, their leaves, the side in each nest group)
Nested = tuple[str, TermNode, tuple[str, ...], tuple[Leaf, ...], tuple[int, ...]]


def seq_chain(term: TermNode) -> tuple[list[TermNode], bool]:
    """The parts of ``term`` read as a chain of ``;`` (``False``) or, failing that, of ``:``
    (``True``); one part when it is neither."""
    for op in (Op.SEQ, Op.COND):
        parts = _chain(term, op)
        if len(parts) >= 2:
            return parts, op is Op.COND
    return [term], False


def _chain(term: TermNode, op: Op) -> list[TermNode]:
    if isinstance(term, Bin) and term.op is op:
        return [*_chain(term.left, op), *_chain(term.right, op)]
    return [term]


def seq_phases(model: Model, g: str) -> tuple[list[list[TermNode]], bool] | None:
    """The phases of group ``g``'s sequence term, each its ``,`` parts, and whether the
    phases are joined by ``:`` (so is ``P :; Q``'s) — or ``None`` when ``g``'s term is no such
    sequence of independent parts (see the module docstring)."""
    term = model.term_of(g)
    if term is None:
        return None
    steps, cond = seq_chain(term)
    if isinstance(term, Bin) and term.op is Op.REC:
        # `P :; Q` = `P : (Q ; (P :; Q))`: two phases, Q's end starts P again
        steps, cond = [term.left, term.right], True
    if len(steps) < 2:
        return None
    phases: list[list[TermNode]] = []
    owner: dict[str, int] = {}
    n = 0
    for step in steps:
        parts, split = term_operands(step)
        if split is not None:
            return None  # a `#` of the sequence's own (no group of its own): one operand
        for part in parts:
            for leaf in leaves(part):
                if owner.setdefault(leaf.child, n) != n:
                    return None  # an instance in two parts
            n += 1
        phases.append(parts)
    part_of = {f"{g}.{child}": k for child, k in owner.items()}
    if any(cs.group == g and len(touched_parts(cs, part_of)) > 1 for cs in model.connection_sets):
        return None
    return phases, cond


def _splittable(model: Model, g: str, seq: bool = False) -> bool:
    if any(p.group == g for p in model.properties):
        return False
    term = model.term_of(g)
    if term is None:
        return False
    if seq and seq_phases(model, g) is None:
        return False
    inside = set(model.descendants(g))
    for cs in model.connection_sets:
        if cs.group in inside and cs.group != g:
            continue  # declared below one part of `g`: inside that part
        ends = {
            cs.owner,
            *(c.src.instance for c in cs.connections),
            *(c.dst.instance for c in cs.connections),
        }
        if cs.group != g and ends & inside:
            return False
    return all(len(c.operands) == 1 for c in interacting_clusters(model, g))


def expand(
    model: Model,
    parent: str,
    part: TermNode,
    nest: tuple[str, ...],
    frame: tuple[Leaf, ...],
    sides: tuple[int, ...] = (),
    dis: bool = False,
) -> list[Nested]:
    """The leaves of ``part`` (an operand of ``parent``'s term), see the module docstring."""
    if isinstance(part, Leaf) and not part.labels:
        g = f"{parent}.{part.child}"
        if dis and model.instances[g].kind is Kind.GROUP and _splittable(model, g, seq=True):
            got = seq_phases(model, g)
            assert got is not None
            seq: list[Nested] = []
            for i, phase in enumerate(got[0]):
                for sub in phase:
                    seq.extend(expand(model, g, sub, (*nest, g), (*frame, part), (*sides, i), dis))
            if len(seq) >= 2:
                return seq
        if model.instances[g].kind is Kind.GROUP and _splittable(model, g):
            term = model.term_of(g)
            assert term is not None
            subs, split = term_operands(term)
            if split is None or dis:
                out: list[Nested] = []
                for i, sub in enumerate(subs):
                    side = -1 if split is None else int(i >= split)
                    out.extend(expand(model, g, sub, (*nest, g), (*frame, part), (*sides, side), dis))
                if len(out) >= 2:
                    return out
    return [(parent, part, nest, frame, sides)]
