"""Distinguishing formulas in the verifier's μ-calculus, so that ``dca``'s own model checker
(:mod:`dcaverify.logic.checker`) can check them, and users can paste them into a spec's
``formula "…"`` property.

The translation of :mod:`dcaverify.bisim.formula`'s logic (De Nicola and Vaandrager's
branching modalities as least fixpoints):

* ``<a>φ``            → ``<a> φ``
* ``(ψ)<<a>>φ``       → ``mu X. ψ && (<a> φ || <tau> X)``   (for ``a = tau`` also ``|| φ``);
  ``<<a>>φ``          → ``<tau* . a> φ`` (``<tau*> φ`` for ``a = tau``)
* ``(ψ)<<diverge>>``  → ``nu X. ψ && <tau> X``

Labels must be §3 labels (``start(x)``, ``done(x)``, …, ``tau``): after renaming or in the
``unordered`` view they may not be, and then there is no translation (:func:`to_mucalculus`
returns ``None``).
"""

from __future__ import annotations

from itertools import count

from dcaverify.bisim.formula import BDia, Conj, Dia, Div, Formula, Neg, Tru
from dcaverify.bisim.generic import TAU
from semantics.formula import syntax as mu
from semantics.lts import Label, LabelKind

__all__ = ["to_mucalculus"]


def _action(label: str) -> mu.Action | None:
    try:
        parsed = Label.parse(label)
    except ValueError:
        return None
    if parsed.kind is LabelKind.TAU:
        return mu.ATau()
    if "*" in parsed.instance:
        return None  # a pattern character: the label would match more than itself
    return mu.ALabel(parsed.kind.value, parsed.instance)


def to_mucalculus(f: Formula) -> mu.Formula | None:
    """``f`` as a state formula of the verifier's logic, or ``None`` when a label is not a
    §3 label (see the module docstring)."""
    fresh = count(1)

    def go(g: Formula) -> mu.Formula | None:
        if isinstance(g, Tru):
            return mu.FTrue()
        if isinstance(g, Neg):
            inner = go(g.f)
            return None if inner is None else mu.FNot(inner)
        if isinstance(g, Conj):
            parts = [go(h) for h in g.fs]
            if any(p is None for p in parts):
                return None
            acc = parts[0]
            for p in parts[1:]:
                assert acc is not None and p is not None
                acc = mu.FAnd(acc, p)
            return acc
        if isinstance(g, Dia):
            act, post = _action(g.label), go(g.post)
            if act is None or post is None:
                return None
            return mu.FDiamond(mu.RAct(act), post)
        if isinstance(g, BDia):
            act, pre, post = _action(g.label), go(g.pre), go(g.post)
            if act is None or pre is None or post is None:
                return None
            if isinstance(pre, mu.FTrue):  # no condition on the way: a regular modality
                tau_star = mu.RStar(mu.RAct(mu.ATau()))
                path: mu.Regex = tau_star if g.label == TAU else mu.RSeq(tau_star, mu.RAct(act))
                return mu.FDiamond(path, post)
            var = f"X{next(fresh)}"
            step: mu.Formula = mu.FOr(
                mu.FDiamond(mu.RAct(act), post), mu.FDiamond(mu.RAct(mu.ATau()), mu.FVar(var))
            )
            if g.label == TAU:
                step = mu.FOr(post, step)
            return mu.FMu(var, _and(pre, step))
        if isinstance(g, Div):
            pre = go(g.pre)
            if pre is None:
                return None
            var = f"X{next(fresh)}"
            return mu.FNu(var, _and(pre, mu.FDiamond(mu.RAct(mu.ATau()), mu.FVar(var))))
        raise TypeError(f"not a formula: {g!r}")

    return go(f)


def _and(pre: mu.Formula, rest: mu.Formula) -> mu.Formula:
    return rest if isinstance(pre, mu.FTrue) else mu.FAnd(pre, rest)
