"""User properties of a decomposed root, where they decompose (docs/compositional.md,
"Properties").

A property decomposes when everything it speaks of lies inside **one operand** (the
instances of its state formula, or the instances of its two events, all below one of the
split group's or a nest group's children that the operand runs):

* ``never F`` / ``always F`` — the flat stable configurations in which the root still
  runs are the tuples of the operands' local stable configurations (an operand may have
  ended while the others run). ``F`` reads operand ``k``'s part only, so it holds in some
  flat configuration iff it holds in some local stable configuration of ``k`` in which
  the local root still runs — or in ``k``'s ended configuration (nothing of ``k`` runs):
  that one case is left to the flat engine when ``F`` would decide it;
* ``E2 only after E1`` — a flat run does ``E2`` before any ``E1`` iff its projection on
  operand ``k`` (a local run) does.

The witness is the local one lifted (:meth:`dcaverify.compose.context.Ctx.run`: the head,
then ``k``'s segment): shortest, because the other operands need not move.

``never F`` / ``always F`` over **several operands** decompose too (:func:`_across`): the
flat stable configurations in which every operand still runs are *all* the tuples of
the operands' local running stable configurations (the operands move independently), so
``F`` is violated in one of them iff it is for some tuple of the operands' **valuations**
(which of the atoms ``running(x)`` over each operand's instances hold: a few per operand),
each valuation taken at its nearest local state; the witness drives each operand there, one
after the other (the sum of the local distances: shortest). Where an operand that has
ended (all its atoms false) would complete a violation, the property is left to the flat
engine, as for one operand.

``after E1 eventually E2`` (whether a run may stop or cycle without ``E2`` depends on what
every operand can still do), ``formula "…"`` (any modal formula), ``E2 only after E1``
over two operands (the order of two operands' events is every interleaving: it holds iff
``E2`` cannot happen at all before ``E1`` can, which needs the first-chain order too) and
a formula over a group above the operands are left to the flat engine; the reason is
returned and shown in the JSON's ``note``.

Of a root ``;`` / ``:`` / ``:;`` (:func:`compose_part_properties`): each flat stable
configuration is one reached part's, nothing of the other parts running, so ``never F`` /
``always F`` is violated iff in some part with the other parts' atoms false (the nearest
part's violation is the flat nearest), and ``E2 only after E1`` over one operand of one
part is that part's; events of two parts stay flat.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import product

from dcaverify.checks.properties import check_properties
from dcaverify.logic import patterns as pat
from dcaverify.verdict import CheckName, CheckResult, Status
from semantics import syntax as ast
from semantics.explore import explore
from semantics.lts import RootStatus, StateInfo
from semantics.model import Model, PropertyDecl

from .context import Ctx, make_result
from .ending import levels_cost, together, unstarted
from .local import Component, Local, first_chain
from .structure import Decomposition, Renaming, operand_model

__all__ = ["compose_part_properties", "compose_properties"]


def _paths(f: ast.StateFormula, group: str) -> set[str]:
    if isinstance(f, ast.Running):
        return {".".join((group, *(i.name for i in f.path.parts)))}
    if isinstance(f, ast.Not):
        return _paths(f.operand, group)
    return _paths(f.left, group) | _paths(f.right, group)


def _operand_of(ctx: Ctx, path: str) -> int | None:
    """The operand whose instances include ``path`` (``None``: none, a group above them)."""
    return next(
        (
            k
            for k, op in enumerate(ctx.dec.operands)
            if any(path == c or path.startswith(c + ".") for c in op.children)
        ),
        None,
    )


def _owner(ctx: Ctx, paths: set[str]) -> int | None:
    """The operand whose instances include every one of ``paths`` (``None``: no one operand)."""
    found: set[int] = set()
    for path in paths:
        k = _operand_of(ctx, path)
        if k is None:
            return None
        found.add(k)
    return found.pop() if len(found) == 1 else None


#: At most this many tuples of valuations are tried (a few atoms per operand give a handful).
MAX_TUPLES = 4096


def _across(ctx: Ctx, p: PropertyDecl, paths: set[str], max_states: int) -> CheckResult | str:
    """``never F`` / ``always F`` over the instances of several operands (module docstring)."""
    prop = p.decl.prop
    assert isinstance(prop, (ast.Never, ast.Always))
    by_op: dict[int, list[str]] = {}
    for path in sorted(paths):
        k = _operand_of(ctx, path)
        if k is None:
            return "it speaks of a group above the operands"
        by_op.setdefault(k, []).append(path)
    holds = pat.state_predicate(prop.formula, p.group)

    def bad(running: frozenset[str]) -> bool:
        v = holds(StateInfo(True, RootStatus.RUNNING, running))
        return v if isinstance(prop, ast.Never) else not v

    involved = sorted(by_op)
    idle = unstarted(ctx)
    if any(k in idle for k in involved):
        return "it speaks of an operand whose phase never starts"
    comps: list[Component] = []
    # per operand: valuation (the atoms that hold) -> its nearest running stable state
    nearest: list[dict[frozenset[str], int]] = []
    ended: list[bool] = []
    for k in involved:
        sub = operand_model(ctx.model, ctx.dec, ctx.dec.operands[k])
        lts = explore(sub, ctx.root, max_states=max_states)
        init = first_chain(lts)
        if not lts.complete or init is None:
            return f"operand {k + 1} alone does not explore completely"
        local = Local(sub, lts, init, ctx.dec.chain)
        comps.append(Component(local, Renaming({}, {}), ctx.model, ctx.comps[k].nest))
        atoms = by_op[k]
        best: dict[frozenset[str], int] = {}
        done = False
        for s, info in enumerate(lts.states):
            if not info.stable or local.dist(s) < 0:
                continue
            if info.root.ended:
                done = True
                continue
            val = frozenset(a for a in atoms if a in info.running)
            if val not in best or (local.dist(s), s) < (local.dist(best[val]), best[val]):
                best[val] = s
        nearest.append(best)
        ended.append(done or ctx.stoppable(k))  # stopped: nothing of it runs either
    sizes = [len(b) + 1 for b in nearest]
    total = 1
    for n in sizes:
        total *= n
    if total > MAX_TUPLES:
        return f"its operands have more than {MAX_TUPLES:,} combinations of what it reads"
    found: tuple[int, list[int]] | None = None
    for combo in product(*[[*b.items(), None] for b in nearest]):
        if not bad(frozenset().union(*(c[0] for c in combo if c is not None))):
            continue
        if any(c is None for c in combo):
            if all(e for c, e in zip(combo, ended, strict=True) if c is None):
                # the violating tuple has operands that ended or were stopped (nothing of them
                # runs): whether the root still runs there depends on the others
                return "it would be decided where an operand has ended while the others run"
            continue  # an operand that never ends is always in one of its running states
        if not all(together(ctx, a, b) for i, a in enumerate(involved) for b in involved[i + 1 :]):
            continue  # two phases of one sequence group: never at once
        states = [c[1] for c in combo if c is not None]
        d = sum(comp.local.dist(s) for comp, s in zip(comps, states, strict=True))
        # each operand reached after the run that starts its phase (shared runs once)
        d += levels_cost(ctx, (lv for k in involved for lv in ctx.tree.levels(k)))
        if found is None or (d, states) < found:
            found = (d, states)
    text = pat.show_property(prop)
    name = p.decl.name.name if p.decl.name is not None else text
    subject = f"{p.group}: {name}"
    spans = (p.decl.span,)
    if found is None:
        return make_result(CheckName.PROPERTY, Status.PASS, subject, f"`{text}` holds", spans=spans)
    what = "holds" if isinstance(prop, ast.Never) else "fails"
    steps = ctx.drive(list(zip(involved, found[1], strict=True)))
    assert steps is not None, "the operands' phases start"
    msg = f"`{text}` is violated: the witness reaches a configuration where it {what}"
    return make_result(CheckName.PROPERTY, Status.FAIL, subject, msg, steps, spans=spans)


def _one(ctx: Ctx, p: PropertyDecl, max_states: int, only: set[str] | None = None) -> CheckResult | str:
    """``p`` decided from ``ctx``'s operands, or why not; ``only``: for ``never``/``always``,
    the instances of ``F`` that ``ctx`` runs (the others, of other parts of a root ``;``,
    never run in its configurations: their atoms are false there)."""
    prop = p.decl.prop
    if isinstance(prop, (ast.Never, ast.Always)):
        paths = _paths(prop.formula, p.group) if only is None else only
    elif isinstance(prop, ast.Precedence):
        if ctx.tree.has_dis and any(e.kind is ast.EventKind.STOP for e in (prop.event, prop.after)):
            # a nest group's decision stops its losing side's instances: stops no local run has
            return "a `stop` event where a nest group's `#` decides (its stops are not its operands')"
        paths = {pat.event_label(e, p.group).instance for e in (prop.event, prop.after)}
    elif isinstance(prop, ast.Response):
        return "whether a run may stop or cycle without the response depends on every operand"
    else:
        return "a modal formula is checked on the flat LTS"
    k = _owner(ctx, paths)
    if k is None and isinstance(prop, (ast.Never, ast.Always)):
        return _across(ctx, p, paths, max_states)
    if k is None:
        return "it speaks of instances of several operands, or of a group above them"
    if k in unstarted(ctx):
        # its phase never starts: nothing of it runs in any configuration, no event of it
        if isinstance(prop, (ast.Never, ast.Always)):
            return _nothing_runs(ctx, p)
        return "its operand's phase never starts"
    model: Model = ctx.model
    sub = operand_model(model, ctx.dec, ctx.dec.operands[k])
    sub = replace(sub, properties=(p,))
    lts = explore(sub, ctx.root, max_states=max_states)
    init = first_chain(lts)
    if not lts.complete or init is None:
        return "its operand alone does not explore completely"
    if isinstance(prop, (ast.Never, ast.Always)):
        holds = pat.state_predicate(prop.formula, p.group)
        bad = holds if isinstance(prop, ast.Never) else (lambda st: not holds(st))
        if any(lts.states[s].root.ended and bad(lts.states[s]) for s in range(lts.n_states)):
            return "it would be decided where its operand has ended while the others run"
        if ctx.stoppable(k) and bad(StateInfo(True, RootStatus.RUNNING, frozenset())):
            return "it would be decided where its operand has not started or a `#` has stopped it"
    local = Local(sub, lts, init, ctx.dec.chain)
    comp = Component(local, Renaming({}, {}), model, ctx.comps[k].nest)
    (r,) = check_properties(sub, lts)
    if not r.steps:
        return r
    path = [s.transition for s in r.steps if s.transition is not None]
    # a state invariant's witness ends in a stable configuration: at the end of the first
    # chain, that is the whole flat first chain; an event's ends with the event
    steps = ctx.run(k, path, settle=not isinstance(prop, ast.Precedence), comp=comp)
    return replace(r, trace=tuple(s.label for s in steps), steps=tuple(steps))


def _nothing_runs(ctx: Ctx, p: PropertyDecl) -> CheckResult:
    """``never F`` / ``always F`` in a part of a root ``;`` that runs none of ``F``'s
    instances: every atom is false in each of its configurations, so ``F`` has one value
    there; violated, the witness ends at the part's first stable configuration (the head)."""
    prop = p.decl.prop
    assert isinstance(prop, (ast.Never, ast.Always))
    v = pat.state_predicate(prop.formula, p.group)(StateInfo(True, RootStatus.RUNNING, frozenset()))
    text = pat.show_property(prop)
    name = p.decl.name.name if p.decl.name is not None else text
    subject, spans = f"{p.group}: {name}", (p.decl.span,)
    if v != isinstance(prop, ast.Never):
        return make_result(CheckName.PROPERTY, Status.PASS, subject, f"`{text}` holds", spans=spans)
    what = "holds" if isinstance(prop, ast.Never) else "fails"
    msg = f"`{text}` is violated: the witness reaches a configuration where it {what}"
    return make_result(CheckName.PROPERTY, Status.FAIL, subject, msg, list(ctx.head), spans=spans)


