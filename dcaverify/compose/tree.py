"""The nest tree of a decomposition: which parts each nest group runs, and how an operand's
end travels up through them.

An operand (a leaf, :class:`~dcaverify.compose.structure.Operand`) is a *unit*; so is each
nest group. A nest group's parts are the units directly below it, left to right, each with
its side when the group's term is a ``#`` (``-1`` for a ``,`` group). The split group's own
parts are :attr:`NestTree.top`.

How ends travel (§4.2; docs/compositional.md, "Nesting" and "A `#` inside a nest group"):
a ``,`` group ends when every part has ended, ✓ iff every part ended ✓; a ``#`` group ends
when every part of one side has ended — that side wins, what runs of the other side is
stopped, and the group ends with the winner's result (✓ iff every part of that side ended
✓); a sequence group (``P1 ; … ; Pm``, ``P1 : … : Pm``: its parts' "side" is their phase)
runs one phase at a time — once every part of phase ``i`` has ended, phase ``i + 1`` starts in
the same chain (an :class:`End` with :attr:`End.enter`), except after the last phase, or
after a ✗ end of a ``:`` phase, which end the group with that phase's result (✓ iff every part
ended ✓); a ``P :; Q`` group goes on into Q after a ✓ end of P, and into P again, afresh, after
any end of Q (it ends only with a ✗ end of P). :func:`ends` follows one unit's end up; the
split group's own end is the caller's.
"""

from __future__ import annotations

from collections.abc import Mapping, MutableMapping, Sequence
from dataclasses import dataclass, field

from semantics.model import Bin, Model
from semantics.operators import Op

from .nest import seq_chain
from .structure import Decomposition

__all__ = ["End", "NestTree", "Unit", "ends", "nest_tree"]

#: an operand (its index) or a nest group (its path)
Unit = int | str


@dataclass(frozen=True)
class End:
    """A nest group that ends: its result, and the side that won (``None``: a ``,`` group)."""

    group: str
    ok: bool
    winner: int | None
    #: a sequence group's next phase, which starts here (the group goes on: it has not ended)
    enter: int | None = None


@dataclass(frozen=True)
class NestTree:
    """Parts of each nest group and of the split group (see the module docstring)."""

    top: tuple[Unit, ...]
    parts: Mapping[str, tuple[Unit, ...]]
    parent: Mapping[Unit, str]  # a unit -> the nest group it is a part of (not for top units)
    side: Mapping[Unit, int]  # a unit -> its side in its parent's `#` (-1: a `,`; top: the root's)
    dis: Mapping[str, Bin]  # a nest group whose term is a `#` -> that `#`
    #: a nest group whose term is a sequence -> its phases are joined by `:` (else `;`)
    seq: Mapping[str, bool] = field(default_factory=dict)
    #: the sequence groups whose term is ``P :; Q`` (joined as by `:`; Q's end starts P again)
    loop: frozenset[str] = frozenset()

    @property
    def has_dis(self) -> bool:
        return bool(self.dis)

    def phases(self, group: str) -> int:
        """How many phases sequence group ``group`` runs."""
        return 1 + max(self.side[u] for u in self.parts[group])

    def levels(self, unit: Unit) -> tuple[tuple[str, int], ...]:
        """The (sequence group, phase) entries that ``unit`` waits for, outermost first: each
        sequence group above it where it lies in a phase after the first."""
        out: list[tuple[str, int]] = []
        while unit in self.parent:
            g = self.parent[unit]
            if g in self.seq and self.side[unit] > 0:
                out.append((g, self.side[unit]))
            unit = g
        return tuple(reversed(out))

    def entry(self, unit: Unit) -> tuple[str, int] | None:
        """The phase entry whose chain starts ``unit`` (``None``: the first chain)."""
        lv = self.levels(unit)
        return lv[-1] if lv else None

    def side_units(self, group: str, side: int) -> tuple[Unit, ...]:
        return tuple(u for u in self.parts[group] if self.side[u] == side)

    def leaves(self, unit: Unit) -> list[int]:
        """The operands below ``unit`` (itself for an operand), left to right."""
        if isinstance(unit, int):
            return [unit]
        return [k for u in self.parts[unit] for k in self.leaves(u)]


def nest_tree(model: Model, dec: Decomposition) -> NestTree:
    """The nest tree of ``dec`` (a ``,`` chain or a ``#`` of them: its :attr:`operands`)."""
    top: list[Unit] = []
    parts: dict[str, list[Unit]] = {}
    parent: dict[Unit, str] = {}
    side: dict[Unit, int] = {}
    for k, op in enumerate(dec.operands):
        chain: list[Unit] = [*op.nest, k]
        if chain[0] not in side:
            top.append(chain[0])
            side[chain[0]] = dec.side(k)
        for j, g in enumerate(op.nest):
            below = chain[j + 1]
            if below in parent:
                continue
            parent[below] = g
            side[below] = op.sides[j] if j < len(op.sides) else -1
            parts.setdefault(g, []).append(below)
    dis: dict[str, Bin] = {}
    seq: dict[str, bool] = {}
    loop: set[str] = set()
    for g in parts:
        term = model.term_of(g)
        if not isinstance(term, Bin) or not any(side[u] >= 0 for u in parts[g]):
            continue
        if term.op is Op.DIS:
            dis[g] = term
        elif term.op in (Op.SEQ, Op.COND):
            seq[g] = seq_chain(term)[1]
        elif term.op is Op.REC:
            seq[g] = True
            loop.add(g)
    shape = {g: tuple(p) for g, p in parts.items()}
    return NestTree(tuple(top), shape, parent, side, dis, seq, frozenset(loop))


def ends(tree: NestTree, ended: MutableMapping[Unit, bool], unit: Unit, ok: bool) -> list[End]:
    """Record that ``unit`` ended (``ok``: ✓) in ``ended`` and return the nest groups that end
    with it, innermost first (each also recorded); see the module docstring."""
    out: list[End] = []
    ended[unit] = ok
    while unit in tree.parent:
        g = tree.parent[unit]
        if g in ended:
            break  # decided before (a loser's part cannot end after its group)
        if g in tree.dis:
            s = tree.side[unit]
            mine: Sequence[Unit] = tree.side_units(g, s)
            if not all(u in ended for u in mine):
                break
            end = End(g, all(ended[u] for u in mine), s)
        elif g in tree.seq:
            i = tree.side[unit]
            mine = tree.side_units(g, i)
            if not all(u in ended for u in mine):
                break
            ok = all(ended[u] for u in mine)
            if g in tree.loop and (i == 1 or ok):
                # `P :; Q`: P's ✓ end goes on into Q, Q's end starts P again, fresh
                if i == 1:
                    for u in tree.parts[g]:
                        _forget(tree, ended, u)
                out.append(End(g, ok, None, 1 - i))
                break
            if i + 1 < tree.phases(g) and (ok or not tree.seq[g]):
                out.append(End(g, ok, None, i + 1))
                break
            end = End(g, ok, None)
        else:
            if not all(u in ended for u in tree.parts[g]):
                break
            end = End(g, all(ended[u] for u in tree.parts[g]), None)
        ended[g] = end.ok
        out.append(end)
        unit = g
    return out


def _forget(tree: NestTree, ended: MutableMapping[Unit, bool], unit: Unit) -> None:
    """``unit`` and what lies below it start afresh: none of them has ended."""
    ended.pop(unit, None)
    for u in tree.parts.get(unit, ()) if isinstance(unit, str) else ():
        _forget(tree, ended, u)
