"""The shape of the LTS (§4.5), concurrent use, records, limits and the explorer's API."""

from __future__ import annotations

import pytest

from semantics.explore import explore
from semantics.lts import LabelKind, RootStatus, Side
from tests.support.builders import (
    chain_end,
    chains,
    complete_traces,
    event,
    first_stable,
    lts_of,
    model_of,
    spec_text,
)


def test_initial_state_is_the_idle_root_and_its_one_chain_is_the_first_reaction() -> None:
    lts = lts_of(spec_text("a , b", a="", b=""))
    init = lts.states[lts.initial]
    assert lts.initial == 0 and not init.stable
    assert init.root is RootStatus.IDLE and init.running == frozenset()
    assert chains(lts)[0] == [["start(main)", "start(a)", "start(b)"]]
    t0 = lts.transitions[lts.out[0][0]]
    assert t0.pos is None and not t0.world


def test_states_inside_a_chain_are_not_stable_and_have_one_successor() -> None:
    lts = lts_of(spec_text("a ; (b , c)", a="", b="", c=""))
    s0 = first_stable(lts)
    t = event(lts, s0, "done(a)")
    mid1 = lts.transitions[t].dst
    assert not lts.states[mid1].stable and len(lts.out[mid1]) == 1
    assert lts.states[mid1].running == {"main"}
    mid2 = lts.transitions[lts.out[mid1][0]].dst
    assert lts.states[mid2].running == {"main", "main.b"}
    end = chain_end(lts, t)
    assert lts.states[end].stable and lts.states[end].running == {"main", "main.b", "main.c"}


def test_end_of_the_root_leads_to_a_final_state_shared_by_all_runs() -> None:
    lts = lts_of(spec_text("a , b", a="may fail;", b="may fail;"))
    finals = [s for s, info in enumerate(lts.states) if info.root.ended]
    assert {lts.states[s].root for s in finals} == {RootStatus.DONE, RootStatus.FAILED}
    assert len(finals) == 2
    for s in finals:
        assert lts.out[s] == () and lts.states[s].stable and lts.states[s].running == frozenset()
        assert all(lts.transitions[t].label.instance == "main" for t in lts.into[s])


def test_controller_events_are_world_transitions_and_only_they_are() -> None:
    lts = lts_of(spec_text("a # (b : c)", a="may fail;", b="may fail;", c=""))
    for t in lts.transitions:
        src_stable = lts.states[t.src].stable
        assert t.world == src_stable
        if t.world:
            assert t.label.kind in (LabelKind.DONE, LabelKind.FAIL)


def test_positions_of_controller_events_and_stops_are_their_leaves() -> None:
    m = model_of(spec_text("a # b", a="", b="may terminate;"))
    lts = explore(m)
    text_of = {str(t.label): m.positions[t.pos].text for t in lts.transitions if t.pos is not None}
    assert text_of["done(main.a)"] == "a" and text_of["stop(main.b)"] == "b"
    assert text_of["done(main.b)"] == "b" and text_of["stop(main.a)"] == "a"


def test_preemption_records_point_at_the_chain_and_the_operator() -> None:
    m = model_of(spec_text("c ; (a # b)", a="", b="may terminate;", c=""))
    lts = explore(m)
    assert len(lts.preemptions) == 2
    for p in lts.preemptions:
        t = lts.transitions[p.transition]
        assert t.world and p.group == "main"
        assert m.positions[p.pos].text.strip("()") == "a # b"
        winner = "main.a" if p.winner is Side.LEFT else "main.b"
        assert t.label.instance == winner


