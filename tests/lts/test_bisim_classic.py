"""Minimisation and equivalence on the classic examples of the literature."""

from __future__ import annotations

from dcaverify.bisim.explain import has_trace
from dcaverify.bisim.formula import Checker
from dcaverify.minimise import Equivalence, equivalent, minimise
from tests.lts.lts_helpers import lts

S, B, D = Equivalence.STRONG, Equivalence.BRANCHING, Equivalence.DIVBRANCHING

A_TAU_B = lts((0, "a", 1), (1, "tau", 2), (2, "b", 3))  # a.tau.b
A_B = lts((0, "a", 1), (1, "b", 2))  # a.b
A_B_OR_TAU_C = lts((0, "a", 1), (1, "b", 2), (1, "tau", 3), (3, "c", 4))  # a.(b + tau.c)
A_B_OR_C = lts((0, "a", 1), (1, "b", 2), (1, "c", 3))  # a.(b + c)
AB_OR_AC = lts((0, "a", 1), (1, "b", 2), (0, "a", 3), (3, "c", 4))  # a.b + a.c
LOOP_A = lts((0, "tau", 0), (0, "a", 1))  # a τ-self-loop, then a
LOOP2_A = lts((0, "tau", 1), (1, "tau", 0), (1, "a", 2))  # a τ-cycle of two states, then a
JUST_A = lts((0, "a", 1))
DIVERGES = lts((0, "tau", 1), (1, "tau", 0))  # runs internally for ever
STOP = lts(n=1)  # does nothing


def check_witness(a, b, result, weak: bool) -> None:
    """The counterexample is real: the trace or the formula holds on one side only."""
    assert not result.equivalent
    assert result.explanation
    if result.formula is None:
        yes, no = (a, b) if result.holder == 0 else (b, a)
        assert has_trace(yes, result.trace, weak)
        assert not has_trace(no, result.trace, weak)
    else:
        assert Checker(a).holds(result.formula)
        assert not Checker(b).holds(result.formula)


def test_tau_in_the_middle_is_branching_but_not_strong() -> None:
    assert equivalent(A_TAU_B, A_B, B).equivalent
    assert equivalent(A_TAU_B, A_B, D).equivalent
    r = equivalent(A_TAU_B, A_B, S)
    check_witness(A_TAU_B, A_B, r, weak=False)
    assert r.trace in (["a", "tau"], ["a", "b"])


def test_a_b_or_tau_c_differs_from_a_b_or_c() -> None:
    # Same visible traces, so the witness is a formula: after a, the first can lose b silently.
    for eq in (B, D):
        r = equivalent(A_B_OR_TAU_C, A_B_OR_C, eq)
        check_witness(A_B_OR_TAU_C, A_B_OR_C, r, weak=True)
        assert r.formula is not None
        assert r.trace and r.trace[0] == "a"
    # ... and the other way round, the witness is checked with the roles swapped.
    r = equivalent(A_B_OR_C, A_B_OR_TAU_C, B)
    check_witness(A_B_OR_C, A_B_OR_TAU_C, r, weak=True)


def test_choice_before_or_after_a_is_a_strong_difference_with_same_traces() -> None:
    r = equivalent(AB_OR_AC, A_B_OR_C, S)
    check_witness(AB_OR_AC, A_B_OR_C, r, weak=False)
    assert r.formula is not None and r.trace is not None and r.trace[0] == "a"
    assert "a" in r.explanation


def test_trace_witness_names_the_failing_step() -> None:
    r = equivalent(A_B, lts((0, "a", 1), (1, "c", 2)), B, names=("A", "B"))
    assert r.trace == ["a", "b"]
    assert r.explanation == "after a (τ-steps aside), A can do b and B cannot"


def test_divergence_is_seen_only_by_the_divergence_preserving_variant() -> None:
    for x, y in ((LOOP_A, JUST_A), (LOOP2_A, JUST_A), (DIVERGES, STOP)):
        assert equivalent(x, y, B).equivalent
        r = equivalent(x, y, D)
        check_witness(x, y, r, weak=True)
        assert r.formula is not None and "diverge" in (r.explanation or "")
    assert equivalent(LOOP_A, LOOP2_A, D).equivalent


def test_minimise_collapses_what_is_equivalent() -> None:
    assert minimise(A_TAU_B, B) == minimise(A_B, B)
    assert minimise(A_TAU_B, B).n_states == 3
    assert minimise(A_TAU_B, S).n_states == 4
    assert minimise(LOOP2_A, B) == JUST_A
    m = minimise(LOOP2_A, D)
    assert m.n_states == 2 and (0, "tau", 0) in m.transitions
    # a.b + a.b collapses to a.b under all three
    twice = lts((0, "a", 1), (1, "b", 2), (0, "a", 3), (3, "b", 4))
    for eq in (S, B, D):
        assert minimise(twice, eq) == A_B


def test_unreachable_states_are_dropped() -> None:
    x = lts((0, "a", 1), (2, "b", 3))
    assert minimise(x, S) == JUST_A


def test_equivalence_enum_parses_and_prints() -> None:
    for e in Equivalence:
        assert Equivalence.parse(str(e)) is e
        assert e.description.endswith("bisimulation")
    assert Equivalence.parse("branching-bisim") is B
    assert Equivalence.parse("dpbranching-bisim") is D
    try:
        Equivalence.parse("weak")
    except ValueError as err:
        assert "strong, branching, divbranching" in str(err)
    else:
        raise AssertionError("weak is not offered")
