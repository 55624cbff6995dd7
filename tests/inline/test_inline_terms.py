"""Inline terms (semantics/inline.py): the suffix notation, its located errors, and every
command that takes a spec taking a term instead (dca-check, show, prove, equiv)."""

from __future__ import annotations

import pytest

from dcaverify.equiv import Behaviours, load
from semantics.diagnostics import render
from semantics.inline import load_inline, parse_inline
from semantics.syntax import Termination
from tests.teach.teach_helpers import dca


def test_suffixes_give_each_name_its_behaviour() -> None:
    inline, diags = parse_inline("a , b? ; c~! # d!<x , e>x")
    assert inline is not None and not diags
    got = {c.name: (c.termination, c.may_fail, c.needs, c.feeds) for c in inline.controllers}
    assert got == {
        "a": (Termination.TERMINATES, False, (), ()),
        "b": (Termination.MAY_TERMINATE, False, (), ()),
        "c": (Termination.RUNS_FOREVER, True, (), ()),
        "d": (Termination.TERMINATES, True, ("x",), ()),
        "e": (Termination.TERMINATES, False, (), ("x",)),
    }
    assert [c.suffix for c in inline.controllers] == ["", "?", "~!", "!<x", ">x"]


def test_options_combine_with_suffixes_and_clashes_are_located() -> None:
    inline, _ = parse_inline("a ; b!", options=Behaviours(may_terminate=frozenset({"a"})))
    assert inline is not None and inline.controllers[0].termination is Termination.MAY_TERMINATE
    inline, diags = parse_inline("a? ; a~")
    assert inline is None
    text = render(diags[0], lambda _f: "a? ; a~")
    assert "<term>:1:7" in text and "two termination clauses" in text
    _, diags = parse_inline("a~", options=Behaviours(terminates=frozenset({"a"})))
    assert diags and diags[0].code == "E0208"


def test_syntax_errors_point_into_the_term_as_written() -> None:
    r = load_inline("a? , (b!")
    assert r.model is None
    (d,) = r.errors
    assert (d.span.file, d.span.line, d.span.column) == ("<term>", 1, 8)
    r = load_inline("a , zz[q]")
    assert r.model is None and r.errors[0].span.column == 8 and r.errors[0].span.file == "<term>"


def test_positions_of_the_model_are_in_the_term_even_after_inserted_sets() -> None:
    r = load_inline("b>x ; a<x , c")
    assert r.model is not None
    cols = sorted(p.span.column for p in r.model.positions if p.text in ("a", "c", "b[x]"))
    assert cols == [1, 7, 13]
    assert {p.span.file for p in r.model.positions} == {"<term>"}


def test_data_flow_suffixes_make_and_avoid_a_deadlock() -> None:
    code, out, _ = dca("check", "--term", "b>x ; a<x")
    assert code == 1 and "waits for input `x`" in out
    code, out, _ = dca("check", "a<x # b~>x")
    assert "✓ deadlock" in out, out


def test_dca_check_takes_a_positional_term_and_reports_errors_located() -> None:
    code, out, _ = dca("check", "a , b # c!")
    assert code == 0 and "0 failed" in out
    code, out, _ = dca("check", "a , (b")
    assert code == 2 and "<term>:1:7" in out
    code, _, err = dca("check", "a", "--term", "b")
    assert code == 2 and "not both" in err


def test_equiv_reads_the_same_suffixes() -> None:
    assert dca("equiv", "a! ; b", "a! : b")[0] == 1
    assert dca("equiv", "a ; b", "a : b")[0] == 0
    op = load("a~! # b", "A", Behaviours(), 10_000)
    assert "fail(a)" in op.generic.labels


def test_show_prints_the_tree_and_the_bracketed_form() -> None:
    code, out, _ = dca("show", "a , b? ; c # d!")
    assert code == 0
    assert "fully bracketed: a , (b ; (c # d))" in out
    assert "concurrent composition" in out and "(may terminate)" in out and "(terminates, may fail)" in out
    code, out, _ = dca("show", "--precedence")
    assert code == 0 and "a , b ; c # d : e  is  a , (b ; (c # (d : e)))" in out
    assert dca("show", "a , (b")[0] == 2


@pytest.mark.parametrize(
    ("formula", "term", "code", "needle"),
    [
        ("never running(a) && running(b)", "a , b", 1, "3. start(b)"),
        ("never running(a) && running(b)", "a ; b", 0, "holds"),
        ("after start(a) eventually done(b)", "a , b", 0, "holds"),
        ("after start(a) eventually done(b)", "a , b?", 1, "witness"),
        ("start(b) only after done(a)", "a ; b", 0, "holds"),
        ("start(b) only after done(a)", "a , b", 1, "start(b)"),
        ("[true*] [fail(a)] false", "a ; b", 0, "holds"),
        ("[true*] [fail(a)] false", "a! ; b", 1, "fail(a)"),
    ],
)
def test_prove_on_terms(formula: str, term: str, code: int, needle: str) -> None:
    got, out, err = dca("prove", formula, term)
    assert got == code, out + err
    assert needle in out


def test_prove_on_an_aut_file_and_bad_input(tmp_path: object) -> None:
    from pathlib import Path

    aut = Path(str(tmp_path)) / "x.aut"
    assert dca("minimise", "a ; b!", "-o", str(aut))[0] == 0
    assert dca("prove", "<true* . fail(b)> true", str(aut))[0] == 0
    code, out, _ = dca("prove", "[true*] [fail(b)] false", str(aut))
    assert code == 1 and "fail(b)" in out
    code, _, err = dca("prove", "never running(a)", str(aut))
    assert code == 2 and "only formulas" in err
    code, _, err = dca("prove", "never running(zz)", "a")
    assert code == 2 and "<formula>:1:15" in err
    code, _, err = dca("prove", "[true*] <don(a)> true", "a")
    assert code == 2 and "E0212" in err
