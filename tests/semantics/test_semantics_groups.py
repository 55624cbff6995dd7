"""Groups and aborts (§4.1, §4.2): starting a group, reporting its end to the parent,
a fresh copy of its term at every start, empty terms, and the order of ``stop``s."""

from __future__ import annotations

from semantics.explore import explore
from semantics.lts import LabelKind
from tests.support.builders import (
    chain_end,
    chains,
    complete_traces,
    event,
    first_stable,
    lts_of,
    model_of,
)

CTRLS = """
controller T(h) { }
controller F(h) { may fail; }
controller K(h) { may terminate; }
"""


def test_group_starts_then_its_term_and_reports_done_to_its_parent() -> None:
    text = CTRLS + """
    process G() { instantiated_processes { x instof T("h"); y instof T("h"); }
        internal_event_actions { x ; y } }
    process main() { instantiated_processes { g instof G(); z instof T("h"); }
        internal_event_actions { g ; z } }
    """
    assert complete_traces(lts_of(text)) == {
        (
            "start(main)", "start(g)", "start(g.x)", "done(g.x)", "start(g.y)", "done(g.y)",
            "done(g)", "start(z)", "done(z)", "done(main)",
        )
    }


def test_nested_group_failure_is_reported_as_fail_of_each_group() -> None:
    text = CTRLS + """
    process Inner() { instantiated_processes { f instof F("h"); } internal_event_actions { f } }
    process Outer() { instantiated_processes { i instof Inner(); } internal_event_actions { i : i } }
    process main() { instantiated_processes { o instof Outer(); t instof T("h"); }
        internal_event_actions { o ; t } }
    """
    traces = complete_traces(lts_of(text))
    assert (
        "start(main)", "start(o)", "start(o.i)", "start(o.i.f)", "fail(o.i.f)", "fail(o.i)", "fail(o)",
        "start(t)", "done(t)", "done(main)",
    ) in traces
    # done: the second `i` is a fresh copy of Inner's term (f starts again).
    assert (
        "start(main)", "start(o)", "start(o.i)", "start(o.i.f)", "done(o.i.f)", "done(o.i)",
        "start(o.i)", "start(o.i.f)", "done(o.i.f)", "done(o.i)", "done(o)",
        "start(t)", "done(t)", "done(main)",
    ) in traces


def test_group_term_is_a_fresh_copy_each_time_the_group_starts() -> None:
    # G's term is x ; y. Restarted by :; it begins again at x, not where it ended.
    text = CTRLS + """
    process G() { instantiated_processes { x instof T("h"); y instof T("h"); }
        internal_event_actions { x ; y } }
    process main() { instantiated_processes { g instof G(); f instof F("h"); }
        internal_event_actions { f :; g } }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    s1 = chain_end(lts, event(lts, s0, "done(f)"))
    s2 = chain_end(lts, event(lts, s1, "done(g.x)"))
    assert chains(lts)[s2] == [["done(g.y)", "done(g)", "start(f)"]]
    assert chain_end(lts, event(lts, s2, "done(g.y)")) == s0
    s3 = chain_end(lts, event(lts, s0, "done(f)"))
    assert s3 == s1 and chains(lts)[s1] == [["done(g.x)", "start(g.y)"]]


def test_empty_group_ends_ok_as_soon_as_it_starts() -> None:
    text = CTRLS + """
    process E() { }
    process main() { instantiated_processes { e instof E(); t instof T("h"); }
        internal_event_actions { e ; t } }
    """
    assert complete_traces(lts_of(text)) == {
        ("start(main)", "start(e)", "done(e)", "start(t)", "done(t)", "done(main)")
    }


def test_root_with_empty_term_goes_straight_to_a_final_state() -> None:
    lts = lts_of("process main() { }")
    assert [str(t.label) for t in lts.transitions] == ["start(main)", "done(main)"]
    final = lts.transitions[-1].dst
    assert lts.states[final].stable and lts.states[final].root.value == "done"
    assert lts.out[final] == ()


def test_abort_stops_running_instances_in_post_order_left_to_right() -> None:
    text = CTRLS + """
    process G() {
        instantiated_processes { d1 instof K("h"); d2 instof K("h"); d3 instof K("h"); }
        internal_event_actions { d1 , (d2 ; d3) }
    }
    process main() {
        instantiated_processes {
            k instof T("h"); c instof K("h"); g instof G(); e instof K("h"); n instof K("h");
        }
        internal_event_actions { k # ((c , g) , (e , (n ; c))) }
    }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    chain = [c for c in chains(lts)[s0] if c[0] == "done(k)"]
    # Children before their group, left to right; d3 and the second c never started.
    assert chain == [["done(k)", "stop(c)", "stop(g.d1)", "stop(g.d2)", "stop(g)", "stop(e)", "stop(n)",
                      "done(main)"]]


def test_right_winner_aborts_the_left_in_the_same_order() -> None:
    text = CTRLS + """
    process G() { instantiated_processes { d1 instof K("h"); d2 instof K("h"); }
        internal_event_actions { d1 , d2 } }
    process main() {
        instantiated_processes { k instof T("h"); c instof K("h"); g instof G(); }
        internal_event_actions { (g , c) # k }
    }
    """
    lts = lts_of(text)
    chain = [c for c in chains(lts)[first_stable(lts)] if c[0] == "done(k)"]
    assert chain == [["done(k)", "stop(g.d1)", "stop(g.d2)", "stop(g)", "stop(c)", "done(main)"]]


def test_abort_of_a_group_whose_term_has_partly_ended() -> None:
    text = CTRLS + """
    process G() { instantiated_processes { a instof T("h"); b instof K("h"); }
        internal_event_actions { a ; b } }
    process main() { instantiated_processes { g instof G(); k instof T("h"); }
        internal_event_actions { k # g } }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    s1 = chain_end(lts, event(lts, s0, "done(g.a)"))
    assert [c for c in chains(lts)[s1] if c[0] == "done(k)"] == [
        ["done(k)", "stop(g.b)", "stop(g)", "done(main)"]
    ]


def test_group_events_carry_the_position_of_the_group_leaf_in_its_parent() -> None:
    text = CTRLS + """
    process G() { instantiated_processes { a instof T("h"); } internal_event_actions { a } }
    process main() { instantiated_processes { g instof G(); } internal_event_actions { g } }
    """
    m = model_of(text)
    lts = explore(m)
    by_label = {str(t.label): t for t in lts.transitions}
    g_leaf = m.group_types["main"].term
    a_leaf = m.group_types["G"].term
    assert g_leaf is not None and a_leaf is not None
    assert by_label["start(main)"].pos is None and by_label["done(main)"].pos is None
    assert by_label["start(main.g)"].pos == g_leaf.pos
    assert by_label["done(main.g)"].pos == g_leaf.pos
    assert by_label["start(main.g.a)"].pos == a_leaf.pos
    assert by_label["done(main.g.a)"].pos == a_leaf.pos and by_label["done(main.g.a)"].world
    assert m.positions[a_leaf.pos].text == "a"
    assert not any(t.world for t in lts.transitions if t.label.kind is LabelKind.START)
