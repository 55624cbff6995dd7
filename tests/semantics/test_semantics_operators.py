"""One test per rule of §4.2 (``docs/language.md``), with exact expected chains.

Chains are written with the root prefix dropped (``start(a)`` is ``start(main.a)``).
A chain is the controller event and the complete reaction it causes.
"""

from __future__ import annotations

from semantics.lts import Side
from tests.support.builders import (
    chain_end,
    chains,
    complete_traces,
    event,
    first_stable,
    lts_of,
    spec_text,
)

INIT = ["start(main)"]


def stable_chains(text: str) -> tuple[list[list[str]], dict[int, list[list[str]]]]:
    lts = lts_of(text)
    ch = chains(lts)
    return ch[lts.initial], ch


def test_idle_controller_starts_and_runs_until_the_world_ends_it() -> None:
    lts = lts_of(spec_text("a", a=""))
    assert complete_traces(lts) == {("start(main)", "start(a)", "done(a)", "done(main)")}


def test_par_reacts_left_then_right_and_ends_when_both_have() -> None:
    lts = lts_of(spec_text("a , b", a="", b=""))
    assert complete_traces(lts) == {
        (*INIT, "start(a)", "start(b)", "done(a)", "done(b)", "done(main)"),
        (*INIT, "start(a)", "start(b)", "done(b)", "done(a)", "done(main)"),
    }


def test_par_is_failed_if_either_side_failed_but_waits_for_both() -> None:
    lts = lts_of(spec_text("a , b", a="", b="may fail;"))
    traces = complete_traces(lts)
    # b failing does not end the composition: a still has to end.
    assert (*INIT, "start(a)", "start(b)", "fail(b)", "done(a)", "fail(main)") in traces
    assert (*INIT, "start(a)", "start(b)", "done(a)", "fail(b)", "fail(main)") in traces
    assert all(t[-1] == "fail(main)" for t in traces if "fail(b)" in t)
    assert all(t[-1] == "done(main)" for t in traces if "fail(b)" not in t)


def test_seq_continues_with_q_after_p_succeeds() -> None:
    lts = lts_of(spec_text("a ; b", a="", b=""))
    assert complete_traces(lts) == {(*INIT, "start(a)", "done(a)", "start(b)", "done(b)", "done(main)")}


def test_seq_continues_with_q_after_p_fails_and_ends_as_q_ends() -> None:
    lts = lts_of(spec_text("a ; b", a="may fail;", b=""))
    assert (*INIT, "start(a)", "fail(a)", "start(b)", "done(b)", "done(main)") in complete_traces(lts)


def test_cond_continues_with_q_only_after_p_succeeds() -> None:
    lts = lts_of(spec_text("a : b", a="may fail;", b="may fail;"))
    assert complete_traces(lts) == {
        (*INIT, "start(a)", "done(a)", "start(b)", "done(b)", "done(main)"),
        (*INIT, "start(a)", "done(a)", "start(b)", "fail(b)", "fail(main)"),
        # P failed: the whole is failed and Q never starts.
        (*INIT, "start(a)", "fail(a)", "fail(main)"),
    }


def test_dis_left_side_wins_and_aborts_the_right() -> None:
    first, ch = stable_chains(spec_text("a # b", a="", b="may terminate;"))
    assert first == [[*INIT, "start(a)", "start(b)"]]
    s = first_stable(lts_of(spec_text("a # b", a="", b="may terminate;")))
    assert ["done(a)", "stop(b)", "done(main)"] in ch[s]


def test_dis_right_side_wins_and_aborts_the_left_with_the_right_result() -> None:
    text = spec_text("a # b", a="", b="may terminate; may fail;")
    lts = lts_of(text)
    ch = chains(lts)[first_stable(lts)]
    assert ["done(b)", "stop(a)", "done(main)"] in ch
    assert ["fail(b)", "stop(a)", "fail(main)"] in ch
    winners = {(lts.transitions[p.transition].label.instance, p.winner) for p in lts.preemptions}
    assert winners == {("main.a", Side.LEFT), ("main.b", Side.RIGHT)}


def test_dis_left_priority_when_both_sides_end_in_one_reaction() -> None:
    # One controller bound to both sides (concurrent use): its done ends both at once.
    lts = lts_of(spec_text("a # a", a=""))
    assert complete_traces(lts) == {(*INIT, "start(a)", "start(a)", "done(a)", "done(main)")}
    (p,) = lts.preemptions
    assert p.winner is Side.LEFT


def test_dis_left_that_ends_on_start_means_the_right_never_starts() -> None:
    text = """
    controller B(h) { }
    process E() { }
    process main() {
        instantiated_processes { e instof E(); b instof B("h"); }
        internal_event_actions { e # b }
    }
    """
    lts = lts_of(text)
    assert complete_traces(lts) == {(*INIT, "start(e)", "done(e)", "done(main)")}
    (p,) = lts.preemptions
    assert p.winner is Side.LEFT and p.transition == 0  # decided in the first reaction


def test_rec_runs_q_after_p_and_restarts_p_after_q() -> None:
    lts = lts_of(spec_text("a :; b", a="may fail;", b="may fail;"))
    ch = chains(lts)
    s_a = first_stable(lts)
    assert ch[lts.initial] == [[*INIT, "start(a)"]]
    assert sorted(ch[s_a]) == [["done(a)", "start(b)"], ["fail(a)", "fail(main)"]]
    s_b = chain_end(lts, event(lts, s_a, "done(a)"))
    # Q ending either way restarts P: back to the very same stable configuration.
    assert sorted(ch[s_b]) == [["done(b)", "start(a)"], ["fail(b)", "start(a)"]]
    for t in lts.out[s_b]:
        assert chain_end(lts, t) == s_a


def test_rec_never_ends_ok() -> None:
    lts = lts_of(spec_text("a :; b", a="may fail;", b="may fail;"))
    assert {s.root.value for s in lts.states if s.root.ended} == {"failed"}


def test_rec_of_empty_groups_diverges_as_a_cycle_of_chain_states() -> None:
    text = """
    process E() { }
    process F() { }
    process main() {
        instantiated_processes { e instof E(); f instof F(); }
        internal_event_actions { e :; f }
    }
    """
    lts = lts_of(text)
    assert not any(s.stable for s in lts.states)
    assert all(len(row) == 1 for row in lts.out)
    labels = []
    s = lts.initial
    for _ in range(12):
        (t,) = lts.out[s]
        labels.append(str(lts.transitions[t].label).replace("main.", ""))
        s = lts.transitions[t].dst
    assert labels == ["start(main)"] + ["start(e)", "done(e)", "start(f)", "done(f)"] * 2 + [
        "start(e)",
        "done(e)",
        "start(f)",
    ]


def test_precedence_in_a_term_follows_the_parser() -> None:
    # a , b ; c  is  a , (b ; c): c starts after b alone.
    lts = lts_of(spec_text("a , b ; c", a="", b="", c=""))
    assert (*INIT, "start(a)", "start(b)", "done(b)", "start(c)", "done(c)", "done(a)", "done(main)") in (
        complete_traces(lts)
    )


def test_what_an_abort_leaves_unstarted_never_starts() -> None:
    lts = lts_of(spec_text("(k # (a ; b)) ; c", k="", a="may terminate;", b="", c=""))
    traces = complete_traces(lts)
    aborted = (*INIT, "start(k)", "start(a)", "done(k)", "stop(a)", "start(c)", "done(c)", "done(main)")
    assert aborted in traces
    assert not any(
        "start(b)" in t[t.index("done(k)") :] for t in traces if "done(k)" in t
    ), "b started after the abort"
