"""Both forms of non-termination of a ``,`` of independent operands, from the operands' own
components (``docs/compositional.md``, "Non-termination").

The flat check (:mod:`dcaverify.checks.nontermination`) looks at the strongly connected
components and states of the root's LTS. For independent operands the root's reachable
stable configurations are the tuples of the operands' reachable stable configurations,
a chain moves one operand only, and (stable) tuple ``t`` reaches ``u`` iff every operand
reaches its part of ``u``. So the flat components are products:

* a non-trivial flat component is ``C1 × … × Ck`` where every ``Ci`` is a local
  component, at least one non-trivial and *not divergent*, the trivial ones stable states;
* or one operand's divergent reaction (a local component without stable state) with every
  other operand frozen in any reachable stable configuration (nothing else can move while
  the reaction goes on);
* a flat dead end is a tuple of local dead ends (at most one unstable).

The root can end iff every operand can, so a flat state is *doomed* iff one of its parts
is. Running throughout a product is the union of what runs throughout each part, so
"explained by `runs forever`" reads off per-part flags (some declared group runs
throughout; some controller runs throughout that no such group covers). Weak fairness is
judged in stable states only, and a fair event belongs to one operand: a product
component holds a fair cycle iff each non-trivial part does and no trivial part enables a
fair ``done``. The flat check reports, per form, the nearest unexplained and the nearest
explained finding; here a small dynamic programme over the operands (a few dozen flag
combinations) finds the nearest combination of each kind — the distance of a tuple is the
sum of its parts' local distances. The witness drives each operand to its part (the one
whose part is a reaction or unstable goes last), and the lasso's cycle is the parts' local
cycles one after the other. The entry of a non-trivial part is its nearest *stable* state,
so a witness can be a step or two longer than the flat engine's when the flat one enters
the cycle mid-reaction.

For a part of a root ``;``, ``:`` or ``:;``, "doomed" and "a component of its own" depend on
what the part's ends lead to: the part's :class:`~dcaverify.compose.fate.Fate`, which the
programme reads off per-side flags (every operand can end ✓, every operand can end, some
operand can end ✗: :class:`~dcaverify.compose.fate.State`) instead of "some operand is
doomed"; the component through both parts of a ``:;`` is :mod:`dcaverify.compose.loop`'s.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

from dcaverify.checks.nontermination import (
    _any_cycle,
    _declaration_spans,
    recurrence_note,
    why_running,
)
from dcaverify.graph.fairness import fair_cycle, fair_events, unfair_obligations
from dcaverify.graph.reaction import is_divergent
from dcaverify.graph.scc import sccs
from dcaverify.graph.search import backward_closure
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from semantics.lts import RootStatus
from semantics.model import Kind
from semantics.span import Span

from .context import Ctx
from .fate import ROOT, Fate, State, advance, start_state
from .local import Component, Local

__all__ = ["compose_nontermination"]

_ALL = lambda _ti: True  # noqa: E731


class _Kind(enum.Enum):
    STATE = "state"
    CYCLE = "cycle"  # a non-trivial component with a stable state
    REACTION = "reaction"  # a non-trivial component without one (a divergent reaction)


@dataclass(frozen=True)
class _Part:
    """A local state or component and the flags the product needs."""

    kind: _Kind
    states: frozenset[int]
    entry: int  # where the witness enters it (a stable state unless a reaction or unstable dead end)
    dist: int
    can_ok: bool  # a ✓ end of the operand is reachable (the same for every state of a component)
    can_fail: bool  # a ✗ end is
    dead: bool  # a state without successors
    stable: bool
    ended: bool
    quiet: bool  # no fair `done` owed: none enabled (a state), a fair cycle inside (a component)
    trivial: bool  # a state in no non-trivial component
    grouped: bool  # a declared group runs throughout
    loose: bool  # a controller runs throughout that no declared group running throughout covers
    controllers: frozenset[str]  # the controllers running throughout (local paths)
    groups: frozenset[str]  # the declared groups running throughout (local paths)


class _Tables:
    """The parts of one representative operand (computed once per shape)."""

    def __init__(self, local: Local, root: str) -> None:
        self.local, self.root = local, root
        model, lts = local.model, local.lts
        self.fair = fair_events(model, root)
        self.declared = frozenset(g for g in model.runs_forever if g not in local.chain)
        # the local LTS is complete: the states that reach a ✓ end, and a ✗ end, of the operand
        final = local.an.final
        self.ok = backward_closure(lts, (s for s in final if lts.states[s].root is RootStatus.DONE), None)
        self.fail = backward_closure(lts, (s for s in final if lts.states[s].root is RootStatus.FAILED), None)

    @cached_property
    def parts(self) -> list[_Part]:
        local, lts = self.local, self.local.lts
        an = local.an
        out: list[_Part] = []
        in_cycle: set[int] = set()
        for comp in sccs(lts, None):
            in_cycle |= comp
            reach = [s for s in comp if local.dist(s) >= 0]
            if not reach:
                continue
            divergent = is_divergent(lts, comp)
            cand = reach if divergent else [s for s in reach if lts.states[s].stable]
            entry = min(cand, key=lambda s: (local.dist(s), s))
            quiet = not unfair_obligations(lts, comp, _ALL, self.fair)
            out.append(
                self._part(_Kind.REACTION if divergent else _Kind.CYCLE, comp, entry, quiet, False, False)
            )
        for s in range(lts.n_states):
            if local.dist(s) < 0:
                continue
            quiet = not (an.enabled_done[s] & self.fair)
            out.append(self._part(_Kind.STATE, frozenset([s]), s, quiet, s not in in_cycle, not lts.out[s]))
        return out

    def _part(
        self, kind: _Kind, states: frozenset[int], entry: int, quiet: bool, trivial: bool, dead: bool
    ) -> _Part:
        lts, model = self.local.lts, self.local.model
        groups: set[str] = set(self.declared)
        ctrl: set[str] | None = None
        for s in states:
            running = lts.states[s].running
            groups &= running
            here = {p for p in running if model.instances[p].kind is Kind.CONTROLLER}
            ctrl = here if ctrl is None else ctrl & here
        controllers = frozenset(ctrl or ())
        loose = any(not any(c.startswith(g + ".") for g in groups) for c in controllers)
        info = lts.states[entry]
        return _Part(
            kind,
            states,
            entry,
            self.local.dist(entry),
            entry in self.ok,
            entry in self.fail,
            dead,
            info.stable,
            info.root.ended,
            quiet,
            trivial,
            bool(groups),
            loose,
            controllers,
            frozenset(groups),
        )


@dataclass(frozen=True)
class _Combo:
    """One way the product can hold a finding: which parts an operand may contribute (and
    which of them are *special*: a non-trivial part, or the one unstable part) and how many
    special parts a finding has."""

    allowed: Callable[[_Part], bool]
    special: Callable[[_Part], bool]
    count: Callable[[int], bool]
    cyclic: bool

    def accept(self, st: State, form_a: bool, fate: Fate) -> bool:
        # a component through both parts of a `:;` is not a product of local components
        return (
            not st.final
            and st.doomed(fate) == form_a
            and self.count(st.special)
            and not (self.cyclic and st.merged(fate))
        )


def _combos(form_a: bool) -> list[_Combo]:
    if form_a:
        return [
            # a dead end: every operand stuck or ended, the root doomed
            _Combo(lambda p: p.kind is _Kind.STATE and p.dead, lambda p: not p.stable,
                   lambda n: n <= 1, False),
            # a cycle: non-trivial parts, the others trivial stable states
            _Combo(lambda p: p.kind is _Kind.CYCLE or (p.kind is _Kind.STATE and p.trivial and p.stable),
                   lambda p: p.kind is _Kind.CYCLE, lambda n: n >= 1, True),
            # one operand's divergent reaction, the others frozen in stable configurations
            _Combo(lambda p: p.kind is _Kind.REACTION or (p.kind is _Kind.STATE and p.stable),
                   lambda p: p.kind is _Kind.REACTION, lambda n: n == 1, True),
        ]  # fmt: skip
    return [
        # a quiescent stable configuration: no fair `done` enabled anywhere
        _Combo(lambda p: p.kind is _Kind.STATE and p.stable and p.quiet, lambda p: False,
               lambda n: True, False),
        _Combo(lambda p: p.quiet and (
                   p.kind is _Kind.CYCLE or (p.kind is _Kind.STATE and p.trivial and p.stable)),
               lambda p: p.kind is _Kind.CYCLE, lambda n: n >= 1, True),
        _Combo(lambda p: p.kind is _Kind.REACTION or (p.kind is _Kind.STATE and p.stable),
               lambda p: p.kind is _Kind.REACTION, lambda n: n == 1, True),
    ]  # fmt: skip


def _step(st: State, side: int, p: _Part, special: bool) -> State:
    return replace(
        advance(st, side, p.can_ok, p.can_fail, p.ended),
        grouped=st.grouped or p.grouped,
        loose=st.loose or p.loose,
        special=min(2, st.special + special),
    )


def _nearest(
    tables: Sequence[_Tables],
    sides: Sequence[int],
    combo: _Combo,
    form_a: bool,
    explained: Callable[[State], bool],
    fate: Fate,
) -> dict[bool, tuple[int, list[_Part]]]:
    """Per explained-ness, the nearest combination of parts that ``combo`` accepts."""
    # per representative: its allowed parts, the nearest per (flags, special)
    menus: dict[int, list[tuple[_Part, bool]]] = {}
    layers: list[dict[State, tuple[int, State, _Part]]] = []
    frontier: dict[State, int] = {start_state(sides): 0}
    for t, side in zip(tables, sides, strict=True):
        menu = menus.get(id(t))
        if menu is None:
            best: dict[tuple[object, ...], _Part] = {}
            for p in t.parts:
                if combo.allowed(p):
                    key = (p.can_ok, p.can_fail, p.grouped, p.loose, combo.special(p), p.ended)
                    if key not in best or (p.dist, p.entry) < (best[key].dist, best[key].entry):
                        best[key] = p
            menu = [(p, combo.special(p)) for p in best.values()]
            menus[id(t)] = menu
        layer: dict[State, tuple[int, State, _Part]] = {}
        for st, d in frontier.items():
            for p, sp in menu:
                nxt = _step(st, side, p, sp)
                if nxt.special > 1 and not combo.cyclic:
                    continue
                nd = d + p.dist
                if nxt not in layer or nd < layer[nxt][0]:
                    layer[nxt] = (nd, st, p)
        layers.append(layer)
        frontier = {st: v[0] for st, v in layer.items()}
        if not frontier:
            return {}
    out: dict[bool, tuple[int, list[_Part]]] = {}
    for st, d in frontier.items():
        if not combo.accept(st, form_a, fate):
            continue
        why = explained(st)
        if why in out and out[why][0] <= d:
            continue
        chosen: list[_Part] = []
        cur = st
        for layer in reversed(layers):
            _d, prev, part = layer[cur]
            chosen.append(part)
            cur = prev
        out[why] = (d, chosen[::-1])
    return out


def compose_nontermination(ctx: Ctx, fate: Fate = ROOT) -> list[CheckResult]:
    """Both forms for ``ctx``'s root (see the module docstring); ``fate``: what an end of
    ``ctx``'s term leads to, for a part of a root ``;``, ``:`` or ``:;``."""
    root, model = ctx.root, ctx.model
    cache: dict[int, _Tables] = {}
    tables = [cache.setdefault(id(c.local), _Tables(c.local, root)) for c in ctx.comps]
    root_declared = any(g in model.runs_forever for g in ctx.dec.chain)
    explained: Callable[[State], bool] = lambda st: root_declared or (st.grouped and not st.loose)  # noqa: E731
    out: list[CheckResult] = []
    for form_a in (True, False):
        found: dict[bool, tuple[int, list[_Part], _Combo]] = {}
        for combo in _combos(form_a):
            for key, (d, parts) in _nearest(tables, ctx.sides, combo, form_a, explained, fate).items():
                if key not in found or d < found[key][0]:
                    found[key] = (d, parts, combo)
        for intended in (False, True):
            if intended in found:
                _d, parts, combo = found[intended]
                out.append(_finding(ctx, tables, parts, combo.cyclic, form_a, intended, root_declared, fate))
    if not out:
        out.append(
            CheckResult(
                CheckName.NON_TERMINATION,
                Status.PASS,
                root,
                f"`{root}` can end from every reachable configuration, and every weakly fair run ends it",
            )
        )
    return out


