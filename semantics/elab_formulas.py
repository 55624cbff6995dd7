"""Elaboration of ``formula "…"`` properties: parsed once per declaration, resolved per instance.

Contract:

* :func:`parse_property_formula` reads the text of one ``formula "…"`` (type level, so a
  group type instantiated many times reports a syntax error once): the formula, or an
  ``E0212`` diagnostic located in the spec (the formula's positions are offset to the
  string's place in its file).
* :func:`resolve_formulas` gives each property of a group *instance* its absolute formula
  (:func:`semantics.formula.paths.resolve`) and reports ``E0210`` for a pattern that
  matches no instance of the model, once per place in the source.

So every command that elaborates a spec (``dca-check``, ``dca-gen``, ``dca run``) rejects
the same bad formula with the same located code, and the checks trust
:attr:`semantics.model.PropertyDecl.formula`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from semantics.diagnostics import Diagnostic, error
from semantics.formula.parse import FormulaError, Origin, parse_formula
from semantics.formula.paths import pattern_regex, patterns_of, resolve
from semantics.formula.syntax import Formula as LogicFormula
from semantics.model import PropertyDecl
from semantics.span import Span
from semantics.syntax import Formula

__all__ = ["parse_property_formula", "resolve_formulas"]


def parse_property_formula(prop: Formula) -> LogicFormula | Diagnostic:
    """The formula written in ``prop``, its patterns still relative; or an E0212 diagnostic."""
    sp = prop.text.span
    origin = Origin(sp.file, sp.line, sp.column + 1)  # just after the opening quote
    try:
        return parse_formula(prop.text.value, origin)
    except FormulaError as e:
        return error("E0212", e.message, e.span, e.hint)


def resolve_formulas(
    props: Iterable[PropertyDecl],
    parsed: Mapping[int, LogicFormula],
    instances: Iterable[str],
) -> tuple[list[PropertyDecl], list[Diagnostic]]:
    """``props`` with :attr:`PropertyDecl.formula` set for every ``formula "…"`` property.

    ``parsed`` maps ``id(decl)`` of each formula property's :class:`NamedProperty` to its
    relative formula (:func:`parse_property_formula`); ``instances`` are the paths of
    every instance of the model. A pattern that matches none of them is ``E0210``.
    """
    names = list(instances)
    out: list[PropertyDecl] = []
    diags: list[Diagnostic] = []
    reported: set[Span] = set()
    for p in props:
        relative = parsed.get(id(p.decl))
        if relative is None:
            out.append(p)
            continue
        f = resolve(relative, p.group, p.group.split(".")[0])
        for pattern, node in patterns_of(f):
            rx = pattern_regex(pattern)
            if not any(rx.fullmatch(n) for n in names) and node.span not in reported:
                reported.add(node.span)
                diags.append(
                    error(
                        "E0210",
                        f"`{pattern}` names no instance of the spec",
                        node.span,
                        f"paths are relative to `{p.group}`; write e.g. `{p.group}.…` in full, or use `*`",
                    )
                )
        out.append(PropertyDecl(p.group, p.decl, f))
    return out, diags
