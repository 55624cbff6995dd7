"""The formula parser: precedence, located errors, and print/parse round trips."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from semantics.formula import syntax as s
from semantics.formula.parse import FormulaError, Origin, parse_formula
from semantics.span import Span
from tests.verifier.verifier_support import formulas


def test_precedence_and_associativity() -> None:
    f = parse_formula("[true*] !running(a) || running(b) && stable => final")
    # `=>` loosest, then `||`, then `&&`; modalities and `!` bind tightest
    assert isinstance(f, s.FImplies)
    assert isinstance(f.left, s.FOr) and isinstance(f.left.right, s.FAnd)
    assert isinstance(f.left.left, s.FBox) and isinstance(f.left.left.operand, s.FNot)
    assert f.right == s.FFinal()
    g = parse_formula("stable => final => true")
    assert isinstance(g, s.FImplies) and isinstance(g.right, s.FImplies)  # right associative


def test_fixpoint_body_extends_to_the_right() -> None:
    f = parse_formula("mu X. [!done(a)] X && <true> true")
    assert isinstance(f, s.FMu) and isinstance(f.body, s.FAnd)
    g = parse_formula("[true* . done(x)] mu X. <true>true && [!start(y)] X")
    assert isinstance(g, s.FBox) and isinstance(g.operand, s.FMu)


def test_regular_formulas() -> None:
    f = parse_formula("<done(*) | start(main.*)+ . !tau*> final")
    assert isinstance(f, s.FDiamond)
    r = f.regex
    assert isinstance(r, s.RAlt)
    assert r.left == s.RAct(s.ALabel("done", "*"))
    assert isinstance(r.right, s.RSeq)
    assert r.right.left == s.RPlus(s.RAct(s.ALabel("start", "main.*")))
    assert r.right.right == s.RStar(s.RAct(s.ANot(s.ATau())))
    g = parse_formula("[!(done(a) || fail(a)) && !tau] false")
    assert isinstance(g, s.FBox) and isinstance(g.regex, s.RAct) and isinstance(g.regex.action, s.AAnd)


@pytest.mark.parametrize(
    ("text", "message", "column"),
    [
        ("[true* . ] false", "unexpected `]`", 10),
        ("running(a) $ b", "unexpected character '$'", 12),
        ("[true*] running(a) &&", "ends too early", 22),
        ("[!(done(a) . done(b))] false", "`!` applies to actions", 4),
        ("mu X. !X", "occurs under a negation", 8),
        ("[true*] Y", "`Y` is not bound", 9),
        ("running(a) => (X)", "`X` is not bound", 16),
        ("   ", "the formula is empty", 1),
    ],
)
def test_errors_are_located(text: str, message: str, column: int) -> None:
    with pytest.raises(FormulaError) as info:
        parse_formula(text)
    assert message in info.value.message
    assert info.value.span.line == 1 and info.value.span.column == column


def test_errors_point_into_the_spec_file() -> None:
    with pytest.raises(FormulaError) as info:
        parse_formula("[true*] running(a) &&& stable", Origin("door.dca", 12, 20))
    assert info.value.span == Span("door.dca", 12, 41, 12, 42)
    with pytest.raises(FormulaError) as info:
        parse_formula("[true*]\n  running(a) $", Origin("door.dca", 12, 20))
    assert (info.value.span.line, info.value.span.column) == (13, 14)


@settings(max_examples=200, deadline=None)
@given(formulas())
def test_show_then_parse_is_the_identity(f: s.Formula) -> None:
    assert parse_formula(s.show(f)) == f
