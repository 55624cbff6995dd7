"""Preemption by goal-directed stubborn sets (:mod:`dcaverify.compose.por_preemption`) against
the flat engine: on random specs whose operands interact (shared instances, connections
across operands, nested groups, ``:;`` loops), the verdicts are the flat engine's, every
witness is a run of the flat LTS whose decisive step lies as near as the flat engine's,
and a deliberately broken reduction is caught by the same comparison."""

from __future__ import annotations

from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings

from benchmarks.bench_por import guarded, shared
from dcaverify.checks.preemption import check_preemption
from dcaverify.compose import por, por_stubborn
from dcaverify.compose import por_preemption as pp
from dcaverify.compose.por_preemption import GoalKind, goals_of, por_preemption, preemption_explore
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult
from dcaverify.verify import Engine, run_checks
from semantics.explore import explore
from semantics.explore_ref import explore_reference
from semantics.lts import LabelKind, Lts, Side
from semantics.model import Model
from semantics.terms import build_layout
from tests.compose.compose_support import TYPES, specs
from tests.support.strategies import GeneratedSpec
from tests.support.strategies import specs as nested_specs
from tests.verifier.verifier_support import load, replay

_LIMIT = 100_000


def _key(r: CheckResult) -> tuple[str, str, bool, bool]:
    return (r.status.value, r.subject, r.intended, r.partial)


def _nearest_goals(model: Model, lts: Lts) -> list[int | None]:
    """Per goal of the preemption check (:func:`goals_of`, in its order), the distance of
    its nearest occurrence in ``lts``, measured as the check measures it (the source of a
    start transition; the stable state before a decision's chain), ``None`` if none."""
    lay = build_layout(model, lts.root)
    dist = analysis(lts).bfs[0]
    tt = lts.table
    starts: dict[tuple[str, int], int] = {}
    for ti, lid in enumerate(tt.label):
        lab = tt.labels[lid]
        parent = model.instances[lab.instance].parent if lab.instance in model.instances else None
        if lab.kind is LabelKind.START and parent is not None and tt.pos[ti] >= 0:
            key = (parent, tt.pos[ti])
            d = dist[tt.src[ti]]
            if d >= 0 and d < starts.get(key, d + 1):
                starts[key] = d
    wins: dict[tuple[str, int, Side], int] = {}
    for pre in lts.preemptions:
        key3 = (pre.group, pre.pos, pre.winner)
        d = dist[tt.src[pre.transition]]
        if d >= 0 and d < wins.get(key3, d + 1):
            wins[key3] = d
    out: list[int | None] = []
    for goal in goals_of(model, lay):
        group = lay.instances[lay.group_of[goal.node]]
        if goal.kind is GoalKind.WIN:
            assert goal.side is not None
            out.append(wins.get((group, lay.pos[goal.node] or 0, goal.side)))
        else:
            ds = [starts[k] for m in goal.leaves if (k := (group, lay.pos[m] or 0)) in starts]
            out.append(min(ds) if ds else None)
    return out


def _same_as_flat(model: Model) -> bool:
    """Assert that the reduced verdicts are the flat ones (``False``: the flat LTS is too big)."""
    flat = explore(model, max_states=_LIMIT)
    if not flat.complete:
        return False
    red = por_preemption(model, max_states=_LIMIT)
    assert red.lts.complete
    assert red.lts.n_states <= flat.n_states
    flat_results = check_preemption(model, flat)
    assert Counter(map(_key, red.results)) == Counter(map(_key, flat_results))
    # the check reports the composites in one order (group instances, then term order)
    assert len(red.results) == len(flat_results)
    for r, f in zip(red.results, flat_results, strict=True):
        assert _key(r) == _key(f)
        assert r.message.split(";")[0] == f.message.split(";")[0]
        assert bool(r.trace) == bool(f.trace)
        if r.trace:
            replay(flat, r.trace)  # a run of the flat LTS
    # every visible event the check reads occurs in the reduced LTS at its flat distance
    assert _nearest_goals(model, red.lts) == _nearest_goals(model, flat)
    return True


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(specs())
def test_interacting_operands_same_preemption_verdicts(text: str) -> None:
    _same_as_flat(load(text))


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(nested_specs(max_controllers=5))
def test_nested_groups_same_preemption_verdicts(spec: GeneratedSpec) -> None:
    _same_as_flat(load(spec.text))


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_guarded_family_reduces_with_the_same_verdicts(n: int) -> None:
    model = load(guarded(n))
    assert _same_as_flat(model)
    red, stats, _goals = preemption_explore(model)
    flat = explore(model)
    if n >= 4:  # the reduction is real
        assert 3 * red.n_states < flat.n_states
    assert stats.explored < stats.enabled
    # a pass counts the decisions the reduced LTS holds, and says so
    passes = [r for r in por_preemption(model).results if r.status.value == "pass"]
    assert len(passes) == n and all("decisions the reduced exploration holds" in r.message for r in passes)


def test_witnesses_replay_on_the_reference_explorer() -> None:
    model = load(guarded(3, starved=True))
    ref = explore_reference(model)
    red = por_preemption(model)
    assert any(r.trace for r in red.results)
    for r in red.results:
        if r.trace:
            replay(ref, r.trace)


