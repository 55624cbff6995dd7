"""Error recovery: every syntax error of a file in one run, no cascades, capped at 20 plus a
note "and N more"; the first error is always the one a single-error parse reports."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcacli import main
from semantics.diagnostics import Diagnostic, Severity, render
from semantics.frontend import load_text
from semantics.parse import MAX_SYNTAX_ERRORS, parse, parse_term
from semantics.parse_lalr import fast_driver
from semantics.parse_lexer import STATE
from semantics.parse_recover import recover

CORPUS = Path(__file__).resolve().parents[1] / "corpus" / "parse"
FAIL = sorted((CORPUS / "should_fail").glob("*.dca"))
VALID = [p.read_text(encoding="utf-8") for p in sorted((CORPUS / "should_pass").glob("*.dca"))]

GOOD = """process main(h) {
    instantiated_processes { a instof A(h); b instof B(h); }
    internal_event_actions { a ; b }
}
controller A(h) { inputs x; outputs y; }
"""


def where(diags: list[Diagnostic]) -> list[tuple[str, int, int]]:
    return [(d.code, d.span.line, d.span.column) for d in diags]


def errors_of(text: str) -> list[Diagnostic]:
    spec, diags = parse(text, "e.dca")
    assert spec is None and diags
    return diags


def test_errors_in_different_declarations_are_all_reported() -> None:
    text = (
        "process p() { instantiated_processes { a instof T(h) b instof T(h); } }\n"  # missing `;`
        "controller C() { inputs x y; }\n"  # missing `,`
        "process q( { }\n"  # missing `)`
        "import \"a.dca\"\n"  # missing `;`
        "process r() { internal_event_actions { a b } }\n"  # missing operator
    )
    assert where(errors_of(text)) == [
        ("E0101", 1, 54), ("E0101", 2, 27), ("E0101", 3, 12), ("E0101", 5, 1), ("E0101", 5, 42),
    ]


@pytest.mark.parametrize(
    ("old", "new", "line", "column"),
    [
        ("a instof A(h);", "a instof A(h); )", 2, 45),
        ("b instof B(h);", "b instof B(h) h;", 2, 59),
        ("a ; b", "a ; ; b", 3, 34),
        ("outputs y;", "outputs y; ;", 5, 40),
        ("inputs x;", "inputs x; $", 5, 29),
        ("controller A", "} controller A", 5, 1),
        ("process main", "; process main", 1, 1),
    ],
    ids=["paren-in-section", "name-in-declaration", "token-in-term", "token-in-controller", "bad-character",
         "brace-between-declarations", "semicolon-at-the-top"],
)
def test_a_single_stray_token_gives_exactly_one_error(old: str, new: str, line: int, column: int) -> None:
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    diags = errors_of(text)
    assert len(diags) == 1, [render(d, lambda _: text) for d in diags]
    assert (diags[0].span.line, diags[0].span.column) == (line, column)


def test_a_stray_token_does_not_hide_a_later_error() -> None:
    text = GOOD.replace("a instof A(h);", "a instof A(h); )").replace("inputs x;", "inputs x y;")
    assert where(errors_of(text)) == [("E0101", 2, 45), ("E0101", 5, 28)]


def test_an_unclosed_brace_at_the_end_is_the_last_error() -> None:
    text = ("process p() { internal_event_actions { a b } }\n"
            "process q() { instantiated_processes { a instof A();")
    diags = errors_of(text)
    assert where(diags) == [("E0101", 1, 42), ("E0102", 2, 53)]
    assert diags[1].hint is not None and "never closed" in diags[1].hint


def test_a_missing_closing_brace_before_the_next_process() -> None:
    text = "process p() { instantiated_processes { a instof A(); }\nprocess q() { host(h) x }\n"
    assert where(errors_of(text)) == [("E0101", 2, 1), ("E0101", 2, 23)]


def test_twenty_five_errors_give_twenty_and_a_note() -> None:
    text = "".join(f"controller C{i}() {{ inputs a b; }}\n" for i in range(25))
    diags = errors_of(text)
    assert len(diags) == MAX_SYNTAX_ERRORS + 1 == 21
    assert all(d.is_error and d.code == "E0101" for d in diags[:20])
    assert [d.span.line for d in diags[:20]] == list(range(1, 21))
    note = diags[20]
    assert note.severity is Severity.NOTE and note.code == "E0106"
    assert note.message == "and 5 more syntax errors" and note.span.line == 21


def test_twenty_one_errors_say_one_more() -> None:
    text = "".join(f"controller C{i}() {{ inputs a b; }}\n" for i in range(21))
    assert errors_of(text)[-1].message == "and 1 more syntax error"


def test_twenty_errors_have_no_note() -> None:
    text = "".join(f"controller C{i}() {{ inputs a b; }}\n" for i in range(20))
    diags = errors_of(text)
    assert len(diags) == 20 and all(d.is_error for d in diags)


def test_a_term_alone_recovers_too() -> None:
    term, diags = parse_term("a b ; c d")
    assert term is None and where(diags) == [("E0101", 1, 3), ("E0101", 1, 9)]


def test_bad_strings_are_read_as_strings() -> None:
    text = 'process a() { host("x\\q") }\nprocess b() { host("y) }\nprocess c() { host(h) x }\n'
    assert where(errors_of(text)) == [("E0103", 1, 22), ("E0104", 2, 20), ("E0101", 3, 23)]


def test_an_unterminated_comment_ends_the_run() -> None:
    text = "process a() { host(h) x }\n/* no end\nprocess b() { host(h) y }\n"
    assert where(errors_of(text)) == [("E0101", 1, 23), ("E0104", 2, 1)]


@pytest.mark.parametrize("path", FAIL, ids=lambda p: p.stem)
def test_recovery_describes_the_first_error_as_lark_does(path: Path) -> None:
    """The repairing parser's own report of the first error is word for word the one lark's
    loop gives (so later errors read like first ones)."""
    text = path.read_text(encoding="utf-8")
    _, diags = parse(text, str(path))
    STATE.file, STATE.text = str(path), text
    try:
        found, complete = recover(fast_driver(), text, str(path), "start")
    finally:
        STATE.text = ""
        STATE.parens.clear()
    assert complete and found and found[0] == diags[0]


def test_the_front_end_reports_all_and_does_not_elaborate() -> None:
    text = GOOD.replace("a ; b", "a b").replace("inputs x;", "inputs x y;")
    result = load_text(text, "e.dca")
    assert result.model is None
    assert where(list(result.diagnostics)) == [("E0101", 3, 32), ("E0101", 5, 28)]


def test_dca_check_prints_every_error_with_its_caret(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.dca"
    path.write_text(GOOD.replace("a ; b", "a b").replace("inputs x;", "inputs x y;"), encoding="utf-8")
    code = main.check_main([str(path)])
    out, err = capsys.readouterr()
    shown = out + err
    assert code == 2
    assert f"{path}:3:32: error[E0101]" in shown and f"{path}:5:28: error[E0101]" in shown
    assert len(re.findall(r"^\s*\|\s*\^", shown, re.M)) == 2


# ------------------------------------------------------------- fuzzing
#: A token of a valid spec, or a comment (skipped: what is inserted goes between tokens).
TOKEN = (r'"[^"\n]*"|//[^\n]*|/\*[\s\S]*?\*/|->|-?[0-9]+(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?'
         r"|[A-Za-z0-9_-]+|:;|\|\||&&|\S")
BAD_TOKENS = [")", "(", "}", "{", ";", ",", "->", "instof", "process", "controller", "x", "42", '"s"', "$",
              "|", "=", "[", "]"]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(VALID), st.integers(min_value=0), st.sampled_from(BAD_TOKENS))
def test_a_bad_token_in_a_valid_spec_is_found_at_or_after_it(text: str, where_: int, bad: str) -> None:
    """Inserting a token between two tokens of a valid spec: either it still parses, or at
    least one error is at or after the insertion (never before it), errors are in order and
    located, and nothing raises."""
    gaps = [m.end() for m in re.finditer(TOKEN, text) if not m.group().startswith("/")]
    pos = gaps[where_ % len(gaps)]
    mutated = text[:pos] + " " + bad + " " + text[pos:]
    spec, diags = parse(mutated, "m.dca")
    if spec is not None:
        assert diags == []
        return
    assert 1 <= len(diags) <= MAX_SYNTAX_ERRORS + 1 and diags[0].is_error
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    assert (diags[0].span.line, diags[0].span.column) >= (line, col + 1)
    places = [(d.span.line, d.span.column) for d in diags]
    assert places == sorted(places)
    lines = mutated.split("\n")
    for d in diags:
        assert d.code.startswith("E01") and d.message
        assert 1 <= d.span.line <= len(lines) and 1 <= d.span.column <= len(lines[d.span.line - 1]) + 1
