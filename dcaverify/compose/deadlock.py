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
from .ending import level_run, unit_end
from .local import Component, Local
from .tree import Unit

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


# (blocked so far, every unit of side 0 ended so far, of side 1)
_Key = tuple[frozenset[str], bool, bool]
#: an operand's local state, or (``#`` group, its option's key): what a layer chose
_Choice = int | tuple[str, tuple[frozenset[str], bool]]
_STOPPED = -1  # a losing side's operand: stopped where its first chain left it


_Options = dict[tuple[frozenset[str], bool], tuple[int, _Choice]]
_Cache = dict[int, dict[tuple[frozenset[str], bool], int]]


class _Fold:
    """The nearest quiescent combinations of a sequence of units (a dynamic programme, one
    layer per unit, see the module docstring), and how to read a combination back."""

    def __init__(
        self, ctx: Ctx, units: list[tuple[Unit, int]], has: tuple[bool, bool], cache: _Cache
    ) -> None:
        self.ctx, self.units, self.cache = ctx, units, cache
        self.groups: dict[str, _Group] = {}
        self.opts: list[_Options] = []
        self.layers: list[dict[_Key, tuple[int, _Key, _Choice]]] = []
        self.frontier: dict[_Key, int] = {(frozenset(), has[0], has[1]): 0}
        self.failed = False  # more than MAX_COMBINATIONS combinations somewhere
        for u, side in units:
            opts = self._options(u)
            if opts is None:
                self.failed = True
                return
            self.opts.append(opts)
            layer: dict[_Key, tuple[int, _Key, _Choice]] = {}
            for key, d in self.frontier.items():
                for (blocked, ended), (od, choice) in opts.items():
                    b = key[0] | blocked if blocked else key[0]
                    nxt = (b, key[1] and (ended or side != 0), key[2] and (ended or side != 1))
                    nd = d + od
                    if nxt not in layer or nd < layer[nxt][0]:
                        layer[nxt] = (nd, key, choice)
            if len(layer) > MAX_COMBINATIONS:
                self.failed = True
                return
            self.layers.append(layer)
            self.frontier = {key: v[0] for key, v in layer.items()}

    def _options(self, u: Unit) -> _Options | None:
        """Per (blocked set, ended), the nearest quiescent state of unit ``u``."""
        if isinstance(u, int):
            c = self.ctx.comps[u]
            q = self.cache.setdefault(id(c.local), _quiescent(c.local))
            return {
                (frozenset(c.ren.path(x) for x in blocked), ended): (self.ctx.cost(u, s), s)
                for (blocked, ended), s in q.items()
            }
        g = _Group(self.ctx, u, self.cache)
        if g.options is None:
            return None
        self.groups[u] = g
        return {key: (d, (u, key)) for key, d in g.options.items()}

    def read(self, choice: _Choice, out: dict[int, int], u: Unit) -> None:
        if isinstance(choice, int):
            assert isinstance(u, int)
            out[u] = choice
        else:
            self.groups[choice[0]].targets(choice[1], out)

    def targets(self, key: _Key, out: dict[int, int]) -> None:
        """Each operand's local state in the combination ``key`` of the last layer."""
        cur = key
        for (u, _side), layer in zip(reversed(self.units), reversed(self.layers), strict=True):
            _nd, prev, choice = layer[cur]
            self.read(choice, out, u)
            cur = prev