def _finding(
    ctx: Ctx,
    tables: Sequence[_Tables],
    parts: list[_Part],
    cyclic: bool,
    form_a: bool,
    intended: bool,
    root_declared: bool,
    fate: Fate,
) -> CheckResult:
    root, model = ctx.root, ctx.model
    # unstable parts (a reaction, an unstable dead end) last: nothing else moves after them
    order = sorted(range(len(parts)), key=lambda k: (not parts[k].stable, k))
    paths = {k: ctx.comps[k].local.an.path_to(parts[k].entry) for k in order}
    segments = ctx.arrange([ctx.comps[k].segment(paths[k]) for k in order])
    sealed = _sealed(ctx, tables, fate, order, paths, [len(seg) for seg in segments])
    steps = [*ctx.head, *(st for seg in segments for st in seg)]  # already arranged
    cycle: list[WitnessStep] = []
    if cyclic:
        for k in order:
            comp, part, t = ctx.comps[k], parts[k], tables[k]
            if part.kind is _Kind.STATE:
                continue
            lts = comp.local.lts
            loop = (
                fair_cycle(lts, part.states, part.entry, _ALL, t.fair)
                if not form_a and part.kind is _Kind.CYCLE
                else _any_cycle(lts, part.states, part.entry)
            )
            cycle.extend(comp.steps(loop))
    running = _running(ctx.comps, parts)
    spans: list[Span | None] = []
    note = ""
    if cyclic:
        # the groups running throughout the product: each part's (the chain's in all), read
        # in the whole model, whose terms hold what the operands' sub-models cut away
        throughout: set[str] = set()
        for comp, p in zip(ctx.comps, parts, strict=True):
            states = comp.local.lts.states
            throughout.update(
                comp.ren.path(g) for g in frozenset.intersection(*(states[s].running for s in p.states))
            )
        note, spans = recurrence_note(model, throughout)
    if form_a:
        when = "on any run" if not sealed else f"after step {sealed} of the witness"
        msg = f"`{root}` can never end {when}"
        if cyclic:
            if any(p.kind is _Kind.REACTION for p in parts):
                msg += (
                    ": the supervisors livelock, repeating a reaction for ever with no controller event "
                    "taking part"
                )
            else:
                msg += ": the run cycles for ever"
            msg += f" ({note})" if note else ""
        else:
            stuck = any(ctx.comps[k].local.lts.states[p.entry].blocked for k, p in enumerate(parts))
            msg += ": it gets stuck" if stuck else ": nothing more can happen"
        if running:
            msg += f"; {running}"
    elif cyclic:
        msg = f"`{root}` may never end: a weakly fair run repeats the cycle of this witness for ever"
        msg += f" ({note})" if note else ""
    else:
        msg = (
            f"`{root}` may never end: in the last configuration of this witness no controller that "
            f"`terminates` can end, so nothing has to happen"
        )
        if running:
            msg += f"; {running}"
    if not form_a:
        msg += f", although `{root}` could still end from there"
    status = Status.WARN if intended else Status.FAIL
    if intended:
        groups = _explaining(ctx.comps, parts, root if root_declared else None)
        msg += f"; declared intended: {', '.join(f'`{g}`' for g in groups)} `runs forever`"
        spans.extend(_declaration_spans(model, groups))
    else:
        loose = sorted(
            ctx.comps[k].ren.path(c)
            for k, p in enumerate(parts)
            for c in p.controllers
            if not any(c.startswith(g + ".") for g in p.groups)
        )
        if loose and any(model.runs_forever & set(model.descendants(root))):
            msg += "; no `runs forever` declaration covers " + ", ".join(f"`{c}`" for c in loose)
    uniq = tuple(dict.fromkeys(s for s in spans if s is not None and s != Span.unknown()))
    full = [*steps, *cycle]
    return CheckResult(
        CheckName.NON_TERMINATION,
        status,
        root,
        msg,
        tuple(s.label for s in full),
        tuple(full),
        uniq,
        intended=intended,
        cycle_start=len(steps) if cycle else None,
    )


