"""How the units of a decomposed term end: the nearest run that ends one, and which ends
each can reach (docs/compositional.md, "A `#` inside a nest group", "`;` at the root").

A unit is an operand or a nest group (:mod:`dcaverify.compose.tree`). An operand ends at
its nearest local end; a ``,`` group when every part has ended (✓ iff every part ✓); a ``#``
group when every part of one side has — the nearer side, counted in flat steps with the
decision's ``stop`` s (``Ctx.cost``, ``Ctx.stop_count``) — with that side's result. The
others stay where their first chain left them: independent operands need not move.
"""

from __future__ import annotations

from collections.abc import Iterable

from semantics.lts import RootStatus

from .context import Ctx
from .local import Component
from .tree import Unit

__all__ = ["all_end", "end_kinds", "nearest_end", "unit_end"]


def nearest_end(c: Component, ok_only: bool = False) -> int | None:
    """Operand ``c``'s nearest reachable end (``ok_only``: ✓ end), as a local state."""
    lts = c.local.lts
    finals = [
        s
        for s in c.local.an.final
        if c.local.dist(s) >= 0 and (not ok_only or lts.states[s].root is RootStatus.DONE)
    ]
    return min(finals, key=lambda s: (c.local.dist(s), s)) if finals else None


def unit_end(ctx: Ctx, unit: Unit, ok_only: bool = False) -> tuple[dict[int, int], int] | None:
    """Per operand, its local end state on the shortest run that ends ``unit`` (✓ for
    ``ok_only``), and that run's flat steps; ``None``: it never ends so."""
    tree = ctx.tree
    if isinstance(unit, int):
        e = nearest_end(ctx.comps[unit], ok_only)
        return None if e is None else ({unit: e}, ctx.cost(unit, e))
    if unit not in tree.dis:
        got = all_end(ctx, tree.parts[unit], ok_only)
        return None if got is None else (got[0], got[1] + 1)
    best: tuple[dict[int, int], int] | None = None
    for side in (0, 1):
        got = all_end(ctx, tree.side_units(unit, side), ok_only)
        if got is None:
            continue
        steps = got[1] + ctx.stop_count(unit, 1 - side) + 1
        if best is None or steps < best[1]:
            best = (got[0], steps)
    return best


def all_end(ctx: Ctx, units: Iterable[Unit], ok_only: bool = False) -> tuple[dict[int, int], int] | None:
    """:func:`unit_end` of every unit of ``units``, together."""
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
    if u not in tree.dis:
        return end_kinds(ctx, tree.parts[u])
    sides = [end_kinds(ctx, tree.side_units(u, side)) for side in (0, 1)]
    return any(s[0] for s in sides), any(s[1] for s in sides)
