"""Golden corpus of the parser: ``tests/corpus/parse/should_pass/*.dca`` parse without a
diagnostic (the paper's listings among them, whose mistakes are name errors for
elaboration); each ``should_fail/NAME.dca`` gives exactly the diagnostics listed in
``NAME.dca.expected``, one ``LINE:COL: CODE`` a line."""

from __future__ import annotations

from pathlib import Path

import pytest

from semantics.diagnostics import render
from semantics.parse import parse, parse_file
from semantics.printer import format_spec

CORPUS = Path(__file__).resolve().parents[1] / "corpus" / "parse"
PASS = sorted((CORPUS / "should_pass").glob("*.dca"))
FAIL = sorted((CORPUS / "should_fail").glob("*.dca"))

#: Words of lark's own messages that must never reach a user.
LARK_INTERNALS = ("Token(", "__ANON", "LPAR", "RBRACE", "SEMICOLON", "$END", "Expected one of", "Traceback")


def test_the_corpus_is_there() -> None:
    assert len(PASS) >= 5 and len(FAIL) >= 25


@pytest.mark.parametrize("path", PASS, ids=lambda p: p.stem)
def test_should_pass(path: Path) -> None:
    spec, diags, text = parse_file(str(path))
    assert diags == [], "\n".join(render(d, lambda _: text) for d in diags)
    assert spec is not None and spec.items


@pytest.mark.parametrize("path", PASS, ids=lambda p: p.stem)
def test_should_pass_survives_the_printer(path: Path) -> None:
    spec, _, _ = parse_file(str(path))
    assert spec is not None
    printed = format_spec(spec)
    again, diags = parse(printed)
    assert diags == [] and again == spec
    assert again is not None and format_spec(again) == printed


def expected_of(path: Path) -> list[str]:
    lines = Path(str(path) + ".expected").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]


@pytest.mark.parametrize("path", FAIL, ids=lambda p: p.stem)
def test_should_fail(path: Path) -> None:
    spec, diags, text = parse_file(str(path))
    assert spec is None
    got = [f"{d.span.line}:{d.span.column}: {d.code}" for d in diags]
    assert got == expected_of(path), "\n".join(render(d, lambda _: text) for d in diags)
    for d in diags:
        assert d.is_error and d.span.file == str(path)
        shown = render(d, lambda _: text)
        assert not any(w in shown for w in LARK_INTERNALS), shown
