"""The reference's own pieces: the independent bisimilarity check, divergence, limits."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcaverify.bisim.generic import GenericLts
from dcaverify.minimise import Equivalence, equivalent
from semantics.frontend import load_text
from tests.reference.agreement import assert_agrees, deterministic_bisimilar
from tests.reference.reference_semantics import Reference, ReferenceError_


@st.composite
def deterministic_lts(draw: st.DrawFn, max_states: int = 6) -> GenericLts:
    """Random LTSs with at most one transition per state and label (cycles included)."""
    n = draw(st.integers(1, max_states))
    edges = {
        (s, a): draw(st.integers(0, n - 1))
        for s in range(n)
        for a in ("a", "b")
        if draw(st.booleans())
    }
    return GenericLts(0, n, tuple((s, a, t) for (s, a), t in sorted(edges.items())))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(deterministic_lts(), deterministic_lts())
def test_the_product_walk_agrees_with_partition_refinement(x: GenericLts, y: GenericLts) -> None:
    trace = deterministic_bisimilar(x, y)
    assert (trace is None) == equivalent(x, y, Equivalence.STRONG).equivalent
    if trace is not None:  # a real witness: one side has the trace, the other only its prefix
        def walk(lts: GenericLts, labels: list[str]) -> int | None:
            cur: int | None = lts.initial
            for lab in labels:
                nxt = [t for a, t in lts.out[cur] if a == lab] if cur is not None else []
                cur = nxt[0] if nxt else None
            return cur

        assert walk(x, trace[:-1]) is not None and walk(y, trace[:-1]) is not None
        assert (walk(x, trace) is None) != (walk(y, trace) is None)


def test_the_product_walk_refuses_a_nondeterministic_lts() -> None:
    nd = GenericLts(0, 3, ((0, "a", 1), (0, "a", 2)))
    with pytest.raises(ValueError, match="not deterministic"):
        deterministic_bisimilar(nd, nd)


DIVERGES = """
controller A(h) { may fail; }
process E() { }
process F() { }
process main() {
    instantiated_processes { a instof A("h"); e instof E(); f instof F(); }
    internal_event_actions { a ; (e :; f) }
}
"""


def test_a_divergent_reaction_closes_into_a_cycle_and_agrees() -> None:
    model = load_text(DIVERGES).model
    assert model is not None
    lts = Reference(model).lts()
    # after done(a) or fail(a): start(e) done(e) start(f) done(f), for ever
    back = [(s, a, t) for s, a, t in lts.transitions if t < s]
    assert [a for _s, a, _t in back] == ["done(main.f)", "done(main.f)"]
    for _s, _a, t in back:  # back to where the next round begins
        assert [a for s, a, _t in lts.transitions if s == t] == ["start(main.e)"]
    assert_agrees(DIVERGES)


def test_the_state_limit_is_an_error_not_a_wrong_answer() -> None:
    text = """
    controller A(h) { may fail; }
    process main() { instantiated_processes { a instof A("h"); b instof A("h"); c instof A("h"); }
                     internal_event_actions { (a :; b) , (b :; c) , (c :; a) } }
    """
    model = load_text(text).model
    assert model is not None
    with pytest.raises(ReferenceError_, match="more than 3 states"):
        Reference(model).lts(max_states=3)
