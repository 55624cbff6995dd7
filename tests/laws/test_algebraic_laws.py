"""Algebraic laws of the event-action operators under §4, modulo branching bisimulation.

Findings (each asserted below; the views are defined in ``law_support``):

=====================  =========  ===========  ========
law                    exact      unordered    events
=====================  =========  ===========  ========
(P,Q),R = P,(Q,R)      holds      holds        holds
(P;Q);R = P;(Q;R)      holds      holds        holds
(P:Q):R = P:(Q:R)      holds      holds        holds
P:;Q = P:(Q;(P:;Q))    holds      holds        holds
P;Q = P:Q, no fails    holds      holds        holds
P,Q = Q,P              FAILS      holds (**)   holds
P#Q = Q#P              FAILS      holds (*)    holds
(P#Q)#R = P#(Q#R)      FAILS      holds        holds
P;Q = P:Q, P may fail  FAILS      FAILS        FAILS
=====================  =========  ===========  ========

"exact" fails for ``,`` and ``#`` only because a reaction emits its ``start``s and
``stop``s in one fixed order (§4.2: "react P, then react Q"; an abort stops "left to
right"), which the labels show. (*) ``#`` gives the left side priority when both sides end
in the same reaction (§4.2: "react P; if P has ended, abort Q"); with controllers that
cannot happen (one controller event ends one side), but an empty group ends as soon as it
starts, and then ``P # Q`` and ``Q # P`` differ in what starts at all. (**) except
around an instantaneous loop (``e :; f`` over empty groups, a reaction that never ends):
what comes after it in the reaction never happens, so with such loops ``,`` and ``#``
do not commute even in the events view.

Terms are random and *linear* (P, Q, R use disjoint instances), as the laws are meant:
with a shared instance, ``,`` would also be concurrent use.
"""

from __future__ import annotations

from collections.abc import Callable

from hypothesis import HealthCheck, given, settings

from dcaverify.bisim.explain import has_trace
from dcaverify.minimise import Equivalence, EquivResult, equivalent
from tests.laws.law_support import VIEWS, Behaviour, lts_of, operands, view

BRANCHING = Equivalence.BRANCHING
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

Law = Callable[..., tuple[str, str]]


def compare(lhs: str, rhs: str, beh: dict[str, Behaviour], view_name: str) -> EquivResult:
    a, b = view(lts_of(lhs, beh), view_name), view(lts_of(rhs, beh), view_name)
    return equivalent(a, b, BRANCHING, names=(lhs, rhs))


def assert_law(law: Law, terms: list[str], beh: dict[str, Behaviour], views: tuple[str, ...] = VIEWS) -> None:
    lhs, rhs = law(*terms)
    la, lb = lts_of(lhs, beh), lts_of(rhs, beh)
    for v in views:
        r = equivalent(view(la, v), view(lb, v), BRANCHING, names=(lhs, rhs))
        assert r.equivalent, f"{lhs} = {rhs} fails in view {v} for {beh}: {r.trace}\n{r.explanation}"


def assert_fails(lhs: str, rhs: str, beh: dict[str, Behaviour], view_name: str, trace: list[str]) -> None:
    """The law ``lhs = rhs`` does not hold: show the distinguishing trace and check it."""
    a, b = view(lts_of(lhs, beh), view_name), view(lts_of(rhs, beh), view_name)
    r = equivalent(a, b, BRANCHING, names=(lhs, rhs))
    print(f"{lhs}  vs  {rhs}  [{view_name}]: {r.trace}\n  {r.explanation}")
    assert not r.equivalent
    assert r.trace == trace
    assert r.formula is None  # a trace witness: one side has the trace, the other not
    yes, no = (a, b) if r.holder == 0 else (b, a)
    assert has_trace(yes, trace, weak=True) and not has_trace(no, trace, weak=True)


def par(p: str, q: str) -> tuple[str, str]:
    return f"({p} , {q})", f"({q} , {p})"


def dis(p: str, q: str) -> tuple[str, str]:
    return f"({p} # {q})", f"({q} # {p})"


def assoc(op: str) -> Law:
    return lambda p, q, r: (f"(({p} {op} {q}) {op} {r})", f"({p} {op} ({q} {op} {r}))")


def unfold(p: str, q: str) -> tuple[str, str]:
    return f"({p} :; {q})", f"({p} : ({q} ; ({p} :; {q})))"


def seq_cond(p: str, q: str) -> tuple[str, str]:
    return f"({p} ; {q})", f"({p} : {q})"


T = Behaviour("terminates")
F = Behaviour("terminates", may_fail=True)
E = Behaviour("instant")
NO_REC = (",", ";", "#", ":")  # with empty groups, `:;` can loop instantaneously


# ------------------------------------------------------------------ laws that hold
@SETTINGS
@given(operands(3, allow_instant=True))
def test_concurrent_composition_is_associative(ops) -> None:
    assert_law(assoc(","), *ops)


