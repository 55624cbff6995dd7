"""How the units of a decomposed term end: the nearest run that ends one, and which ends
each can reach (docs/compositional.md, "A `#` inside a nest group", "`;` at the root").

A unit is an operand or a nest group (:mod:`dcaverify.compose.tree`). An operand ends at
its nearest local end; a ``,`` group when every part has ended (✓ iff every part ✓); a ``#``
group when every part of one side has — the nearer side, counted in flat steps with the
decision's ``stop`` s (``Ctx.cost``, ``Ctx.stop_count``) — with that side's result; a
sequence group when its phases have ended one after the other (each followed by the next
one's first chain; for ``:`` each ✓ but the last), or, for ``:``, when a phase ends ✗ after
✓ ends of the phases before it. The others stay where their first chain left them:
independent operands need not move.
"""

from __future__ import annotations

from collections.abc import Iterable

from semantics.lts import RootStatus

from .context import Ctx
from .local import Component
from .tree import Unit

__all__ = [
    "Run",
    "all_end",
    "end_kinds",
    "enter_targets",
    "level_run",
    "levels_cost",
    "nearest_end",
    "seq_kinds",
    "together",
    "unit_end",
    "unstarted",
]


#: a run that ends a unit, and its flat steps: per operand, its local end state on it
Run = tuple[dict[int, int], int]


def nearest_end(c: Component, ok_only: bool = False, fail_only: bool = False) -> int | None:
    """Operand ``c``'s nearest reachable end (``ok_only``: ✓ end; ``fail_only``: ✗ end), as a
    local state."""
    lts = c.local.lts
    want = RootStatus.DONE if ok_only else RootStatus.FAILED if fail_only else None
    finals = [
        s for s in c.local.an.final if c.local.dist(s) >= 0 and (want is None or lts.states[s].root is want)
    ]
    return min(finals, key=lambda s: (c.local.dist(s), s)) if finals else None


def _shorter(a: Run | None, b: Run | None) -> Run | None:
    return b if a is None or (b is not None and b[1] < a[1]) else a


def unit_end(ctx: Ctx, unit: Unit, ok_only: bool = False, fail_only: bool = False) -> Run | None:
    """Per operand, its local end state on the shortest run that ends ``unit`` (✓ for
    ``ok_only``, ✗ for ``fail_only``), and that run's flat steps; ``None``: it never ends so."""
    tree = ctx.tree
    if isinstance(unit, int):
        e = nearest_end(ctx.comps[unit], ok_only, fail_only)
        return None if e is None else ({unit: e}, ctx.cost(unit, e))
    if unit in tree.seq:
        return _seq_end(ctx, unit, ok_only, fail_only)
    if unit not in tree.dis:
        got = all_end(ctx, tree.parts[unit], ok_only, fail_only)
        return None if got is None else (got[0], got[1] + 1)
    best: Run | None = None
    for side in (0, 1):
        got = all_end(ctx, tree.side_units(unit, side), ok_only, fail_only)
        if got is not None:
            best = _shorter(best, (got[0], got[1] + ctx.stop_count(unit, 1 - side) + 1))
    return best


def _seq_end(ctx: Ctx, g: str, ok_only: bool, fail_only: bool) -> Run | None:
    """:func:`unit_end` of a sequence group: its phases ended one after the other, each
    followed by the next one's first chain, then the group's own end."""
    tree = ctx.tree
    if g in tree.loop:
        # `P :; Q` ends only with a ✗ end of P (every round starts P afresh: round one's is nearest)
        if ok_only:
            return None
        got = all_end(ctx, tree.side_units(g, 0), fail_only=True)
        return None if got is None else (got[0], got[1] + 1)
    cond, n = tree.seq[g], tree.phases(g)
    best: Run | None = None
    out: dict[int, int] = {}
    steps = 1  # the group's own end
    for i in range(n):
        units = tree.side_units(g, i)
        if i + 1 == n or cond:
            # the group ends here: with the last phase's result, or with a `:` phase's ✗
            last = all_end(ctx, units, ok_only and i + 1 == n, fail_only or i + 1 < n)
            if last is not None and not (ok_only and i + 1 < n):
                best = _shorter(best, ({**out, **last[0]}, steps + last[1]))
        if i + 1 == n:
            break
        on = all_end(ctx, units, cond)  # the phase ends and the next starts (`:`: only after ✓)
        if on is None:
            break
        out.update(on[0])
        steps += on[1] + len(ctx.entries[(g, i + 1)])
    return best


def enter_targets(ctx: Ctx, k: int) -> Run | None:
    """The shortest run that starts operand ``k``'s phase (each phase before it, of every
    sequence group above it, ended at its nearest end — ✓ for ``:`` — and the phases' first
    chains): per operand its end state, and the steps it adds; ``None``: never."""
    if k not in ctx.enter_cache:
        out: dict[int, int] = {}
        steps = 0
        got: Run | None = None
        for level in ctx.tree.levels(k):
            run = level_run(ctx, *level)
            if run is None:
                break
            out.update(run[0])
            steps += run[1]
        else:
            got = (out, steps)
        ctx.enter_cache[k] = got
    return ctx.enter_cache[k]


