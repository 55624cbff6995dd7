"""Syntax errors: codes, places, messages in words and hints (the golden positions are in
``tests/corpus/parse/should_fail``; these tests pin the wording that matters)."""

from __future__ import annotations

import pytest

from semantics.diagnostics import Diagnostic
from semantics.parse import parse, parse_term


def first_error(text: str) -> Diagnostic:
    spec, diags = parse(text, "e.dca")
    assert spec is None
    assert len(diags) == 1 and diags[0].is_error
    return diags[0]


def in_main(body: str) -> str:
    insts = "instantiated_processes { a instof A(h); b instof B(h); }"
    return f"process main() {{\n    {insts}\n    {body}\n}}\n"


def test_missing_semicolon_names_the_declaration_and_the_found_token() -> None:
    d = first_error("process main() { instantiated_processes { a instof T(h) foo } }")
    assert d.code == "E0101"
    assert d.message == (
        "expected `;` after `a instof T(h)` in the declaration of instance `a` of process `main`, found `foo`"
    )
    assert (d.span.line, d.span.column, d.span.end_column) == (1, 57, 60)
    assert d.hint is not None and "`;`" in d.hint


def test_expected_tokens_are_the_ones_really_possible() -> None:
    # LALR state merging would also offer `)` here; it is filtered out.
    d = first_error(in_main("internal_event_actions { a b }"))
    assert "`)`" not in d.message
    assert d.message.startswith("expected an operator (`,` `;` `#` `:` `:;`), `[` or `}` after `a`")


def test_misspelt_instof_gets_a_did_you_mean() -> None:
    d = first_error("process main() { instantiated_processes { a instoff T(h); } }")
    assert d.hint == "did you mean `instof`?"
    assert "found `instoff`" in d.message


@pytest.mark.parametrize(
    ("word", "meant"),
    [
        ("internal_event_action", "internal_event_actions"),
        ("instantiated_process", "instantiated_processes"),
        ("internal-event_actions", "internal_event_actions"),
        ("externalio", "external_io"),
    ],
)
def test_misspelt_section_keywords(word: str, meant: str) -> None:
    d = first_error(f"process main() {{ {word} {{ }} }}")
    assert d.code == "E0101" and d.hint == f"did you mean `{meant}`?"


@pytest.mark.parametrize(("glued", "meant"), [("mayfail", "may fail"), ("runsforever", "runs forever"),
                                             ("may_terminate", "may terminate")])
def test_glued_two_word_clauses(glued: str, meant: str) -> None:
    d = first_error(f"controller C() {{ {glued}; }}")
    assert d.code == "E0101" and f"found `{glued}`" in d.message and d.hint == f"did you mean `{meant}`?"


def test_keyword_prefix_of_a_longer_word_is_not_split() -> None:
    # `inputsX` must not lex as `inputs` + `X`.
    d = first_error("controller C() { inputsX; }")
    assert "found `inputsX`" in d.message


@pytest.mark.parametrize("op", ["|", "&"])
def test_single_bar_or_ampersand_in_a_term(op: str) -> None:
    d = first_error(in_main(f"internal_event_actions {{ a {op} b }}"))
    assert d.code == "E0103" and d.hint is not None and "`,` (concurrent)" in d.hint


@pytest.mark.parametrize("op", ["||", "&&"])
def test_boolean_operators_in_a_term(op: str) -> None:
    d = first_error(in_main(f"internal_event_actions {{ a {op} b }}"))
    assert d.code == "E0101" and d.hint is not None and f"no `{op}`" in d.hint


def test_minus_for_an_arrow() -> None:
    d = first_error(in_main("internal_connections(a, l) { a, Out - b, In; }"))
    assert d.code == "E0103" and d.hint == "an arrow is written `->`"


def test_fat_arrow() -> None:
    d = first_error(in_main("internal_connections(a, l) { a, Out => b, In; }"))
    assert d.code == "E0101" and d.hint == "an arrow is written `->`"


def test_trailing_semicolon_in_a_term() -> None:
    d = first_error(in_main("internal_event_actions { a; b; }"))
    assert d.hint is not None and "remove the `;`" in d.hint


def test_end_of_file_names_the_unclosed_brace() -> None:
    d = first_error("process main() {\n    internal_event_actions { a }\n")
    assert d.code == "E0102"
    assert (d.span.line, d.span.column) == (2, 33)  # just after the last token
    assert d.hint == "the `{` at line 1, column 16 is never closed: add `}`"


def test_end_of_file_in_an_import() -> None:
    d = first_error('import "a.dca"')
    assert d.code == "E0102" and d.message == "unexpected end of file in the import: expected `;`"


def test_unterminated_string() -> None:
    d = first_error('process main() { host("abc) }')
    assert d.code == "E0104" and (d.span.line, d.span.column) == (1, 23)


def test_raw_newline_in_a_string() -> None:
    d = first_error('process main() { host("ab\ncd") }')
    assert d.code == "E0104" and d.span.line == 1


def test_unknown_escape() -> None:
    d = first_error(r'process main() { host("a\qc") }')
    assert d.code == "E0103" and d.message == "unknown escape `\\q` in a string"
    assert (d.span.column, d.span.end_column) == (25, 27)


def test_unterminated_block_comment() -> None:
    d = first_error("process main() { /* never closed\n }")
    assert d.code == "E0104" and (d.span.line, d.span.column) == (1, 18)


def test_unprintable_characters_are_shown_by_code_point() -> None:
    d = first_error("process main() { \x07 }")
    assert d.code == "E0103" and "`U+0007`" in d.message


def test_long_tokens_are_shortened_in_messages() -> None:
    d = first_error("process main() { " + "x" * 500 + " }")
    assert "x" * 40 not in d.message and "..." in d.message


def test_a_number_where_a_name_belongs() -> None:
    d = first_error("process main() { instantiated_processes { 1a instof A(); } }")
    assert d.hint == "a name starts with a letter or `_`"


def test_errors_in_properties_name_the_section() -> None:
    d = first_error(in_main("properties { after start(a) done(b); }"))
    assert d.message.startswith("expected `eventually` after `after start(a)` in `properties`")


def test_parse_term_errors_are_located_in_the_term() -> None:
    t, diags = parse_term("a, (b ; )", file="<cli>")
    assert t is None and diags[0].code == "E0101" and diags[0].span.file == "<cli>"
    assert diags[0].span.column == 9


def test_every_error_is_reported_in_order() -> None:
    _, diags = parse("process main() { host($) }\nprocess x( { }")
    assert [(d.code, d.span.line, d.span.column) for d in diags] == [("E0103", 1, 23), ("E0101", 2, 12)]