def test_a_loop_restarting_the_composite_is_followed() -> None:
    # `c` wins only in the second round of the `:;` (after `w` starts it again): the up-set
    # of "the right side wins" must follow the restart
    text = (
        "controller W() { terminates; }\ncontroller F() { terminates; may fail; }\n"
        "controller N() { inputs In; terminates; needs In; }\n"
        "process main() {\n instantiated_processes { a instof F(); c instof W(); w instof W();"
        " s instof W(); }\n internal_event_actions { (s , ((a # c) :; w)) }\n}\n"
    )
    assert _same_as_flat(load(text))


def test_a_never_winning_side_fails_with_the_nearest_win_of_the_other() -> None:
    model = load(guarded(3, starved=True))
    assert _same_as_flat(model)
    red = por_preemption(model)
    fails = [r for r in red.results if r.status.value == "fail"]
    assert fails and all(r.trace for r in fails)


def _broken(monkeypatch: pytest.MonkeyPatch, how: str) -> None:
    if how == "events-order":
        # expand in the order of controller events (as the flat explorer does) instead of
        # by distance: a goal is then closed at the first occurrence found, maybe not the
        # nearest
        monkeypatch.setattr(pp, "Builder", lambda lay, ordered=True: por.Builder(lay))
    elif how == "no-upset":
        # treat every goal as independent of the events: explore what D1 needs for one
        # enabled event only
        def upset(self: object, stub: por_stubborn.Stubborn, vec: bytes) -> set[int] | None:
            del self, vec
            return {stub.enabled[0][0]} if stub.enabled else set()

        monkeypatch.setattr(pp._Search, "upset", upset)
    else:
        raise AssertionError(how)


# a `#` at the root whose left side is a group with a `#` of its own, beside two more (found
# by the random strategy against the events-order bug, then kept)
_NESTED = "".join(f"controller {n}() {{ {b} }}\n" for n, b in TYPES.items()) + (
    "process G() {\n instantiated_processes { s instof S(); n instof N(); w instof A(); }\n"
    " internal_connections(s, l) { s, Out -> n, In; }\n internal_event_actions { s[l] # n }\n}\n"
    "process H() {\n instantiated_processes { r instof RF(); t instof M(); v instof T(); }\n"
    " internal_event_actions { r # t }\n}\n"
    "process P() {\n instantiated_processes { x instof T(); g instof G(); }\n"
    " internal_event_actions { g , x }\n}\n"
    "process main() {\n instantiated_processes { g0 instof G(); p1 instof P(); h2 instof H();"
    " h3 instof H(); }\n internal_event_actions { (g0) # (p1 , h2 , h3) }\n}\n"
)

_CATCHES: dict[str, str] = {"events-order": _NESTED, "no-upset": guarded(2, starved=True)}


@pytest.mark.parametrize("how", sorted(_CATCHES))
def test_a_deliberately_broken_reduction_is_caught(monkeypatch: pytest.MonkeyPatch, how: str) -> None:
    model = load(_CATCHES[how])
    assert _same_as_flat(model)  # the real reduction agrees
    _broken(monkeypatch, how)
    with pytest.raises(AssertionError):
        _same_as_flat(model)


def test_state_limit_gives_partial_verdicts() -> None:
    model = load(guarded(4, starved=True))
    red = por_preemption(model, max_states=10)
    assert not red.lts.complete
    assert all(r.partial or r.status.value == "fail" for r in red.results)


def test_shared_family_has_no_dis_and_stops_at_once() -> None:
    model = load(shared(6))
    red = por_preemption(model)
    assert red.goals == 0 and red.lts.n_states < 20
    assert [r.message for r in red.results] == ["no `#` composite in the spec"]


@pytest.mark.parametrize(
    ("bad", "why"), [("main.m", "controller, not a process group"), ("nowhere", "no instance")]
)
def test_bad_root_is_a_clear_error(bad: str, why: str) -> None:
    model = load(shared(2))
    with pytest.raises(ValueError, match=why):
        por_preemption(model, bad)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(specs())
def test_dca_check_past_the_limit_gives_the_flat_verdicts_by_stubborn_sets(text: str) -> None:
    # the flat exploration stopped at a limit below its size: where the reductions finish
    # within it, their deadlock and preemption verdicts are the complete flat engine's
    model = load(text)
    full = run_checks(model, engine=Engine.FLAT, max_states=_LIMIT)
    size = full.lts_sizes["main"]["states"]
    if not full.complete or size < 20:
        return
    cut = run_checks(model, engine=Engine.AUTO, max_states=size // 2)
    if cut.complete:
        return  # decided compositionally: test_compose_differential's business
    decided = cut.engines["main"].decided_by
    for check in (CheckName.DEADLOCK, CheckName.PREEMPTION):
        if decided[check.value] != "stubborn sets":
            continue
        got = sorted(_key(r) for r in cut.all_results if r.check is check)
        want = sorted(_key(r) for r in full.all_results if r.check is check)
        if check is CheckName.DEADLOCK and len(want) > 1:
            continue  # ties among equally near deadlocks: test_por compares their distances
        assert got == want, (check, text)
        for r in cut.all_results:
            if r.check is check and r.trace:
                replay(full.ltss["main"], r.trace)
