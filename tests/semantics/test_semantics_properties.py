"""Invariants of every explored LTS, over random specs, and agreement with a naive
second implementation of §4 (``tests/reference``) modulo strong bisimulation."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from semantics.explore import explore
from semantics.lts import LabelKind, Lts, RootStatus
from semantics.model import Model
from tests.reference.agreement import disagreement
from tests.support.builders import model_of
from tests.support.strategies import GeneratedSpec, specs

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check_invariants(model: Model, lts: Lts) -> None:
    states, out = lts.states, lts.out
    assert lts.complete
    assert lts.initial == 0 and states[0].root is RootStatus.IDLE and not states[0].stable
    # Every non-stable state has exactly one successor; sinks are stable.
    for s, info in enumerate(states):
        if not info.stable:
            assert len(out[s]) == 1, f"chain state {s} has {len(out[s])} successors"
        if info.root.ended:
            assert out[s] == () and info.stable and info.running == frozenset()
        if s != lts.initial:
            assert info.root is not RootStatus.IDLE
    # Chains start with a world event (the first reaction with start(root)).
    (first,) = out[0]
    assert str(lts.transitions[first].label) == f"start({lts.root})" and not lts.transitions[first].world
    for t in lts.transitions:
        assert t.world == (states[t.src].stable and t.src != lts.initial)
    # Every state is reachable.
    seen = {lts.initial}
    todo = [lts.initial]
    while todo:
        s = todo.pop()
        for ti in out[s]:
            d = lts.transitions[ti].dst
            if d not in seen:
                seen.add(d)
                todo.append(d)
    assert len(seen) == lts.n_states
    # Running sets follow start/stop/done/fail.
    for t in lts.transitions:
        x = t.label.instance
        before, after = states[t.src].running, states[t.dst].running
        assert (before ^ after) <= {x}
        if t.label.kind is LabelKind.START:
            assert x in after
        else:
            assert x in before and x not in after
    # Stable states: the events offered are exactly those §4.3 allows.
    for s, info in enumerate(states):
        if not info.stable:
            continue
        assert info.enabled <= info.running and info.blocked <= info.running
        assert not (info.enabled & info.blocked)
        offered = {str(lts.transitions[ti].label) for ti in out[s]}
        expect: set[str] = set()
        for p in info.running:
            inst = model.instances[p]
            if inst.kind.value != "controller":
                continue
            ct = model.controller_type_of(p)
            if ct.can_terminate and all(f"{p}.{q}" in info.fed for q in ct.needs):
                expect.add(f"done({p})")
                assert p in info.enabled
            elif ct.can_terminate:
                assert p in info.blocked
            if ct.may_fail:
                expect.add(f"fail({p})")
        assert offered == expect
    # Records point at the right transitions.
    for p in lts.preemptions:
        t = lts.transitions[p.transition]
        assert t.world or p.transition == first
    for c in lts.concurrent_starts:
        lab = lts.transitions[c.transition].label
        assert lab.kind is LabelKind.START and lab.instance == c.instance
        assert c.instance in states[lts.transitions[c.transition].src].running


@SETTINGS
@given(specs())
def test_invariants_hold_on_random_specs(g: GeneratedSpec) -> None:
    model = model_of(g.text)
    lts = explore(model)
    check_invariants(model, lts)
    assert explore(model) == lts  # deterministic numbering


@SETTINGS
@given(specs(max_controllers=3))
def test_agrees_with_the_naive_reference_on_random_specs(g: GeneratedSpec) -> None:
    model = model_of(g.text)
    assert disagreement(model) is None, g.text


GROUP_SPECS = {
    "nested groups with preemption": """
        controller T(h) { may fail; }
        controller K(h) { may terminate; }
        process G() { instantiated_processes { x instof T("h"); y instof K("h"); }
                      internal_event_actions { (x : y) # y } }
        process main() { instantiated_processes { g instof G(); k instof K("h"); t instof T("h"); }
                         internal_event_actions { (g # k) ; (t :; g) } }
    """,
    "empty groups and loops": """
        controller T(h) { may fail; }
        process E() { }
        process main() { instantiated_processes { e instof E(); t instof T("h"); }
                         internal_event_actions { (e ; t) :; (t # e) } }
    """,
    "shared group": """
        controller T(h) { may fail; }
        process G() { instantiated_processes { x instof T("h"); } internal_event_actions { x ; x } }
        process main() { instantiated_processes { g instof G(); t instof T("h"); }
                         internal_event_actions { (g , (t # g)) ; g } }
    """,
    "data flow through a group port": """
        controller P(h) { outputs Out; runs forever; may fail; }
        controller Q(h) { inputs In; needs In; may fail; }
        process S() { instantiated_processes { p instof P("h"); } external_io { Out = p, Out; }
                      internal_event_actions { p } }
        process main() { instantiated_processes { s instof S(); q instof Q("h"); }
                         internal_connections(s, l1) { s, Out -> q, In; }
                         internal_event_actions { (s[l1] # q) ; (q # s) } }
    """,
}


@pytest.mark.parametrize("name", sorted(GROUP_SPECS))
def test_agrees_with_the_naive_reference_on_group_specs(name: str) -> None:
    model = model_of(GROUP_SPECS[name])
    lts = explore(model)
    check_invariants(model, lts)
    assert disagreement(model) is None
