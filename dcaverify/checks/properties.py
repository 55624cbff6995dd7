"""User properties: the ``properties`` sections of a spec, checked on the LTS.

Each property of a group below the root gives one result (``subject``: its name, or
its text when unnamed):

* ``never F`` / ``always F`` — ``fail`` with the shortest trace to a reachable stable
  configuration, root not ended, where F holds (resp. fails);
* ``E2 only after E1`` — ``fail`` with the shortest trace that does E2 before any E1;
* ``after E1 eventually E2`` — under weak fairness; ``fail`` with the shortest trace that
  does E1 and then, without E2, reaches a dead end, a quiescent configuration (nothing has
  to happen), or a fair cycle (a lasso);
* ``formula "…"`` — the formula that elaboration parsed, validated and made absolute
  (:attr:`semantics.model.PropertyDecl.formula`; a formula that does not parse or names
  no instance is a located front-end error, E0212 / E0210, so it never reaches a check);
  ``fail`` with the counterexample of :func:`dcaverify.logic.checker.counterexample_run`
  (possibly empty: then the message says that no single finite trace shows it).

The pattern checks are the direct algorithms of :mod:`dcaverify.logic.patterns`; their
translations into the logic agree with them (tested). On a partial LTS a violation found
is real (``fail``); "holds" becomes ``warn`` (partial), and formulas always ``warn``.
"""

from __future__ import annotations

from dcaverify.checks.outcome import PARTIAL, result
from dcaverify.graph.fairness import fair_events
from dcaverify.logic import patterns as pat
from dcaverify.logic.checker import ModelChecker, counterexample_run
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness
from semantics import syntax as ast
from semantics.lts import Lts
from semantics.model import Model, PropertyDecl

__all__ = ["check_properties"]


def _subject(p: PropertyDecl) -> str:
    name = p.decl.name.name if p.decl.name is not None else pat.show_property(p.decl.prop)
    return f"{p.group}: {name}"


def check_properties(model: Model, lts: Lts) -> list[CheckResult]:
    """Every property of a group below ``lts.root``; none declared: no result."""
    below = set(model.descendants(lts.root))
    results: list[CheckResult] = []
    for p in model.properties:
        if p.group in below and not isinstance(p.decl.prop, ast.RunsForever):
            results.append(_check_one(model, lts, p))
    return results


def _check_one(model: Model, lts: Lts, p: PropertyDecl) -> CheckResult:
    prop = p.decl.prop
    subject = _subject(p)
    where = [p.decl.span]
    text = pat.show_property(prop)

    def verdict(witness: Witness | None, broken: str, holds: str) -> CheckResult:
        if witness is not None:
            return result(model, lts, CheckName.PROPERTY, Status.FAIL, subject, broken, witness, where)
        if not lts.complete:
            return result(
                model,
                lts,
                CheckName.PROPERTY,
                Status.WARN,
                subject,
                f"{PARTIAL}: {holds} in the explored part",
                None,
                where,
                partial=True,
            )
        return result(model, lts, CheckName.PROPERTY, Status.PASS, subject, holds, None, where)

    if isinstance(prop, ast.Never):
        bad = pat.state_predicate(prop.formula, p.group)
        w = pat.check_state_invariant(lts, bad)
        return verdict(
            w, f"`{text}` is violated: the witness reaches a configuration where it holds", f"`{text}` holds"
        )
    if isinstance(prop, ast.Always):
        good = pat.state_predicate(prop.formula, p.group)
        w = pat.check_state_invariant(lts, lambda st: not good(st))
        return verdict(
            w, f"`{text}` is violated: the witness reaches a configuration where it fails", f"`{text}` holds"
        )
    if isinstance(prop, ast.Precedence):
        ev, after = pat.event_label(prop.event, p.group), pat.event_label(prop.after, p.group)
        w = pat.check_precedence(lts, ev, after)
        return verdict(w, f"`{text}` is violated: `{ev}` happens before any `{after}`", f"`{text}` holds")
    if isinstance(prop, ast.Response):
        trig, resp = pat.event_label(prop.trigger, p.group), pat.event_label(prop.response, p.group)
        w = pat.check_response(lts, trig, resp, fair_events(model, lts.root))
        how = ""
        if w is not None:
            end = lts.transitions[w.path[-1]].dst if w.path else lts.initial
            if w.cycle:
                how = "the run then repeats the cycle for ever without it"
            elif lts.states[end].root.ended:
                how = f"`{lts.root}` then ends without it"
            elif not lts.out[end]:
                how = "then nothing more can happen"
            else:
                how = "then no controller that `terminates` can end, so the run may wait there for ever"
        return verdict(
            w,
            f"`{text}` is violated: after `{trig}`, `{resp}` need not come: {how}",
            f"`{text}` holds (under weak fairness)",
        )
    assert isinstance(prop, ast.Formula)
    f = p.formula
    if f is None:  # elaboration sets it for every formula property
        raise ValueError(f"property `{subject}`: the model carries no parsed formula (not elaborated?)")
    mc = ModelChecker(lts)
    if mc.holds(f):
        if not lts.complete:
            return result(
                model,
                lts,
                CheckName.PROPERTY,
                Status.WARN,
                subject,
                f"{PARTIAL}: the formula holds on the explored part",
                None,
                where,
                partial=True,
            )
        return result(model, lts, CheckName.PROPERTY, Status.PASS, subject, "the formula holds", None, where)
    path, cycle_start = counterexample_run(mc, f)
    msg = "the formula does not hold"
    if cycle_start is not None:
        msg += ": on the witness's run, repeating its cycle for ever, it is never satisfied"
    elif path:
        msg += ": the witness leads to where it breaks"
    else:
        msg += " in the initial state (no single trace shows why)"
    status = Status.FAIL if lts.complete else Status.WARN
    if not lts.complete:
        msg = f"{PARTIAL}: {msg}"
    cut = len(path) if cycle_start is None else cycle_start
    witness = Witness(tuple(path[:cut]), tuple(path[cut:]))
    partial = not lts.complete
    return result(model, lts, CheckName.PROPERTY, status, subject, msg, witness, where, partial=partial)