class _Group:
    """A nest group's quiescent options. A ``,`` group: every part quiescent, ended iff all
    have (its end one step more). A ``#`` group: not ended — every part quiescent, no side's
    parts all ended, what they block together — or ended: every part of the nearer side
    ended, the other side stopped where its first chain left it (nothing of it blocks any
    more; its ``stop`` s and the group's end are steps of the witness too)."""

    def __init__(self, ctx: Ctx, group: str, cache: _Cache) -> None:
        tree = ctx.tree
        self.tree, self.dis = tree, group in tree.dis
        self.seq: _Seq | None = None
        self.options: dict[tuple[frozenset[str], bool], int] | None = None
        self.winner = 0
        if group in tree.seq:
            self.seq = _Seq(ctx, group, cache)
            self.options = self.seq.options
            return
        units = [(u, tree.side[u] if self.dis else 0) for u in tree.parts[group]]
        self.fold = _Fold(ctx, units, (True, self.dis), cache)
        if self.fold.failed:
            return
        if not self.dis:
            self.options = {(key[0], key[1]): d + key[1] for key, d in self.fold.frontier.items()}
            return
        opts = {(key[0], False): d for key, d in self.fold.frontier.items() if not key[1] and not key[2]}
        best: tuple[int, int] | None = None  # (steps, side)
        ended = (frozenset[str](), True)
        for side in (0, 1):
            mine = [o for (_u, s), o in zip(self.fold.units, self.fold.opts, strict=True) if s == side]
            if all(ended in o for o in mine):
                d = sum(o[ended][0] for o in mine) + ctx.stop_count(group, 1 - side) + 1
                if best is None or d < best[0]:
                    best = (d, side)
        if best is not None:
            opts[ended] = best[0]
            self.winner = best[1]
        self.options = opts

    def targets(self, key: tuple[frozenset[str], bool], out: dict[int, int]) -> None:
        if self.seq is not None:
            self.seq.targets(key, out)
        elif not self.dis:
            self.fold.targets((key[0], key[1], False), out)
        elif not key[1]:
            self.fold.targets((key[0], False, False), out)
        else:
            for (u, side), o in zip(self.fold.units, self.fold.opts, strict=True):
                if side == self.winner:
                    self.fold.read(o[key][1], out, u)
                else:
                    for k in self.tree.leaves(u):
                        out[k] = _STOPPED


class _Seq:
    """A sequence group's quiescent options: in phase ``i`` — the phases before it ended at
    their nearest ends (✓ for ``:``), their next phases' first chains run, every part of
    phase ``i`` quiescent and not all ended (then the next phase would start), the later
    phases not started (nothing of them blocks) — or ended, at its nearest end."""

    def __init__(self, ctx: Ctx, group: str, cache: _Cache) -> None:
        tree = ctx.tree
        self.options: dict[tuple[frozenset[str], bool], int] | None = {}
        self.chosen: dict[tuple[frozenset[str], bool], tuple[int, dict[int, int]]] = {}
        self.folds: list[_Fold] = []
        self.before: list[dict[int, int]] = []  # per phase: the end states of the phases before
        opts = self.options
        for i in range(tree.phases(group)):
            run = level_run(ctx, group, i)
            if run is None:
                break  # this phase never starts, nor do the later ones
            done, cost = run
            fold = _Fold(ctx, [(u, 0) for u in tree.side_units(group, i)], (True, False), cache)
            if fold.failed:
                self.options = None
                return
            self.folds.append(fold)
            self.before.append(done)
            for key, d in fold.frontier.items():
                if key[1]:
                    continue  # every part ended: the next phase starts, or the group ends
                opt = (key[0], False)
                if opt not in opts or cost + d < opts[opt]:
                    opts[opt] = cost + d
                    self.chosen[opt] = (i, {})
        end = unit_end(ctx, group)
        if end is not None:
            opts[(frozenset(), True)] = end[1]
            self.chosen[(frozenset(), True)] = (-1, end[0])

    def targets(self, key: tuple[frozenset[str], bool], out: dict[int, int]) -> None:
        i, ended = self.chosen[key]
        if i < 0:
            out.update(ended)
            return
        out.update(self.before[i])
        self.folds[i].targets((key[0], False, False), out)


def compose_deadlock(ctx: Ctx) -> list[CheckResult] | None:
    """The deadlock verdicts of ``ctx``'s root (see the module docstring)."""
    tree = ctx.tree
    has_side = (any(s == 0 for s in ctx.sides), any(s == 1 for s in ctx.sides))
    fold = _Fold(ctx, [(u, tree.side[u]) for u in tree.top], has_side, {})
    if fold.failed:
        return None
    best: dict[frozenset[str], tuple[int, _Key]] = {}
    for key, d in fold.frontier.items():
        if key[0] and not key[1] and not key[2] and (key[0] not in best or d < best[key[0]][0]):
            best[key[0]] = (d, key)
    if not best:
        return [make_result(CheckName.DEADLOCK, Status.PASS, ctx.root, "no deadlock")]
    found = sorted(best.items(), key=lambda kv: (kv[1][0], sorted(kv[0])))
    out: list[CheckResult] = []
    for n_shown, (blocked, (_d, key)) in enumerate(found[:MAX_FINDINGS]):
        targets: dict[int, int] = {}
        fold.targets(key, targets)
        at = [
            (ctx.comps[k], targets[k]) for k in range(len(ctx.comps)) if targets.get(k, _STOPPED) != _STOPPED
        ]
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
