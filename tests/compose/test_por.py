"""The stubborn-set explorer (:mod:`dcaverify.compose.por`) against the flat one: its LTS is
a part of the flat LTS, it keeps every deadlock at its flat distance, its deadlock
verdicts are the flat engine's and its witnesses are flat runs, on random specs whose
operands interact (shared instances, connections across operands, nested groups)."""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, given, settings

from benchmarks.bench_por import ring, shared
from dcaverify.checks.deadlock import MAX_FINDINGS, check_deadlock, deadlock_states
from dcaverify.compose.por import por_deadlock, por_explore
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import Status
from semantics.explore import explore
from semantics.explore_ref import explore_reference
from semantics.lts import Lts
from semantics.model import Model
from tests.compose.compose_support import specs
from tests.support.strategies import GeneratedSpec
from tests.support.strategies import specs as nested_specs
from tests.verifier.verifier_support import load, replay

_LIMIT = 100_000


def _nearest(model: Model, lts: Lts) -> dict[frozenset[str], int]:
    """Per set of blocked controllers, the distance of its nearest deadlock."""
    dist, _ = analysis(lts).bfs
    out: dict[frozenset[str], int] = {}
    for s in deadlock_states(model, lts):
        info = lts.states[s]
        key = info.blocked & info.running
        out[key] = min(out.get(key, dist[s]), dist[s])
    return out


def _embed(flat: Lts, red: Lts) -> None:
    """Every state and transition of ``red`` is one of ``flat``'s, with equal annotations."""
    where = {red.initial: flat.initial}
    todo = deque([red.initial])
    while todo:
        r = todo.popleft()
        f = where[r]
        assert red.states[r] == flat.states[f]
        flat_out = {str(flat.transitions[ti].label): flat.transitions[ti] for ti in flat.out[f]}
        for ti in red.out[r]:
            t = red.transitions[ti]
            ft = flat_out[str(t.label)]
            assert (ft.pos, ft.world) == (t.pos, t.world)
            if t.dst in where:
                assert where[t.dst] == ft.dst
            else:
                where[t.dst] = ft.dst
                todo.append(t.dst)


def _same_as_flat(text: str) -> None:
    model = load(text)
    flat = explore(model, max_states=_LIMIT)
    if not flat.complete:
        return
    red = por_deadlock(model, max_states=_LIMIT)
    assert red.lts.complete
    assert red.lts.n_states <= flat.n_states
    _embed(flat, red.lts)
    near = _nearest(model, flat)
    assert _nearest(model, red.lts) == near
    flat_results = check_deadlock(model, flat)
    if len(near) <= MAX_FINDINGS:
        assert Counter((r.status, r.subject) for r in red.results) == Counter(
            (r.status, r.subject) for r in flat_results
        )
    for r in red.results:
        if r.status is Status.FAIL:
            end = replay(flat, r.trace)[-1]
            assert end in deadlock_states(model, flat)
            info = flat.states[end]
            assert ", ".join(sorted(info.blocked & info.running)) == r.subject
            assert len(r.trace) == near[info.blocked & info.running]  # as short as the flat one


@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(specs())
def test_interacting_operands_same_deadlocks(text: str) -> None:
    _same_as_flat(text)


@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(nested_specs(max_controllers=5))
def test_nested_groups_same_deadlocks(spec: GeneratedSpec) -> None:
    _same_as_flat(spec.text)


@pytest.mark.parametrize("family", [ring, shared])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_families_reduce_with_the_same_verdict(family: Callable[[int], str], n: int) -> None:
    text = family(n)
    _same_as_flat(text)
    model = load(text)
    flat = explore(model)
    red, stats = por_explore(model)
    if n == 4:  # the reduction is real: well under half of the flat states
        assert 3 * red.n_states < flat.n_states
    assert stats.explored < stats.enabled


def test_witness_replays_on_the_reference_explorer() -> None:
    model = load(ring(3))
    red = por_deadlock(model)
    ref = explore_reference(model)
    fails = [r for r in red.results if r.status is Status.FAIL]
    assert fails
    for r in fails:
        assert replay(ref, r.trace)[-1] in deadlock_states(model, ref)


