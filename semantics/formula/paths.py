"""Instance patterns in formulas: made absolute, listed, and matched against instance paths.

An instance pattern in a ``formula "…"`` property is relative to the group that declares
the property, like the paths of the other property patterns, except that a pattern
starting with the root's name (``main`` or ``main.…``) is absolute. ``*`` matches any
characters, dots included (``done(*)`` is any ``done`` below the group).

Elaboration resolves every formula with :func:`resolve` for each instance of the
declaring group and rejects a pattern that matches no instance (E0210); the model
carries the resolved formula, so the checker never resolves or validates again.
"""

from __future__ import annotations

import re

from semantics.formula import syntax as s

__all__ = ["pattern_regex", "patterns_of", "resolve", "resolve_pattern"]


def resolve_pattern(pattern: str, group: str, root: str) -> str:
    """The absolute pattern of ``pattern`` written in group ``group`` below ``root``."""
    if pattern == root or pattern.startswith(root + "."):
        return pattern
    return f"{group}.{pattern}"


def pattern_regex(pattern: str) -> re.Pattern[str]:
    """The regular expression of an instance pattern: ``*`` matches any characters."""
    return re.compile("".join(".*" if ch == "*" else re.escape(ch) for ch in pattern))


def _resolve_action(a: s.Action, group: str, root: str) -> s.Action:
    if isinstance(a, s.ALabel):
        return s.ALabel(a.kind, resolve_pattern(a.pattern, group, root), a.span)
    if isinstance(a, s.ANot):
        return s.ANot(_resolve_action(a.operand, group, root), a.span)
    if isinstance(a, s.AAnd):
        return s.AAnd(_resolve_action(a.left, group, root), _resolve_action(a.right, group, root), a.span)
    if isinstance(a, s.AOr):
        return s.AOr(_resolve_action(a.left, group, root), _resolve_action(a.right, group, root), a.span)
    return a


def _resolve_regex(r: s.Regex, group: str, root: str) -> s.Regex:
    if isinstance(r, s.RAct):
        return s.RAct(_resolve_action(r.action, group, root), r.span)
    if isinstance(r, s.RSeq):
        return s.RSeq(_resolve_regex(r.left, group, root), _resolve_regex(r.right, group, root), r.span)
    if isinstance(r, s.RAlt):
        return s.RAlt(_resolve_regex(r.left, group, root), _resolve_regex(r.right, group, root), r.span)
    if isinstance(r, s.RStar):
        return s.RStar(_resolve_regex(r.operand, group, root), r.span)
    return s.RPlus(_resolve_regex(r.operand, group, root), r.span)


def resolve(f: s.Formula, group: str, root: str) -> s.Formula:
    """``f`` with every instance pattern made absolute (spans kept)."""
    if isinstance(f, s.FRunning):
        return s.FRunning(resolve_pattern(f.pattern, group, root), f.span)
    if isinstance(f, s.FNot):
        return s.FNot(resolve(f.operand, group, root), f.span)
    if isinstance(f, (s.FAnd, s.FOr, s.FImplies)):
        return type(f)(resolve(f.left, group, root), resolve(f.right, group, root), f.span)
    if isinstance(f, (s.FBox, s.FDiamond)):
        return type(f)(_resolve_regex(f.regex, group, root), resolve(f.operand, group, root), f.span)
    if isinstance(f, (s.FMu, s.FNu)):
        return type(f)(f.var, resolve(f.body, group, root), f.span)
    return f


def patterns_of(f: s.Formula) -> list[tuple[str, s.FRunning | s.ALabel]]:
    """Every instance pattern in ``f`` with the node that holds it, left to right."""
    out: list[tuple[str, s.FRunning | s.ALabel]] = []

    def act(a: s.Action) -> None:
        if isinstance(a, s.ALabel):
            out.append((a.pattern, a))
        elif isinstance(a, s.ANot):
            act(a.operand)
        elif isinstance(a, (s.AAnd, s.AOr)):
            act(a.left)
            act(a.right)

    def rx(r: s.Regex) -> None:
        if isinstance(r, s.RAct):
            act(r.action)
        elif isinstance(r, (s.RSeq, s.RAlt)):
            rx(r.left)
            rx(r.right)
        else:
            rx(r.operand)

    def walk(g: s.Formula) -> None:
        if isinstance(g, s.FRunning):
            out.append((g.pattern, g))
        elif isinstance(g, s.FNot):
            walk(g.operand)
        elif isinstance(g, (s.FAnd, s.FOr, s.FImplies)):
            walk(g.left)
            walk(g.right)
        elif isinstance(g, (s.FBox, s.FDiamond)):
            rx(g.regex)
            walk(g.operand)
        elif isinstance(g, (s.FMu, s.FNu)):
            walk(g.body)

    walk(f)
    return out