@SETTINGS
@given(operands(3, allow_instant=True))
def test_sequential_composition_is_associative(ops) -> None:
    assert_law(assoc(";"), *ops)


@SETTINGS
@given(operands(3, allow_instant=True))
def test_conditional_composition_is_associative(ops) -> None:
    assert_law(assoc(":"), *ops)


@SETTINGS
@given(operands(2, allow_instant=True))
def test_recurrence_unfolds(ops) -> None:
    assert_law(unfold, *ops)


@SETTINGS
@given(operands(2, may_fail=False, allow_instant=True))
def test_sequence_is_conditional_when_nothing_may_fail(ops) -> None:
    assert_law(seq_cond, *ops)


@SETTINGS
@given(operands(2))
def test_concurrent_composition_commutes_up_to_reaction_order(ops) -> None:
    assert_law(par, *ops, views=("unordered", "events"))


@SETTINGS
@given(operands(2, allow_instant=True, ops=NO_REC))
def test_concurrent_composition_commutes_in_what_the_world_sees(ops) -> None:
    assert_law(par, *ops, views=("events",))


@SETTINGS
@given(operands(2))
def test_disabling_commutes_up_to_reaction_order_without_instant_ends(ops) -> None:
    assert_law(dis, *ops, views=("unordered", "events"))


@SETTINGS
@given(operands(2, allow_instant=True, ops=NO_REC))
def test_disabling_commutes_in_what_the_world_sees(ops) -> None:
    assert_law(dis, *ops, views=("events",))


@SETTINGS
@given(operands(3))
def test_disabling_is_associative_up_to_reaction_order(ops) -> None:
    assert_law(assoc("#"), *ops, views=("unordered", "events"))


# ------------------------------------------------------------------ laws that must not hold
def test_concurrent_composition_does_not_commute_exactly() -> None:
    # a , b starts a first; b , a starts b first.
    assert_fails("(a , b)", "(b , a)", {"a": T, "b": T}, "exact", ["start(main)", "start(main.a)"])


def test_disabling_does_not_commute_exactly() -> None:
    assert_fails("(a # b)", "(b # a)", {"a": T, "b": T}, "exact", ["start(main)", "start(main.a)"])


def test_disabling_left_priority_breaks_commutativity_when_both_sides_end_at_once() -> None:
    # e (an empty group) ends in the very reaction that starts it: in a # e, a has started
    # and is stopped; in e # a, a never starts.
    assert_fails(
        "(a # e)", "(e # a)", {"a": T, "e": E}, "unordered",
        ["react / {done(main), done(main.e), start(main), start(main.a), start(main.e), stop(main.a)}"],
    )


def test_an_instantaneous_loop_starves_what_comes_after_it_in_the_reaction() -> None:
    # e :; f with e, f empty groups never ends and never lets the reaction finish, so in
    # (e :; f) , a the controller a never starts, while a , (e :; f) starts it first.
    beh = {"a": T, "e": E, "f": E}
    assert_fails(
        "((e :; f) , a)", "(a , (e :; f))", beh, "unordered",
        [
            "react / loop {done(main.e), done(main.f), start(main), start(main.a), "
            "start(main.e), start(main.f)}"
        ],
    )


def test_an_instantaneous_loop_makes_disabling_one_sided_even_for_the_world() -> None:
    # (e :; f) # c never gets to c; c # (e :; f) ends at once, c having won.
    beh = {"c": E, "e": E, "f": E}
    assert_fails("((e :; f) # c)", "(c # (e :; f))", beh, "events", ["done(main)"])


def test_disabling_is_not_associative_exactly() -> None:
    # When b wins, (a # b) # c stops a then c; a # (b # c) stops c then a.
    assert_fails(
        "((a # b) # c)", "(a # (b # c))", {"a": T, "b": T, "c": T}, "exact",
        ["start(main)", "start(main.a)", "start(main.b)", "start(main.c)", "done(main.b)", "stop(main.a)"],
    )


def test_sequence_is_not_conditional_when_the_first_may_fail() -> None:
    beh = {"a": F, "b": T}
    # After fail(a), a : b fails at once, while a ; b goes on with b.
    assert_fails(
        "(a ; b)", "(a : b)", beh, "exact",
        ["start(main)", "start(main.a)", "fail(main.a)", "fail(main)"],
    )
    assert_fails("(a ; b)", "(a : b)", beh, "events", ["fail(main.a)", "done(main.b)"])


@SETTINGS
@given(operands(2))
def test_sequence_differs_from_conditional_exactly_when_the_first_can_end_failed(ops) -> None:
    terms, beh = ops
    lhs, rhs = seq_cond(*terms)
    r = compare(lhs, rhs, beh, "events")
    p_can_fail = any(str(t.label) == "fail(main)" for t in lts_of(terms[0], beh).transitions)
    assert r.equivalent == (not p_can_fail), (lhs, rhs, beh, r.trace, r.explanation)