def test_a_group_bound_to_two_leaves_is_not_reduced_but_right() -> None:
    text = (
        "controller W() { terminates; }\ncontroller N() { inputs In; terminates; needs In; }\n"
        "process G() {\n instantiated_processes { a instof W(); n instof N(); }\n"
        " internal_event_actions { a ; n }\n}\n"
        "process main() {\n instantiated_processes { g instof G(); b instof W(); c instof W(); }\n"
        " internal_event_actions { (b ; g) , (c ; g) }\n}\n"
    )
    _same_as_flat(text)
    model = load(text)
    _red, stats = por_explore(model)
    assert stats.explored == stats.enabled


def test_state_limit_gives_a_partial_verdict() -> None:
    model = load(ring(4))
    red = por_deadlock(model, max_states=20)
    assert not red.lts.complete
    assert red.results[-1].partial


def test_bad_root_is_a_clear_error() -> None:
    model = load(ring(2))
    with pytest.raises(ValueError, match="controller, not a process group"):
        por_deadlock(model, "main.w0")
    with pytest.raises(ValueError, match="no instance"):
        por_deadlock(model, "nowhere")


def test_the_other_side_of_a_dis_is_stubborn() -> None:
    # `c` ending aborts the left side: exploring `done(a)` alone first would reach the
    # deadlock on `n` only by a longer run (the abort rule keeps `c` in the set)
    text = (
        "controller W() { terminates; }\ncontroller N() { inputs In; terminates; needs In; }\n"
        "process main() {\n instantiated_processes { a instof W(); x instof W(); k instof W();"
        " c instof W(); n instof N(); }\n internal_event_actions { (((a ; x) , k) # c) ; n }\n}\n"
    )
    _same_as_flat(text)


def test_a_blocked_controller_brings_what_could_feed_it() -> None:
    # from the seed `b`, `n` joins (the other side of the `#`); `n` is blocked until `a`
    # starts `src`, so `a` must join too: without it `done(b)` alone would be explored
    # first, and the shorter run on which `n` wins would be lost
    text = (
        "controller W() { terminates; }\ncontroller Src() { outputs Out; terminates; }\n"
        "controller N() { inputs In; terminates; needs In; }\n"
        "process main() {\n instantiated_processes { b instof W(); c instof W(); a instof W();"
        " src instof Src(); n instof N(); m instof N(); }\n"
        " internal_connections(src, l) { src, Out -> n, In; }\n"
        " internal_event_actions { ((a ; src[l]) , (n # (b ; c))) ; m }\n}\n"
    )
    _same_as_flat(text)


def test_a_controller_bound_to_two_leaves_brings_what_could_start_the_other() -> None:
    # `done(a)` binds `y`'s second leaf (below the idle `q , y`) to the running `y`, whose
    # `done` then ends both: the shortest run to the deadlock on `m` needs `done(a)` first
    text = (
        "controller W() { terminates; }\ncontroller N() { inputs In; terminates; needs In; }\n"
        "process main() {\n instantiated_processes { y instof W(); k instof W(); a instof W();"
        " q instof W(); w instof W(); m instof N(); }\n"
        " internal_event_actions { (((y , k) ; w) , (a ; (q , y))) ; m }\n}\n"
    )
    _same_as_flat(text)


def test_the_key_is_protected_from_losing_its_input() -> None:
    # `done(n)` alone is stubborn but needs `src`; `done(src)` first starves `n`: a deadlock
    # that exploring `done(n)` alone would miss, so `src` joins the set
    text = (
        "controller W() { terminates; }\ncontroller Src() { outputs Out; terminates; }\n"
        "controller N() { inputs In; terminates; needs In; }\n"
        "process main() {\n instantiated_processes { n instof N(); w instof W(); src instof Src();"
        " z instof W(); }\n internal_connections(src, l) { src, Out -> n, In; }\n"
        " internal_event_actions { (n ; w) , (src[l] ; z) }\n}\n"
    )
    _same_as_flat(text)
