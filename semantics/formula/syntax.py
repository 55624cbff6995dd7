"""The logic of ``formula "…"`` properties: a regular, action-based modal μ-calculus over the §3 labels.

Three layers, as in mCRL2's formulas (Groote & Mousavi, *Modeling and Analysis of
Communicating Systems*, ch. 6):

* **action formulas** (:data:`Action`) denote sets of labels: ``true``, ``false``, ``tau``,
  ``start(p)`` / ``stop(p)`` / ``done(p)`` / ``fail(p)`` where ``p`` is an instance pattern
  (``*`` matches any characters, dots included), ``!a``, ``a && b``, ``a || b``;
* **regular formulas** (:data:`Regex`) denote sets of label sequences: an action, ``R . S``
  (sequence), ``R | S`` (choice), ``R*`` (zero or more), ``R+`` (one or more);
* **state formulas** (:data:`Formula`) denote sets of states: ``true``, ``false``, ``!f``,
  ``f && g``, ``f || g``, ``f => g``, ``[R] f`` (every R-path ends in f), ``<R> f`` (some
  R-path ends in f), ``mu X. f`` / ``nu X. f`` (least / greatest fixpoint), ``X``, and the
  state predicates ``running(p)`` (an instance matching p runs), ``stable`` (a stable
  configuration, no reaction pending) and ``final`` (the root has ended).

Nodes are frozen; spans (positions in the formula's source) are excluded from equality.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from semantics.span import Span

__all__ = [
    "AAnd",
    "AFalse",
    "ALabel",
    "ANot",
    "AOr",
    "ATau",
    "ATrue",
    "Action",
    "FAnd",
    "FBox",
    "FDiamond",
    "FFalse",
    "FFinal",
    "FImplies",
    "FMu",
    "FNot",
    "FNu",
    "FOr",
    "FRunning",
    "FStable",
    "FTrue",
    "FVar",
    "Formula",
    "RAct",
    "RAlt",
    "RPlus",
    "RSeq",
    "RStar",
    "Regex",
    "show",
    "show_action",
    "show_regex",
]

_NOWHERE = Span.unknown("<formula>")


# ------------------------------------------------------------------ actions
@dataclass(frozen=True)
class ATrue:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class AFalse:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class ATau:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class ALabel:
    """``kind(pattern)``; ``kind`` is one of ``start stop done fail``."""

    kind: str
    pattern: str
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class ANot:
    operand: Action
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class AAnd:
    left: Action
    right: Action
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class AOr:
    left: Action
    right: Action
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


Action = ATrue | AFalse | ATau | ALabel | ANot | AAnd | AOr


# ------------------------------------------------------------------ regular formulas
@dataclass(frozen=True)
class RAct:
    action: Action
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class RSeq:
    left: Regex
    right: Regex
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class RAlt:
    left: Regex
    right: Regex
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class RStar:
    operand: Regex
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class RPlus:
    operand: Regex
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


Regex = RAct | RSeq | RAlt | RStar | RPlus


# ------------------------------------------------------------------ state formulas
@dataclass(frozen=True)
class FTrue:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FFalse:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FRunning:
    pattern: str
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FStable:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FFinal:
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FVar:
    name: str
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FNot:
    operand: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FAnd:
    left: Formula
    right: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FOr:
    left: Formula
    right: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FImplies:
    left: Formula
    right: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FBox:
    regex: Regex
    operand: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FDiamond:
    regex: Regex
    operand: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FMu:
    var: str
    body: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


@dataclass(frozen=True)
class FNu:
    var: str
    body: Formula
    span: Span = field(default=_NOWHERE, compare=False, hash=False, repr=False)


Formula = (
    FTrue
    | FFalse
    | FRunning
    | FStable
    | FFinal
    | FVar
    | FNot
    | FAnd
    | FOr
    | FImplies
    | FBox
    | FDiamond
    | FMu
    | FNu
)


# ------------------------------------------------------------------ printing
def show_action(a: Action) -> str:
    if isinstance(a, ATrue):
        return "true"
    if isinstance(a, AFalse):
        return "false"
    if isinstance(a, ATau):
        return "tau"
    if isinstance(a, ALabel):
        return f"{a.kind}({a.pattern})"
    if isinstance(a, ANot):
        return f"!{show_action(a.operand)}"
    if isinstance(a, AAnd):
        return f"({show_action(a.left)} && {show_action(a.right)})"
    return f"({show_action(a.left)} || {show_action(a.right)})"


def show_regex(r: Regex) -> str:
    if isinstance(r, RAct):
        return show_action(r.action)
    if isinstance(r, RSeq):
        return f"({show_regex(r.left)} . {show_regex(r.right)})"
    if isinstance(r, RAlt):
        return f"({show_regex(r.left)} | {show_regex(r.right)})"
    if isinstance(r, RStar):
        return f"{_atomic_regex(r.operand)}*"
    return f"{_atomic_regex(r.operand)}+"


def _atomic_regex(r: Regex) -> str:
    s = show_regex(r)
    simple = isinstance(r, RAct) and isinstance(r.action, (ATrue, AFalse, ATau, ALabel))
    return s if simple else f"({s})"


def show(f: Formula) -> str:
    """A fully parenthesised text of ``f`` that :func:`semantics.formula.parse.parse_formula` reads back."""
    if isinstance(f, FTrue):
        return "true"
    if isinstance(f, FFalse):
        return "false"
    if isinstance(f, FRunning):
        return f"running({f.pattern})"
    if isinstance(f, FStable):
        return "stable"
    if isinstance(f, FFinal):
        return "final"
    if isinstance(f, FVar):
        return f.name
    if isinstance(f, FNot):
        return f"!({show(f.operand)})"
    if isinstance(f, FAnd):
        return f"({show(f.left)} && {show(f.right)})"
    if isinstance(f, FOr):
        return f"({show(f.left)} || {show(f.right)})"
    if isinstance(f, FImplies):
        return f"({show(f.left)} => {show(f.right)})"
    if isinstance(f, FBox):
        return f"[{show_regex(f.regex)}]({show(f.operand)})"
    if isinstance(f, FDiamond):
        return f"<{show_regex(f.regex)}>({show(f.operand)})"
    if isinstance(f, FMu):
        return f"(mu {f.var}. {show(f.body)})"
    return f"(nu {f.var}. {show(f.body)})"