def level_run(ctx: Ctx, g: str, phase: int) -> Run | None:
    """The shortest run that starts phase ``phase`` of sequence group ``g`` once ``g`` has
    started: its phases before it ended one after the other (✓ for ``:``), each followed by
    the next one's first chain."""
    out: dict[int, int] = {}
    steps = 0
    for i in range(phase):
        on = all_end(ctx, ctx.tree.side_units(g, i), ctx.tree.seq[g])
        if on is None:
            return None
        out.update(on[0])
        steps += on[1] + len(ctx.entries[(g, i + 1)])
    return out, steps


def all_end(ctx: Ctx, units: Iterable[Unit], ok_only: bool = False, fail_only: bool = False) -> Run | None:
    """:func:`unit_end` of every unit of ``units``, together (a ``,`` of them: ✗ iff one
    unit ends ✗, so ``fail_only`` takes the cheapest unit to end ✗ and the others any end)."""
    units = list(units)
    if fail_only:
        anys = [unit_end(ctx, u) for u in units]
        best: Run | None = None
        for j, u in enumerate(units):
            f = unit_end(ctx, u, fail_only=True)
            rest = [a for i, a in enumerate(anys) if i != j]
            if f is None or any(a is None for a in rest):
                continue
            merged = dict(f[0])
            for a in rest:
                assert a is not None
                merged.update(a[0])
            best = _shorter(best, (merged, f[1] + sum(a[1] for a in rest if a is not None)))
        return best
    out: dict[int, int] = {}
    steps = 0
    for u in units:
        got = unit_end(ctx, u, ok_only)
        if got is None:
            return None
        out.update(got[0])
        steps += got[1]
    return out, steps


def end_kinds(ctx: Ctx, units: Iterable[Unit]) -> tuple[bool, bool]:
    """Whether ``units`` together (a ``,`` of them) can end ✓, and ✗, from their start."""
    ok, end, fail = True, True, False
    for u in units:
        u_ok, u_fail = _kinds(ctx, u)
        ok, end, fail = ok and u_ok, end and (u_ok or u_fail), fail or u_fail
    return ok, end and fail


def _kinds(ctx: Ctx, u: Unit) -> tuple[bool, bool]:
    tree = ctx.tree
    if isinstance(u, int):
        local = ctx.comps[u].local
        kinds = {local.lts.states[s].root for s in local.an.final if local.dist(s) >= 0}
        return RootStatus.DONE in kinds, RootStatus.FAILED in kinds
    if u in tree.seq:
        return seq_kinds(ctx, u, 0)
    if u not in tree.dis:
        return end_kinds(ctx, tree.parts[u])
    sides = [end_kinds(ctx, tree.side_units(u, side)) for side in (0, 1)]
    return any(s[0] for s in sides), any(s[1] for s in sides)


def seq_kinds(ctx: Ctx, g: str, phase: int) -> tuple[bool, bool]:
    """Whether sequence group ``g``, started at phase ``phase``, can end ✓, and ✗: ``;``
    ends with its last phase's result once every phase has ended; ``:`` goes on only after a
    ✓ end, and a ✗ end of any phase ends it ✗; ``P :; Q`` ends only ✗, by P."""
    tree = ctx.tree
    if g in tree.loop:
        # only a ✗ end of P ends `P :; Q`; from Q's start, Q must end first
        p_fail = end_kinds(ctx, tree.side_units(g, 0))[1]
        return False, p_fail and (phase == 0 or any(end_kinds(ctx, tree.side_units(g, 1))))
    cond, n = tree.seq[g], tree.phases(g)
    ok = fail = False
    for i in range(phase, n):
        p_ok, p_fail = end_kinds(ctx, tree.side_units(g, i))
        if i + 1 == n:
            return ok or p_ok, fail or p_fail
        if cond:
            fail = fail or p_fail
            if not p_ok:
                return ok, fail
        elif not (p_ok or p_fail):
            return ok, fail
    return ok, fail


def unstarted(ctx: Ctx) -> frozenset[int]:
    """The operands whose phase never starts (a phase before it never ends, or for ``:``
    never ends ✓)."""
    return frozenset(k for k in ctx.entry_pos if enter_targets(ctx, k) is None)


def together(ctx: Ctx, ka: int, kb: int) -> bool:
    """Whether operands ``ka`` and ``kb`` can run at once: not in two phases of one
    sequence group."""
    tree = ctx.tree
    up_a: dict[str, int] = {}
    u: Unit = ka
    while u in tree.parent:
        g = tree.parent[u]
        if g in tree.seq:
            up_a[g] = tree.side[u]
        u = g
    u = kb
    while u in tree.parent:
        g = tree.parent[u]
        if g in up_a:
            return up_a[g] == tree.side[u]
        u = g
    return True


def levels_cost(ctx: Ctx, levels: Iterable[tuple[str, int]]) -> int:
    """The steps of the run that starts each of these phase entries (each once: the phases
    before it ended at their nearest ends, and their first chains)."""
    steps = 0
    for g, phase in set(levels):
        run = level_run(ctx, g, phase)
        assert run is not None, "a phase that starts"
        steps += run[1]
    return steps
