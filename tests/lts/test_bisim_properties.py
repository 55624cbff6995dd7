"""Properties of minimisation and equivalence on random LTSs."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from dcaverify.bisim.branching import BranchingRefiner
from dcaverify.bisim.explain import has_trace
from dcaverify.bisim.formula import Checker
from dcaverify.bisim.refine import refine, refine_incremental
from dcaverify.bisim.strong import StrongRefiner
from dcaverify.minimise import Equivalence, equivalent, minimise
from tests.lts.lts_helpers import random_lts

EQUIVS = st.sampled_from(list(Equivalence))


def witness_holds(a, b, r, weak: bool) -> bool:
    if r.formula is None:
        yes, no = (a, b) if r.holder == 0 else (b, a)
        return has_trace(yes, r.trace, weak) and not has_trace(no, r.trace, weak)
    return Checker(a).holds(r.formula) and not Checker(b).holds(r.formula)


@settings(max_examples=150, deadline=None)
@given(random_lts(), EQUIVS)
def test_minimise_is_idempotent_and_equivalent_to_the_original(x, eq) -> None:
    m = minimise(x, eq)
    again = minimise(m, eq)
    # minimal LTSs that are strongly bisimilar are isomorphic
    assert (again.n_states, len(again.transitions)) == (m.n_states, len(m.transitions))
    assert equivalent(again, m, Equivalence.STRONG).equivalent
    assert m.n_states <= x.reachable().n_states
    assert equivalent(x, m, eq).equivalent
    assert equivalent(m, x, eq).equivalent


@settings(max_examples=150, deadline=None)
@given(random_lts(), random_lts(), EQUIVS)
def test_equivalence_is_reflexive_symmetric_and_witnessed(x, y, eq) -> None:
    assert equivalent(x, x, eq).equivalent
    r, back = equivalent(x, y, eq), equivalent(y, x, eq)
    assert r.equivalent == back.equivalent
    # minimisation agrees: the quotients are equivalent exactly when the originals are
    assert equivalent(minimise(x, eq), minimise(y, eq), eq).equivalent == r.equivalent
    if not r.equivalent:
        assert witness_holds(x, y, r, eq.weak)
        assert witness_holds(y, x, back, eq.weak)


@settings(max_examples=100, deadline=None)
@given(random_lts())
def test_the_equivalences_are_ordered(x) -> None:
    # strong ⊆ divergence-preserving branching ⊆ branching
    s = minimise(x, Equivalence.STRONG)
    d = minimise(x, Equivalence.DIVBRANCHING)
    b = minimise(x, Equivalence.BRANCHING)
    assert b.n_states <= d.n_states <= s.n_states
    assert equivalent(x, s, Equivalence.BRANCHING).equivalent
    assert equivalent(x, d, Equivalence.BRANCHING).equivalent


@settings(max_examples=200, deadline=None)
@given(random_lts(max_states=9), EQUIVS)
def test_incremental_refinement_finds_the_same_partition_as_plain_refinement(x, eq) -> None:
    refiner = (
        StrongRefiner(x) if eq is Equivalence.STRONG
        else BranchingRefiner(x, divergence=eq is Equivalence.DIVBRANCHING)
    )
    assert refine_incremental(refiner) == refine(refiner)[-1]