def _in_parts(
    ctxs: list[Ctx], phases: tuple[Decomposition, ...], p: PropertyDecl, max_states: int
) -> CheckResult | str:
    """``p`` of a root ``P1 ; … ; Pm`` (``:``, ``:;``) from its reached parts ``ctxs``."""
    prop = p.decl.prop
    if isinstance(prop, (ast.Never, ast.Always)):
        paths = _paths(prop.formula, p.group)
        every = {c for ph in phases for op in ph.operands for c in op.children}
        if not all(any(q == c or q.startswith(c + ".") for c in every) for q in paths):
            return "it speaks of a group above the operands"
        # the flat stable configurations are each reached part's, with nothing of the other
        # parts running: violated iff in some part, the nearest violation the nearest part's
        found: list[CheckResult] = []
        for x in ctxs:
            mine = {q for q in paths if _operand_of(x, q) is not None}
            got = _one(x, p, max_states, mine) if mine else _nothing_runs(x, p)
            if isinstance(got, str):
                return got
            found.append(got)
        fails = [r for r in found if r.status is Status.FAIL]
        return min(fails, key=lambda r: len(r.trace)) if fails else found[0]
    if isinstance(prop, ast.Precedence):
        # both events of one operand of one part: no other part does either, and (`:;`)
        # a later round of that part repeats a round-one run
        paths = {pat.event_label(e, p.group).instance for e in (prop.event, prop.after)}
        for x in ctxs:
            if _owner(x, paths) is not None:
                return _one(x, p, max_states)
        return "its events lie in several operands or parts, in a part never reached, or above them"
    return _one(ctxs[0], p, max_states)  # the reason it does not decompose