def _sealed(
    ctx: Ctx,
    tables: Sequence[_Tables],
    fate: Fate,
    order: Sequence[int],
    paths: dict[int, list[int]],
    lengths: Sequence[int],
) -> int:
    """The step of the witness after which the root can no longer end (0: on any run): the
    operands moved along their paths in ``order`` (their arranged segments ``lengths`` long),
    the combination judged after each step as the product judges it."""
    cur = [c.first_stable for c in ctx.comps]

    def doomed() -> bool:
        st = start_state(ctx.sides)
        for k, s in enumerate(cur):
            st = advance(st, ctx.sides[k], s in tables[k].ok, s in tables[k].fail, False)
        return st.doomed(fate)

    if doomed():
        return 0
    at = len(ctx.head)
    for k, n in zip(order, lengths, strict=True):
        local = ctx.comps[k].local
        for i in range(local.init, len(paths[k])):
            cur[k] = local.lts.transitions[paths[k][i]].dst
            if doomed():
                return ctx.flat_index(k, i, at)
        at += n
    return 0


def _running(comps: Sequence[Component], parts: list[_Part]) -> str:
    """What runs throughout the combination and why it does not end (the flat wording)."""
    items: list[tuple[str, str]] = []
    reaction = any(p.kind is _Kind.REACTION for p in parts)
    for comp, p in zip(comps, parts, strict=True):
        lts, model = comp.local.lts, comp.local.model
        stable = next((s for s in sorted(p.states) if lts.states[s].stable), None)
        for c in sorted(p.controllers):
            why = why_running(model, lts, stable, c) if stable is not None else ""
            items.append((comp.ren.path(c), why))
    if not items:
        return ""
    items.sort()
    if reaction:
        return "still running, and unable to act while the reaction goes on: " + ", ".join(
            f"`{c}`" for c, _ in items
        )
    return "still running: " + ", ".join(f"`{c}` ({why})" for c, why in items)


def _explaining(comps: Sequence[Component], parts: list[_Part], root: str | None) -> list[str]:
    """The innermost declared group of each controller running throughout (the flat wording)."""
    used: set[str] = set()
    every: set[str] = set() if root is None else {root}
    for comp, p in zip(comps, parts, strict=True):
        groups = set(p.groups) | ({root} if root else set())
        every |= {comp.ren.path(g) for g in p.groups}
        for c in p.controllers:
            inner = max((g for g in groups if c.startswith(g + ".")), key=lambda g: g.count("."))
            used.add(comp.ren.path(inner) if inner != root else inner)
    return sorted(used or every, key=lambda g: (g.count("."), g))