def test_nested_preemptions_in_a_group_name_the_group() -> None:
    text = """
    controller T(h) { }
    controller K(h) { may terminate; }
    process G() { instantiated_processes { x instof T("h"); y instof K("h"); }
        internal_event_actions { x # y } }
    process main() { instantiated_processes { g instof G(); k instof K("h"); }
        internal_event_actions { g # k } }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    t = event(lts, s0, "done(g.x)")
    decided = [(p.group, p.winner) for p in lts.preemptions if p.transition == t]
    assert decided == [("main.g", Side.LEFT), ("main", Side.LEFT)]
    assert chains(lts)[s0][0] == ["done(g.x)", "stop(g.y)", "done(g)", "stop(k)", "done(main)"]


# ---------------------------------------------------------------- concurrent use
def test_concurrent_start_is_recorded_and_binds_to_the_one_running_process() -> None:
    lts = lts_of(spec_text("a , a", a=""))
    assert complete_traces(lts) == {("start(main)", "start(a)", "start(a)", "done(a)", "done(main)")}
    (cs,) = lts.concurrent_starts
    assert cs.instance == "main.a" and str(lts.transitions[cs.transition].label) == "start(main.a)"
    assert cs.transition == 2  # the second start(a)


def test_stop_of_a_shared_instance_ends_every_leaf_bound_to_it() -> None:
    # b's done aborts the left a; the right a is the same process, so it ends ✗ too.
    lts = lts_of(spec_text("(a # b) , a", a="", b="may terminate;"))
    s0 = first_stable(lts)
    assert chains(lts)[s0] == [["done(a)", "stop(b)", "done(main)"], ["done(b)", "stop(a)", "fail(main)"]]


def test_sequential_reuse_is_not_concurrent() -> None:
    lts = lts_of(spec_text("a ; a", a=""))
    assert lts.concurrent_starts == ()
    assert complete_traces(lts) == {
        ("start(main)", "start(a)", "done(a)", "start(a)", "done(a)", "done(main)")
    }


def test_concurrent_use_of_a_group_does_not_restart_its_term() -> None:
    text = """
    controller T(h) { }
    process G() { instantiated_processes { x instof T("h"); } internal_event_actions { x } }
    process main() { instantiated_processes { g instof G(); } internal_event_actions { g , g } }
    """
    lts = lts_of(text)
    assert complete_traces(lts) == {
        ("start(main)", "start(g)", "start(g.x)", "start(g)", "done(g.x)", "done(g)", "done(main)")
    }
    assert [c.instance for c in lts.concurrent_starts] == ["main.g"]


# ---------------------------------------------------------------- API
def test_state_limit_marks_the_lts_incomplete() -> None:
    m = model_of(spec_text("a , b , c", a="may fail;", b="may fail;", c="may fail;"))
    full = explore(m)
    assert full.complete
    cut = explore(m, max_states=5)
    assert not cut.complete and 5 <= cut.n_states < full.n_states


def test_exploration_is_deterministic() -> None:
    m = model_of(spec_text("(a :; b) # (c , d)", a="may fail;", b="", c="may terminate;", d="may fail;"))
    assert explore(m) == explore(m)


def test_progress_bar_does_not_change_the_result(capsys: pytest.CaptureFixture[str]) -> None:
    m = model_of(spec_text("a , b", a="may fail;", b="may fail;"))
    assert explore(m, progress=True) == explore(m)
    assert capsys.readouterr().out == ""


def test_bad_root_and_bad_limit_are_clear_errors() -> None:
    m = model_of(spec_text("a", a=""))
    with pytest.raises(ValueError, match="no instance 'nope'"):
        explore(m, "nope")
    with pytest.raises(ValueError, match="controller, not a process group"):
        explore(m, "main.a")
    with pytest.raises(ValueError, match="max_states"):
        explore(m, max_states=0)


def test_explicit_root_of_a_model_with_several_roots() -> None:
    text = """
    controller T(h) { }
    process A() { instantiated_processes { x instof T("h"); } internal_event_actions { x } }
    process B() { instantiated_processes { y instof T("h"); } internal_event_actions { y ; y } }
    """
    m = model_of(text)
    assert set(m.roots) == {"A", "B"}
    assert complete_traces(explore(m, "B")) == {
        ("start(B)", "start(B.y)", "done(B.y)", "start(B.y)", "done(B.y)", "done(B)")
    }


def test_a_thousand_concurrent_branches_explore_without_recursion_trouble() -> None:
    n = 1000
    insts = " ".join(f'a{i} instof T("h");' for i in range(n))
    term = " , ".join(f"a{i}" for i in range(n))
    text = (
        "controller T(h) { runs forever; may fail; }\n"
        f'process main() {{ instantiated_processes {{ k instof T("h"); {insts} }}\n'
        f"    internal_event_actions {{ k # ({term}) }} }}"
    )
    lts = explore(model_of(text), max_states=3000)
    assert not lts.complete
    s0 = first_stable(lts)
    assert len(lts.states[s0].running) == n + 2
    assert len(lts.out[s0]) == n + 1  # a fail per controller
    first = chains(lts)[s0][0]
    assert first[0] == "fail(k)" and first[1:3] == ["stop(a0)", "stop(a1)"] and len(first) == n + 2
