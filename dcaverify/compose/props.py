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
``after E1 eventually E2`` (whether a run may stop or cycle without ``E2`` depends on what
every operand can still do) and ``formula "…"`` (any modal formula) are left to the flat
engine, and so is a property that speaks of two operands, or of a group above them; the
reason is returned and shown in the JSON's ``note``.
"""

from __future__ import annotations

from dataclasses import replace

from dcaverify.checks.properties import check_properties
from dcaverify.logic import patterns as pat
from dcaverify.verdict import CheckResult
from semantics import syntax as ast
from semantics.explore import explore
from semantics.model import Model, PropertyDecl

from .context import Ctx
from .local import Component, Local, first_chain
from .structure import Renaming, operand_model

__all__ = ["compose_properties"]


def _paths(f: ast.StateFormula, group: str) -> set[str]:
    if isinstance(f, ast.Running):
        return {".".join((group, *(i.name for i in f.path.parts)))}
    if isinstance(f, ast.Not):
        return _paths(f.operand, group)
    return _paths(f.left, group) | _paths(f.right, group)


def _owner(ctx: Ctx, paths: set[str]) -> int | None:
    """The operand whose instances include every one of ``paths`` (``None``: no one operand)."""
    found: set[int] = set()
    for path in paths:
        k = next(
            (
                k
                for k, op in enumerate(ctx.dec.operands)
                if any(path == c or path.startswith(c + ".") for c in op.children)
            ),
            None,
        )
        if k is None:
            return None
        found.add(k)
    return found.pop() if len(found) == 1 else None


def _one(ctx: Ctx, p: PropertyDecl, max_states: int) -> CheckResult | str:
    prop = p.decl.prop
    if isinstance(prop, (ast.Never, ast.Always)):
        paths = _paths(prop.formula, p.group)
    elif isinstance(prop, ast.Precedence):
        paths = {pat.event_label(e, p.group).instance for e in (prop.event, prop.after)}
    elif isinstance(prop, ast.Response):
        return "whether a run may stop or cycle without the response depends on every operand"
    else:
        return "a modal formula is checked on the flat LTS"
    k = _owner(ctx, paths)
    if k is None:
        return "it speaks of instances of several operands, or of a group above them"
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