def compose_part_properties(
    ctxs: list[Ctx], phases: tuple[Decomposition, ...], max_states: int
) -> list[CheckResult] | str:
    """Every user property of a root ``;`` / ``:`` / ``:;`` with parts ``phases`` (``ctxs``:
    those reached) decided part by part, or why not (docs/compositional.md, "Properties")."""
    model, root = ctxs[0].model, ctxs[0].root
    below = set(model.descendants(root))
    out: list[CheckResult] = []
    for p in model.properties:
        if p.group not in below or isinstance(p.decl.prop, ast.RunsForever):
            continue
        got = _in_parts(ctxs, phases, p, max_states)
        if isinstance(got, str):
            name = p.decl.name.name if p.decl.name is not None else pat.show_property(p.decl.prop)
            return f"property `{p.group}: {name}`: {got}"
        out.append(got)
    return out


def compose_properties(ctx: Ctx, max_states: int) -> list[CheckResult] | str:
    """Every user property of ``ctx``'s root decided from one operand, or why not (the first
    property that does not decompose: then the flat engine decides them all)."""
    below = set(ctx.model.descendants(ctx.root))
    out: list[CheckResult] = []
    for p in ctx.model.properties:
        if p.group not in below or isinstance(p.decl.prop, ast.RunsForever):
            continue
        got = _one(ctx, p, max_states)
        if isinstance(got, str):
            name = p.decl.name.name if p.decl.name is not None else pat.show_property(p.decl.prop)
            return f"property `{p.group}: {name}`: {got}"
        out.append(got)
    return out
