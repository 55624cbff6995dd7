"""Deadlock of a decomposed root from its operands' stuck configurations.

A flat deadlock is a tuple of local stable configurations in which every operand is
*stuck* (no controller event enabled, no running controller that may fail) or has ended,
the root has not ended (not every operand of a side of the root's ``#`` — of the whole
``,`` — has ended), and some controller is blocked. Per operand the engine keeps the
nearest stuck configuration for each set of blocked controllers and the nearest end; a
dynamic programme over the operands keeps, per union of blocked sets (and whether each
side has ended so far), the nearest combination: distances add up (each operand makes its
own steps). So each blocked set's nearest flat deadlock is found, and its witness is as
short as the flat engine's. More than :data:`MAX_COMBINATIONS` unions: ``None`` (flat).
"""

from __future__ import annotations

from dcaverify.checks.deadlock import MAX_FINDINGS
from dcaverify.verdict import CheckName, CheckResult, Status
from semantics.model import Kind

from .context import Ctx, make_result
from .local import Component, Local

__all__ = ["MAX_COMBINATIONS", "compose_deadlock"]

#: More distinct unions of blocked sets than this: deadlock falls back to the flat engine.
MAX_COMBINATIONS = 20_000


def _quiescent(local: Local) -> dict[tuple[frozenset[str], bool], int]:
    """Per (set of blocked controllers, ended), the nearest stable configuration where the
    operand is stuck, or has ended (empty set, ``True``)."""
    model, lts = local.model, local.lts
    may_fail = {x for x in local.controllers if model.controller_type_of(x).may_fail}
    out: dict[tuple[frozenset[str], bool], int] = {}
    for s, info in enumerate(lts.states):
        if local.dist(s) < 0:
            continue
        if info.root.ended:
            key: tuple[frozenset[str], bool] = (frozenset(), True)
        elif not info.stable or info.enabled or (info.running & may_fail):
            continue
        elif any(lts.transitions[ti].world for ti in lts.out[s]):
            continue
        else:
            key = (info.blocked & info.running, False)
        if key not in out or (local.dist(s), s) < (local.dist(out[key]), out[key]):
            out[key] = s
    return out


# (blocked so far, every operand of side 0 ended so far, of side 1)
_Key = tuple[frozenset[str], bool, bool]


def compose_deadlock(ctx: Ctx) -> list[CheckResult] | None:
    """The deadlock verdicts of ``ctx``'s root (see the module docstring)."""
    cache: dict[int, dict[tuple[frozenset[str], bool], int]] = {}
    has_side = [any(s == side for s in ctx.sides) for side in (0, 1)]
    layers: list[dict[_Key, tuple[int, _Key, int]]] = []
    frontier: dict[_Key, int] = {(frozenset(), has_side[0], has_side[1]): 0}
    for k, c in enumerate(ctx.comps):
        q = cache.setdefault(id(c.local), _quiescent(c.local))
        side = ctx.sides[k]
        layer: dict[_Key, tuple[int, _Key, int]] = {}
        for key, d in frontier.items():
            for (blocked, ended), s in q.items():
                b = key[0] | frozenset(c.ren.path(x) for x in blocked) if blocked else key[0]
                nxt = (b, key[1] and (ended or side != 0), key[2] and (ended or side != 1))
                nd = d + c.local.dist(s)
                if nxt not in layer or nd < layer[nxt][0]:
                    layer[nxt] = (nd, key, s)
        if not layer:
            return [make_result(CheckName.DEADLOCK, Status.PASS, ctx.root, "no deadlock")]
        if len(layer) > MAX_COMBINATIONS:
            return None
        layers.append(layer)
        frontier = {key: v[0] for key, v in layer.items()}
    best: dict[frozenset[str], tuple[int, _Key]] = {}
    for key, d in frontier.items():
        if key[0] and not key[1] and not key[2] and (key[0] not in best or d < best[key[0]][0]):
            best[key[0]] = (d, key)
    if not best:
        return [make_result(CheckName.DEADLOCK, Status.PASS, ctx.root, "no deadlock")]
    found = sorted(best.items(), key=lambda kv: (kv[1][0], sorted(kv[0])))
    out: list[CheckResult] = []
    for n_shown, (blocked, (_d, key)) in enumerate(found[:MAX_FINDINGS]):
        states: list[int] = []
        cur = key
        for layer in reversed(layers):
            _nd, prev, s = layer[cur]
            states.append(s)
            cur = prev
        at = list(zip(ctx.comps, reversed(states), strict=True))
        out.append(_deadlock_result(ctx, blocked, at, len(found) if n_shown == MAX_FINDINGS - 1 else 0))
    return out


def _deadlock_result(
    ctx: Ctx, blocked: frozenset[str], at: list[tuple[Component, int]], total: int
) -> CheckResult:
    model = ctx.model
    parts: list[str] = []
    spans = []
    running: set[str] = set()
    segments = [c.to_state(s) for c, s in at]
    steps = ctx.witness(segments)
    fed: set[str] = set()
    for c, s in at:
        info = c.local.lts.states[s]
        running.update(c.ren.path(x) for x in info.running)
        fed.update(c.ren.path(f.rsplit(".", 1)[0]) + "." + f.rsplit(".", 1)[1] for f in info.fed)
    for x in sorted(blocked):
        ports = [p for p in model.controller_type_of(x).needs if f"{x}.{p}" not in fed]
        names = ", ".join(f"`{p}`" for p in ports)
        parts.append(f"`{x}` waits for input {names}, which no running controller feeds")
        start = next((st for st in reversed(steps) if st.label == f"start({x})"), None)
        if start is not None and start.span is not None:
            spans.append(start.span)
        spans.append(model.controller_type_of(x).span)
    others = sorted(p for p in running - blocked if model.instances[p].kind is Kind.CONTROLLER)
    msg = f"deadlock: {'; '.join(parts)}, and no controller event can happen"
    if others:
        msg += f" (also running, unable to end: {', '.join(f'`{o}`' for o in others)})"
    msg += f"; `{ctx.root}` can never end"
    if total > MAX_FINDINGS:
        msg += f" ({total - MAX_FINDINGS} more deadlocks with other blocked controllers not shown)"
    uniq = tuple(dict.fromkeys(s for s in spans if s is not None))
    return make_result(CheckName.DEADLOCK, Status.FAIL, ", ".join(sorted(blocked)), msg, steps, spans=uniq)
