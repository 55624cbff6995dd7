"""The nearest combination of local parts of each kind, over the nest tree
(:mod:`dcaverify.compose.nonterm`; docs/compositional.md, "Non-termination" and "A `#`
inside a nest group").

A dynamic programme over the operands keeps, per accumulated :class:`~dcaverify.compose.fate.State`,
the nearest choice of one local part per operand (the distance of a combination is the sum
of its parts' distances). A ``,`` nest group needs no layer of its own: it can end ✓ iff
all its parts can, and so on — its parts join its parent's side. A ``#`` nest group is one
layer whose options summarise its parts: **undecided** — a part per operand, no side's
parts all ended (such a combination is not reachable: the group would have decided) — with
the group's flags (it can end ✓ iff every part of some side can, ...); or **decided** —
every part of one side ended (✓ for a ✓ end, one ✗ at least for a ✗ end), the other side
stopped where its first chain left it (its operands contribute nothing: ``None``). A
decision is irreversible, so a component of the flat LTS never contains one: the
undecided options are products of local components, the decided ones trivial dead states.
A sequence group is one layer too: per phase, products of its parts' components (entering a
phase is irreversible), or the group ended; a ``P :; Q`` group adds the one component
through both phases (:class:`~dcaverify.compose.nonterm_parts.LoopPart`), and the
combinations that lie in it are no components of their own.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from .context import Ctx
from .ending import end_kinds, seq_kinds
from .fate import Fate, State, advance, start_state
from .nonterm_parts import Combo, LoopPart, Part, PartKind, Tables
from .tree import NestTree, Unit

__all__ = ["Pick", "leaf_flags", "nearest", "through_both"]

#: an operand's part in a combination (``None``: stopped, on a decided ``#`` group's losing side)
Pick = Part | None


@dataclass(frozen=True)
class _Option:
    """One way a unit can take part in a combination, with the flags the product needs."""

    can_ok: bool
    can_fail: bool
    ended: bool
    grouped: bool
    loose: bool
    special: int
    dist: int
    picks: tuple[tuple[int, Pick], ...]

    @property
    def key(self) -> tuple[bool, bool, bool, bool, bool, int]:
        return (self.can_ok, self.can_fail, self.ended, self.grouped, self.loose, self.special)


def _units(tree: NestTree, units: Iterable[Unit], side: int | None) -> list[tuple[Unit, int]]:
    """``units`` with each ``,`` group replaced by its parts (recursively), each with its side
    (``side`` when given: a ``,`` group's parts lie on its side)."""
    out: list[tuple[Unit, int]] = []
    for u in units:
        s = tree.side[u] if side is None else side
        if isinstance(u, str) and u not in tree.dis and u not in tree.seq:
            out.extend(_units(tree, tree.parts[u], s))
        else:
            out.append((u, s))
    return out


def _advance(st: State, side: int, o: _Option) -> State:
    return advance(st, side, o.can_ok, o.can_fail, o.ended, o.grouped, o.loose, o.special)


class _Fold:
    """The programme over one level's units for one kind of combination."""

    def __init__(self, ctx: Ctx, tables: Sequence[Tables], combo: Combo) -> None:
        self.ctx, self.tables, self.combo = ctx, tables, combo
        self.menus: dict[int, list[Part]] = {}

    def leaf(self, k: int) -> list[_Option]:
        """Operand ``k``'s allowed parts, the nearest per flags (per representative, once)."""
        t = self.tables[k]
        menu = self.menus.get(id(t))
        if menu is None:
            best: dict[tuple[object, ...], Part] = {}
            for p in t.parts:
                if self.combo.allowed(p):
                    key = (p.can_ok, p.can_fail, p.grouped, p.loose, self.combo.special(p), p.ended)
                    if key not in best or (p.dist, p.entry) < (best[key].dist, best[key].entry):
                        best[key] = p
            menu = list(best.values())
            self.menus[id(t)] = menu
        return [
            _Option(
                p.can_ok,
                p.can_fail,
                p.ended,
                p.grouped,
                p.loose,
                int(self.combo.special(p)),
                p.dist,
                ((k, p),),
            )
            for p in menu
        ]

    def options(self, u: Unit) -> list[_Option]:
        return self.leaf(u) if isinstance(u, int) else self.group(u)

    def run(
        self, units: list[tuple[Unit, int]], start: State, want: Callable[[State], bool]
    ) -> list[tuple[State, int, tuple[tuple[int, Pick], ...]]]:
        """Per accumulated state that ``want`` keeps, the nearest combination of ``units``'
        options (read back only for those)."""
        layers: list[dict[State, tuple[int, State, _Option]]] = []
        frontier: dict[State, int] = {start: 0}
        for u, side in units:
            layer: dict[State, tuple[int, State, _Option]] = {}
            opts = self.options(u)
            for st, d in frontier.items():
                for o in opts:
                    nxt = _advance(st, side, o)
                    if nxt.special > 1 and not self.combo.cyclic:
                        continue
                    nd = d + o.dist
                    if nxt not in layer or nd < layer[nxt][0]:
                        layer[nxt] = (nd, st, o)
            layers.append(layer)
            frontier = {st: v[0] for st, v in layer.items()}
            if not frontier:
                return []
        out = []
        for st, d in frontier.items():
            if not want(st):
                continue
            picks: list[tuple[int, Pick]] = []
            cur = st
            for layer in reversed(layers):
                _d, prev, o = layer[cur]
                picks.extend(reversed(o.picks))
                cur = prev
            out.append((st, d, tuple(reversed(picks))))
        return out

    def group(self, g: str) -> list[_Option]:
        """A ``#`` group's options (see the module docstring)."""
        tree = self.ctx.tree
        if g in tree.seq:
            return self.seq(g)
        units = _units(tree, tree.parts[g], None)
        best: dict[tuple[bool, bool, bool, bool, bool, int], _Option] = {}

        def keep(o: _Option) -> None:
            if o.key not in best or o.dist < best[o.key].dist:
                best[o.key] = o

        for st, d, picks in self.run(units, start_state([s for _u, s in units]), lambda st: not st.final):
            if not st.final:
                keep(_Option(st.can_ok, st.can_fail, False, st.grouped, st.loose, st.special, d, picks))
        for side in (0, 1):
            mine = [u for u, s in units if s == side]
            losers = tuple((k, None) for u, s in units if s != side for k in tree.leaves(u))
            steps = self.ctx.stop_count(g, 1 - side) + 1
            for ok in (True, False):
                got = _all_end([[o for o in self.options(u) if o.ended] for u in mine], ok)
                if got is not None:
                    keep(_Option(ok, not ok, True, False, False, 0, got[0] + steps, got[1] + losers))
        return list(best.values())

    def seq(self, g: str) -> list[_Option]:
        """A sequence group's options: **in phase** ``i`` — the phases before it ended (✓ for
        ``:``), a part per operand of phase ``i``, not all ended (the next phase would
        start), the later phases not started (``None``) — with the group's flags (it can end
        ✓ iff phase ``i`` can end so that the later phases, from their start, can end ✓ ...);
        or **ended**, at its nearest ✓ / ✗ end. Entering a phase is irreversible, so a flat
        component lies inside one phase: the in-phase options are products of local
        components — except for ``P :; Q``, whose rounds make one component through both
        phases (:func:`through_both`): it is one option, entered at the head, and the
        combinations that can reach P's ✓ end (Q's end) lie in it; the group ends only with
        P's ✗ end."""
        ctx, tree = self.ctx, self.ctx.tree
        cond, n = tree.seq[g], tree.phases(g)
        best: dict[tuple[bool, bool, bool, bool, bool, int], _Option] = {}

        def keep(o: _Option) -> None:
            if o.key not in best or o.dist < best[o.key].dist:
                best[o.key] = o

        later = tuple((k, None) for u in tree.parts[g] for k in tree.leaves(u))
        rounds = g in tree.loop
        p_kinds = end_kinds(ctx, tree.side_units(g, 0))
        through = rounds and through_both(ctx, g)
        if through and self.combo.cyclic:
            keep(self._through(g, p_kinds[1], later))
        # the nearest way to have ended the phases so far so that the next one starts, and
        # the group's nearest ✓ / ✗ end
        on: tuple[int, tuple[tuple[int, Pick], ...]] | None = (0, ())
        ends: dict[bool, tuple[int, tuple[tuple[int, Pick], ...]]] = {}
        for i in range(n):
            assert on is not None
            d0, picks0 = on
            units = _units(tree, tree.side_units(g, i), 0)
            last = i + 1 == n
            rest = (False, False) if last else seq_kinds(ctx, g, i + 1)
            for st, d, picks in self.run(units, start_state([0] * len(units)), lambda st: not st.final):
                p_ok, p_fail = st.can_ok, st.can_fail
                if through and self.combo.cyclic and (p_ok or (i == 1 and p_fail)):
                    continue  # it lies in the component through both phases
                if rounds and last:
                    ok, fail = False, (p_ok or p_fail) and p_kinds[1]  # Q's end starts P afresh
                elif last:
                    ok, fail = p_ok, p_fail
                elif cond:
                    ok, fail = p_ok and rest[0], p_fail or (p_ok and rest[1])
                else:
                    ok, fail = (p_ok or p_fail) and rest[0], (p_ok or p_fail) and rest[1]
                o = _Option(ok, fail, False, st.grouped, st.loose, st.special, d0 + d, later + picks0 + picks)
                keep(o)
            menus = [[o for o in self.options(u) if o.ended] for u, _s in units]
            for ok in (True, False):
                # the group ends here: after its last phase, or a `:` phase's ✗ (`P :; Q`: P's ✗ only)
                if (i == 0 and not ok) if rounds else (last or (cond and not ok)):
                    got = _all_end(menus, ok)
                    if got is not None and (ok not in ends or d0 + got[0] < ends[ok][0]):
                        ends[ok] = (d0 + got[0], picks0 + got[1])
            if last:
                break
            nxt = _all_end(menus, True)
            if not cond:
                f = _all_end(menus, False)
                nxt = f if nxt is None or (f is not None and f[0] < nxt[0]) else nxt
            if nxt is None:
                break
            on = (d0 + nxt[0] + len(ctx.entries[(g, i + 1)]), picks0 + nxt[1])
        for ok, (d, picks) in ends.items():
            keep(_Option(ok, not ok, True, False, False, 0, d + 1, later + picks))
        return list(best.values())

    def _through(self, g: str, can_fail: bool, later: tuple[tuple[int, Pick], ...]) -> _Option:
        """The component through both phases of ``P :; Q`` group ``g`` as one option: it runs
        no controller throughout (P's and Q's never run together), only ``g`` and the groups
        above it; it can end the group ✗ iff P can from its start; entered at the head."""
        ctx = self.ctx
        first = ctx.tree.leaves(g)[0]
        nest = ctx.comps[first].nest
        above = nest[: nest.index(g) + 1]
        declared = frozenset(x for x in above if x in ctx.model.runs_forever)
        part = LoopPart(
            PartKind.CYCLE, frozenset(), -1, 0, False, can_fail, False, True, False, True, False,
            bool(declared), False, frozenset(), declared, g,
        )  # fmt: skip
        special = int(self.combo.special(part))
        return _Option(False, can_fail, False, bool(declared), False, special, 0, (*later, (first, part)))


def through_both(ctx: Ctx, g: str) -> bool:
    """Whether ``P :; Q`` nest group ``g`` has a flat component through both its phases (the
    module docstring of :mod:`dcaverify.compose.loop`): P can end ✓ and Q can end, each from
    its start; a combination that lies in it is no component of its own."""
    tree = ctx.tree
    return end_kinds(ctx, tree.side_units(g, 0))[0] and any(end_kinds(ctx, tree.side_units(g, 1)))


def _all_end(menus: list[list[_Option]], ok: bool) -> tuple[int, tuple[tuple[int, Pick], ...]] | None:
    """The nearest ended option of every unit: all ✓ (``ok``), or with one ✗ at least."""
    oks = [min((o for o in m if o.can_ok), key=lambda o: o.dist, default=None) for m in menus]
    fails = [min((o for o in m if o.can_fail), key=lambda o: o.dist, default=None) for m in menus]
    if ok:
        if any(o is None for o in oks):
            return None
        chosen = [o for o in oks if o is not None]
    else:
        chosen = []
        for a, b in zip(oks, fails, strict=True):
            pick = a if b is None or (a is not None and a.dist <= b.dist) else b
            if pick is None:
                return None
            chosen.append(pick)
        if not any(o.can_fail for o in chosen):
            # one unit must end ✗: the cheapest switch
            switch = [
                (b.dist - a.dist, i) for i, (a, b) in enumerate(zip(oks, fails, strict=True)) if a and b
            ]
            if not switch:
                return None
            i = min(switch)[1]
            b = fails[i]
            assert b is not None
            chosen[i] = b
    return sum(o.dist for o in chosen), tuple(p for o in chosen for p in o.picks)


def nearest(
    ctx: Ctx,
    tables: Sequence[Tables],
    combo: Combo,
    form_a: bool,
    explained: Callable[[State], bool],
    fate: Fate,
) -> dict[bool, tuple[int, list[Pick]]]:
    """Per explained-ness, the nearest combination that ``combo`` accepts: each operand's
    part (``None``: stopped by a decided ``#`` nest group)."""
    fold = _Fold(ctx, tables, combo)
    units = _units(ctx.tree, ctx.tree.top, None)
    out: dict[bool, tuple[int, list[Pick]]] = {}
    for st, d, picks in fold.run(units, start_state(ctx.sides), lambda st: combo.accept(st, form_a, fate)):
        why = explained(st)
        if why in out and out[why][0] <= d:
            continue
        chosen: list[Pick] = [None] * len(ctx.comps)
        for k, p in picks:
            chosen[k] = p
        out[why] = (d, chosen)
    return out


def leaf_flags(ctx: Ctx, tables: Sequence[Tables], cur: Sequence[int]) -> State:
    """The flags of the whole when each operand ``k`` is in local state ``cur[k]`` (a ``#``
    nest group with one side's operands all ended has decided, with their result)."""
    tree = ctx.tree

    def flags(u: Unit) -> tuple[bool, bool, bool]:
        if isinstance(u, int):
            s, t = cur[u], tables[u]
            return s in t.ok, s in t.fail, ctx.comps[u].local.lts.states[s].root.ended
        if u in tree.seq:
            return seq_flags(u)
        units = _units(tree, tree.parts[u], None)
        st = fold_flags(units, start_state([s for _u, s in units]))
        for side in (0, 1):
            if st.ended[side]:
                return st.ok[side], not st.ok[side], True
        return st.can_ok, st.can_fail, False

    def fold_flags(units: list[tuple[Unit, int]], st: State) -> State:
        for u, side in units:
            st = advance(st, side, *flags(u))
        return st

    def seq_flags(g: str) -> tuple[bool, bool, bool]:
        # the phase it is in: the first whose parts have not all ended (the operands of the
        # later phases, not started, stand at their first stable states, unread)
        cond, n = tree.seq[g], tree.phases(g)
        for i in range(n):
            units = _units(tree, tree.side_units(g, i), 0)
            st = fold_flags(units, start_state([0] * len(units)))
            last = i + 1 == n
            if g in tree.loop:
                p_fail = seq_kinds(ctx, g, 0)[1]
                if st.ended[0] and i == 0 and not st.ok[0]:
                    return False, True, True  # P ended ✗: so has the group
                if st.ended[0]:
                    if i == 0:
                        continue  # into Q
                    return False, p_fail, False  # into P again, afresh
                if i == 0:
                    return False, st.can_fail or (st.can_ok and seq_kinds(ctx, g, 1)[1]), False
                return False, (st.can_ok or st.can_fail) and p_fail, False
            if st.ended[0]:
                ok = st.ok[0] and not st.fail[0]
                if last or (cond and not ok):
                    return ok, not ok, True
                continue
            if last:
                return st.can_ok, st.can_fail, False
            rest = seq_kinds(ctx, g, i + 1)
            if cond:
                return st.can_ok and rest[0], st.can_fail or (st.can_ok and rest[1]), False
            e = st.can_ok or st.can_fail
            return e and rest[0], e and rest[1], False
        raise AssertionError("a sequence group has a last phase")

    return fold_flags(_units(tree, tree.top, None), start_state(ctx.sides))
