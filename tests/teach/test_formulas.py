"""Distinguishing Hennessy–Milner formulas for bisimulation, checked on both LTSs by the
verifier's own μ-calculus checker (``dcaverify.logic``) after translation."""

from __future__ import annotations

import pytest

from dcaverify.bisim.formula import Checker
from dcaverify.bisim.generic import GenericLts
from dcaverify.bisim.mucalc import to_mucalculus
from dcaverify.logic import ModelChecker, parse_formula
from dcaverify.minimise import Equivalence, equivalent
from semantics.formula.syntax import show
from tests.teach.teach_helpers import as_spec_lts, dca, lts

PAIRS = {
    # Milner: a.(b+c) vs a.b + a.c
    "branching-choice": (
        lts((0, "done(a)", 1), (1, "done(b)", 2), (1, "done(c)", 3)),
        lts((0, "done(a)", 1), (0, "done(a)", 2), (1, "done(b)", 3), (2, "done(c)", 4)),
    ),
    # a visible difference: a.b vs a.c
    "trace": (lts((0, "done(a)", 1), (1, "done(b)", 2)), lts((0, "done(a)", 1), (1, "done(c)", 2))),
    # τ.a + b vs a + b: branching sees the internal commitment, weak traces do not
    "tau-choice": (
        lts((0, "tau", 1), (1, "done(a)", 2), (0, "done(b)", 3)),
        lts((0, "done(a)", 1), (0, "done(b)", 2)),
    ),
    # divergence: a.τ^ω vs a
    "divergence": (lts((0, "done(a)", 1), (1, "tau", 1)), lts((0, "done(a)", 1))),
}


def _mu_holds(g: GenericLts, text: str) -> bool:
    lts_ = as_spec_lts(g)
    return lts_.initial in ModelChecker(lts_).sat(parse_formula(text))


@pytest.mark.parametrize("name", sorted(PAIRS))
@pytest.mark.parametrize("eq", list(Equivalence))
def test_the_formula_distinguishes_on_both_checkers(name: str, eq: Equivalence) -> None:
    a, b = PAIRS[name]
    r = equivalent(a, b, eq, with_formula=True)
    if name == "divergence" and eq is Equivalence.BRANCHING:
        assert r.equivalent  # branching bisimulation does not see divergence
        return
    assert not r.equivalent and r.formula is not None
    assert Checker(a).holds(r.formula) and not Checker(b).holds(r.formula)
    mu = to_mucalculus(r.formula)
    assert mu is not None
    text = show(mu)  # printed, parsed back, checked: what a user would paste
    assert _mu_holds(a, text) and not _mu_holds(b, text)


def test_milners_pair_gets_the_textbook_formula() -> None:
    a, b = PAIRS["branching-choice"]
    r = equivalent(a, b, Equivalence.STRONG, with_formula=True)
    from dcaverify.bisim.formula import show as show_hml

    assert show_hml(r.formula) == "<done(a)>(<done(b)>true && <done(c)>true)"  # type: ignore[arg-type]


def test_labels_that_are_not_dca_labels_have_no_translation() -> None:
    a, b = lts((0, "x", 1)), lts((0, "y", 1))
    r = equivalent(a, b, Equivalence.STRONG, with_formula=True)
    assert r.formula is not None and to_mucalculus(r.formula) is None


def test_cli_prints_the_formula_and_its_mu_calculus_form() -> None:
    code, out, _ = dca("equiv", "a ; b", "a : b", "--may-fail", "a", "--view", "events", "--formula")
    assert code == 1
    lines = out.splitlines()
    i = lines.index("distinguishing formula (A satisfies it, B does not):")
    assert lines[i + 1] == "  <<fail(a)>><<done(b)>>true"
    j = lines.index("as a formula property (dca's μ-calculus, labels as above):")
    assert lines[j + 1] == "  <(tau* . fail(a))>(<(tau* . done(b))>(true))"
