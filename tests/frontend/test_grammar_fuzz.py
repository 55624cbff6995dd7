"""Grammar fuzzing: strings generated from ``grammar.lark`` itself (``hypothesis.extra.lark``),
random text and bytes, and mutated valid specs. The parser never raises: it returns a
Spec, or ``None`` with error diagnostics placed inside the text."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark
from lark import Lark
from lark.exceptions import UnexpectedInput

from semantics.parse import _reference_parse, grammar_text, parse, parse_term, read_source
from semantics.printer import format_spec, format_term
from semantics.syntax import Spec

GRAMMAR = Lark(grammar_text(), parser="lalr", start=["start", "term_only"])
PLAIN = Lark(grammar_text(), parser="lalr", start="start")  # lark's own contextual lexer


def generation_grammar() -> str:
    """grammar.lark with its term and state-formula rules flattened for generation.

    Drawn uniformly, the layered precedence rules nest without bound (a term's expected
    size is infinite), so lark's generator discards every spec with a term in it. Here a
    term is one or two operands, an operand a reference or a parenthesised term, which
    has a small expected size; every string it makes is still a string of grammar.lark.
    """
    text = grammar_text()
    a, b = text.index("?term: seq"), text.index("ref: NAME")
    text = text[:a] + (
        '?term: atom (TERM_OP atom)?\n'
        'TERM_OP: "," | ";" | "#" | ":" | ":;"\n'
        '?atom: ref | NAME | "(" term ")"\n'
    ) + text[b:]
    a, b = text.index("?state: s_or"), text.index("event:")
    text = text[:a] + (
        '?state: s_atom (STATE_OP s_atom)?\n'
        'STATE_OP: "->" | "||" | "&&"\n'
        '?s_atom: "running" "(" path ")" | "!" s_atom | "(" state ")"\n\n'
    ) + text[b:]
    return text


# Generators only (they never parse, so no LALR table is needed).
GENERATOR = Lark(generation_grammar(), parser="earley", start=["start", "process", "term"])

#: Keywords padded with spaces (lark's generator glues tokens: `processA`), and line
#: comments ended by a newline, so that every generated string is valid DCA.
PADDED = {
    t.name: st.just(f" {t.pattern.value} ")
    for t in GENERATOR.terminals
    if t.pattern.type == "str" and str(t.pattern.value)[0].isalpha()
}
PADDED["COMMENT"] = st.from_regex(r"//[^\n]*", fullmatch=True).map(lambda s: s + "\n")

#: Keywords that a process cannot contain (the generator refuses strategies for them).
PROCESSLESS = {"CONTROLLER", "IMPORT", "INPUTS", "MAY", "NEEDS", "OUTPUTS", "TERMINATE", "TERMINATES", "USES"}
# Whole specs, and single processes (a spec too) so that sections and terms come often.
valid_specs = st.one_of(
    from_lark(GENERATOR, start="start", explicit=PADDED),
    from_lark(GENERATOR, start="process", explicit={k: v for k, v in PADDED.items() if k not in PROCESSLESS}),
)
valid_terms = from_lark(GENERATOR, start="term", explicit={"COMMENT": PADDED["COMMENT"]})
raw_specs = from_lark(GRAMMAR, start="start")

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
CORPUS = Path(__file__).resolve().parents[1] / "corpus" / "parse" / "should_pass"
SEEDS = [p.read_text(encoding="utf-8") for p in sorted(CORPUS.glob("*.dca"))]


def well_formed(text: str, result: tuple[object, list]) -> None:  # type: ignore[type-arg]
    """The result contract: a value and no diagnostics, or None and located syntax errors
    in order (at most 20 and a note)."""
    value, diags = result
    if value is not None:
        assert diags == []
        return
    assert 1 <= len(diags) <= 21 and diags[0].is_error
    assert all(d.code.startswith("E01") for d in diags)
    places = [(d.span.line, d.span.column) for d in diags]
    assert places == sorted(places)
    lines = text.split("\n")
    for d in diags:
        assert 1 <= d.span.line <= len(lines)
        assert 1 <= d.span.column <= len(lines[d.span.line - 1]) + 1
        assert d.message and "Token(" not in d.message and "__ANON" not in d.message


@FUZZ
@given(valid_specs)
def test_generated_specs_parse_and_round_trip(text: str) -> None:
    spec, diags = parse(text)
    assert diags == [] and spec is not None, (text, diags)
    # The fast driver builds exactly what lark's own loop builds.
    assert spec == _reference_parse(text, "start")
    printed = format_spec(spec)
    again, diags = parse(printed)
    assert diags == [] and again == spec
    assert format_spec(again) == printed


@FUZZ
@given(valid_terms)
def test_generated_terms_parse_and_round_trip(text: str) -> None:
    term, diags = parse_term(text)
    assert diags == [] and term is not None, (text, diags)
    assert term == _reference_parse(text, "term_only")
    printed = format_term(term)
    assert parse_term(printed)[0] == term
    assert format_term(parse_term(printed)[0]) == printed  # type: ignore[arg-type]


@pytest.mark.parametrize("op", [", ", " ; ", " # ", " : ", " :; ", "["])
def test_the_generator_makes_every_operator(op: str) -> None:
    """The generated terms do use every operator: `find` searches until one does (a fixed
    sample of 100 missed `#` now and then, as generation order varies between processes)."""

    def uses(text: str) -> bool:
        term, _ = parse_term(text)
        assert term is not None
        return op in format_term(term)

    found = find(valid_terms, uses, settings=settings(max_examples=5000, database=None, deadline=None))
    assert op in format_term(parse_term(found)[0])  # type: ignore[arg-type]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw_specs)
def test_raw_generated_strings_never_raise(text: str) -> None:
    result = parse(text)
    well_formed(text, result)
    if result[0] is not None:
        # We are stricter than lark's lexer (`processA` is not `process A`), never looser.
        PLAIN.parse(text)


@FUZZ
@given(st.text(max_size=300))
def test_random_text_never_raises(text: str) -> None:
    well_formed(text, parse(text))
    well_formed(text, parse_term(text))


@FUZZ
@given(st.text(alphabet=" \n(){}[];,#:=.!-|&\"\\/*abcAB01_", max_size=120))
def test_random_punctuation_soup_never_raises(text: str) -> None:
    well_formed(text, parse(text))
    well_formed(text, parse_term(text))


@FUZZ
@given(st.sampled_from(SEEDS), st.data())
def test_mutated_valid_specs_never_raise(seed: str, data: st.DataObject) -> None:
    text = seed
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 12)))
        kind = data.draw(st.sampled_from(["delete", "insert", "duplicate", "replace"]))
        if kind == "delete":
            text = text[:i] + text[j:]
        elif kind == "insert":
            text = text[:i] + data.draw(st.text(max_size=4)) + text[i:]
        elif kind == "duplicate":
            text = text[:j] + text[i:j] + text[j:]
        else:
            text = text[:i] + data.draw(st.sampled_from(list("(){};,#:-\"/*x"))) + text[j:]
    result = parse(text, "m.dca")
    well_formed(text, result)
    try:
        lark_ok = PLAIN.parse(text) is not None
    except UnexpectedInput:
        lark_ok = False
    if result[0] is not None:
        assert lark_ok


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_raise(tmp_path_factory: object, data: bytes) -> None:
    path = tmp_path_factory.mktemp("b") / "x.dca"  # type: ignore[attr-defined]
    path.write_bytes(data)
    text, diags = read_source(str(path))
    if text is None:
        assert [d.code for d in diags] == ["E0002"]
    else:
        assert diags == []
        well_formed(text, parse(text))


def test_the_seeds_are_valid() -> None:
    assert SEEDS
    for text in SEEDS:
        spec, diags = parse(text)
        assert diags == [] and isinstance(spec, Spec)
