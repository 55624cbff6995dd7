"""FDR's three refinements and the trace equivalences, on textbook pairs and at random,
checked against a brute-force reading of traces, failures and divergences."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from dcaverify.bisim.generic import GenericLts
from dcaverify.minimise import Equivalence, TraceKind, equivalent
from dcaverify.refinement import (
    Normaliser,
    RefinementModel,
    Violation,
    confirm,
    divergent_states,
    refines,
    trace_equivalent,
)
from tests.teach.teach_helpers import after, diverges, failures, lts, traces

T, F, FD = RefinementModel.TRACES, RefinementModel.FAILURES, RefinementModel.FAILURES_DIVERGENCES

# Milner's a.(b+c) and a.b + a.c: the same traces, different failures and bisimilarity.
P = lts((0, "a", 1), (1, "b", 2), (1, "c", 3))
Q = lts((0, "a", 1), (0, "a", 2), (1, "b", 3), (2, "c", 4))
# a, then internal steps for ever; and a alone.
DIV = lts((0, "a", 1), (1, "tau", 1))
STOP_A = lts((0, "a", 1))
# Hoare's internal and external choice: a |~| b refines a [] b in F, not the other way.
INTERNAL = lts((0, "tau", 1), (0, "tau", 2), (1, "a", 3), (2, "b", 4))
EXTERNAL = lts((0, "a", 1), (0, "b", 2))


def test_milners_pair_is_trace_equivalent_but_not_failures_equivalent() -> None:
    assert refines(P, Q, T).holds and refines(Q, P, T).holds
    assert trace_equivalent(P, Q, TraceKind.TRACE).equivalent
    r = refines(P, Q, F)
    assert not r.holds and r.counterexample is not None
    c = r.counterexample
    assert (c.violation, c.trace, c.refusal) == (Violation.REFUSAL, ("a",), frozenset({"c"}))
    assert c.spec_offers == (frozenset({"b", "c"}),)
    assert confirm(P, Q, r)
    assert "after a, Q can refuse {c} in a stable state; P cannot: it offers {b, c}" in r.explain("P", "Q")
    # a.(b+c) refines a.b + a.c: what it refuses after a, the nondeterministic one may too.
    assert refines(Q, P, F).holds and refines(Q, P, FD).holds
    assert not equivalent(P, Q, Equivalence.STRONG).equivalent


def test_internal_choice_refines_external_choice_only_one_way() -> None:
    assert refines(EXTERNAL, INTERNAL, T).holds
    r = refines(EXTERNAL, INTERNAL, F)
    assert not r.holds and r.counterexample is not None
    assert r.counterexample.trace == () and r.counterexample.violation is Violation.REFUSAL
    assert refines(INTERNAL, EXTERNAL, F).holds


def test_divergence_is_seen_only_by_failures_divergences() -> None:
    assert refines(STOP_A, DIV, T).holds
    assert refines(STOP_A, DIV, F).holds  # stable failures ignore divergence
    r = refines(STOP_A, DIV, FD)
    assert not r.holds and r.counterexample is not None
    assert (r.counterexample.violation, r.counterexample.trace) == (Violation.DIVERGENCE, ("a",))
    assert confirm(STOP_A, DIV, r)
    # A divergent spec is chaos after the trace: anything refines it there.
    chaos_after_a = lts((0, "a", 1), (1, "tau", 1))
    anything = lts((0, "a", 1), (1, "b", 2), (2, "tau", 2))
    assert refines(chaos_after_a, anything, FD).holds
    assert not refines(chaos_after_a, anything, T).holds


def test_trace_counterexample_is_shortest_and_replays() -> None:
    spec = lts((0, "a", 1), (1, "b", 2))
    impl = lts((0, "a", 1), (1, "b", 2), (1, "c", 3))
    r = refines(spec, impl, T)
    assert r.counterexample is not None and r.counterexample.trace == ("a", "c")
    assert after(impl, ("a", "c")) and not after(spec, ("a", "c"))


def test_strong_traces_see_tau_and_weak_traces_do_not() -> None:
    x = lts((0, "tau", 1), (1, "a", 2))
    y = lts((0, "a", 1))
    assert trace_equivalent(x, y, TraceKind.WEAK_TRACE).equivalent
    r = trace_equivalent(x, y, TraceKind.TRACE)
    assert not r.equivalent and r.trace in (("tau",), ("a",))
    assert equivalent(x, y, TraceKind.WEAK_TRACE).equivalent
    e = equivalent(x, y, TraceKind.TRACE, names=("X", "Y"))
    assert not e.equivalent and e.explanation == "initially, X can do tau and Y cannot"


def test_normal_form_is_deterministic_with_minimal_acceptances() -> None:
    nf, nodes = Normaliser(Q).normal_form()
    assert nf.n_states == 4  # {0}, {1, 2}, {3}, {4}
    assert {a for _s, a, _t in nf.transitions} == {"a", "b", "c"}
    for s in range(nf.n_states):
        labels = [a for a, _t in nf.out[s]]
        assert len(labels) == len(set(labels))
    n = Normaliser(Q)
    assert n.acceptances(nodes[1]) == frozenset({frozenset({"b"}), frozenset({"c"})})
    assert divergent_states(DIV) == (False, True)


def _random_lts(max_states: int = 5) -> st.SearchStrategy[GenericLts]:
    @st.composite
    def build(draw: st.DrawFn) -> GenericLts:
        n = draw(st.integers(1, max_states))
        edges = draw(st.lists(
            st.tuples(st.integers(0, n - 1), st.sampled_from(("a", "b", "tau")), st.integers(0, n - 1)),
            max_size=2 * n, unique=True,
        ))
        return GenericLts(0, n, tuple(edges))

    return build()


ALPHABET = ["a", "b"]
K = 3


@settings(max_examples=120, deadline=None)
@given(_random_lts(), _random_lts())
def test_refinement_agrees_with_brute_force(spec: GenericLts, impl: GenericLts) -> None:
    for model in RefinementModel:
        r = refines(spec, impl, model)
        assert confirm(spec, impl, r)
        if r.counterexample is not None:
            continue
        # It holds: no trace (and, in F/FD, no failure) of IMPL up to length K escapes SPEC,
        # unless (FD) SPEC diverged on the way.
        it, st_ = traces(impl, ALPHABET, K), traces(spec, ALPHABET, K)
        div_spec = {tr for tr in st_ if any(diverges(spec, s) for s in after(spec, tr))}

        fd = model is RefinementModel.FAILURES_DIVERGENCES

        def chaos(tr: tuple[str, ...], fd: bool = fd, div: set[tuple[str, ...]] = div_spec) -> bool:
            return fd and any(tr[:i] in div for i in range(len(tr) + 1))

        assert all(tr in st_ or chaos(tr) for tr in it)
        if model is not RefinementModel.TRACES:
            fs = failures(spec, ALPHABET, K)
            for tr, ref in failures(impl, ALPHABET, K):
                assert chaos(tr) or any(t == tr and ref <= x for t, x in fs)
        if model is RefinementModel.FAILURES_DIVERGENCES:
            for tr in it:
                if any(diverges(impl, s) for s in after(impl, tr)):
                    assert chaos(tr)


@settings(max_examples=80, deadline=None)
@given(_random_lts(), _random_lts())
def test_the_models_are_ordered_and_bisimilar_means_trace_equivalent(x: GenericLts, y: GenericLts) -> None:
    if refines(x, y, F).holds:
        assert refines(x, y, T).holds
    if refines(x, y, FD).holds and not any(divergent_states(x)):
        assert refines(x, y, F).holds
    if equivalent(x, y, Equivalence.BRANCHING).equivalent:
        assert trace_equivalent(x, y, TraceKind.WEAK_TRACE).equivalent
    both = refines(x, y, T).holds and refines(y, x, T).holds
    assert trace_equivalent(x, y, TraceKind.WEAK_TRACE).equivalent == both
