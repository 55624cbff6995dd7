"""The committed cheat-sheet is what the generator makes, and the generator checks the law
tests' table against the semantics (so neither can drift)."""

from __future__ import annotations

import pytest

import tests.laws.test_algebraic_laws as laws
from semantics.operators import OPERATORS
from tests.course import cheatsheet


def test_committed_cheatsheet_is_generated() -> None:
    committed = cheatsheet.TARGET.read_text(encoding="utf-8")
    assert committed == cheatsheet.generate(), "run: python -m tests.course.cheatsheet"


def test_cheatsheet_has_every_operator_and_law() -> None:
    text = cheatsheet.generate()
    for row in OPERATORS.values():
        assert f"| `{row.symbol}` | {row.name}" in text
    rows, _ = cheatsheet.law_rows()
    assert {r.law for r in rows} == set(cheatsheet._LAWS)
    # Every FAILS cell comes with a counterexample; no holds cell has one.
    for r in rows:
        for c in r.cells:
            assert (c.counterexample is not None) == c.verdict.startswith("FAILS"), (r.law, c)


def test_a_table_that_disagrees_with_the_semantics_stops_the_generator(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    doc = laws.__doc__ or ""
    wrong = doc.replace("P,Q = Q,P              FAILS", "P,Q = Q,P              holds")
    assert wrong != doc
    monkeypatch.setattr(laws, "__doc__", wrong)
    with pytest.raises(cheatsheet.CheatsheetError, match="P,Q = Q,P in view exact"):
        cheatsheet.generate()
