"""The animator's core (dcaverify/animate): events, reactions with their rules, undo, the
tree, and agreement with the explored LTS."""

from __future__ import annotations

import random

import pytest

from dcaverify.animate import Session, SessionError
from semantics.explore import explore
from semantics.inline import load_inline


def session(term: str) -> Session:
    r = load_inline(term)
    assert r.model is not None, r.diagnostics
    return Session(r.model, lts=explore(r.model))


def test_events_are_numbered_as_the_lts_orders_controller_events() -> None:
    s = session("a , b! ; c")
    assert [e.label for e in s.events] == ["done(a)", "done(b)", "fail(b)"]
    assert s.state is not None and s.lts is not None
    world = [str(s.lts.transitions[t].label) for t in s.lts.out[s.state] if s.lts.transitions[t].world]
    assert world == ["done(main.a)", "done(main.b)", "fail(main.b)"]


def test_each_reaction_step_names_its_rule() -> None:
    s = session("a , b ; c # d")
    r = s.fire("done(b)")
    assert r.labels == ("done(b)", "start(c)", "start(d)")
    assert "its left side has ended ✓, so its right side starts" in r.steps[1].rule
    assert r.steps[1].rule.startswith("`;` (1:7)")
    r = s.fire("done(c)")
    stop = next(x for x in r.steps if x.label == "stop(d)")
    assert stop.rule.startswith("`#` (1:11): its left side ended ✓ first, so its right side is stopped")
    assert "children before their group" in stop.rule
    endings = [x.rule for x in r.steps if x.label is None]
    assert any(e.startswith("`#` (1:11) ends ✓") for e in endings)


def test_conditional_failure_and_recursion_rules() -> None:
    s = session("a! : b ; c")
    r = s.fire("fail(a)")
    notes = [x.rule for x in r.steps if x.label is None]
    assert any("its left side failed, so its right side never starts" in n for n in notes)
    assert r.labels == ("fail(a)", "start(c)")
    s = session("a :; b")
    s.fire("done(a)")
    r = s.fire("done(b)")
    assert r.labels == ("done(b)", "start(a)")
    assert "the loop starts again from its left side" in r.steps[1].rule


def test_groups_report_their_end_and_stops_inside_groups_say_so() -> None:
    s = session("a ; b")
    s.step(1)
    r = s.step(1)
    assert r.labels[-1] == "done(main)" and "the run is over" in r.steps[-1].rule
    assert s.ended and s.events == ()
    with pytest.raises(SessionError):
        s.step(1)


def test_undo_goes_back_and_the_state_follows() -> None:
    s = session("a # b")
    first = s.state
    s.fire("done(b)")
    assert s.ended and s.depth == 1
    s.undo()
    assert s.state == first and s.depth == 0 and [e.label for e in s.events] == ["done(a)", "done(b)"]
    with pytest.raises(SessionError, match="nothing to undo"):
        s.undo()
    with pytest.raises(SessionError, match="no event 7"):
        s.step(7)
    with pytest.raises(SessionError, match="not possible now"):
        s.fire("done(zz)")


def test_blocked_controllers_say_why() -> None:
    s = session("b>x ; a<x , c~")
    assert {b.instance for b in s.blocked} == {"c"}
    s2 = session("a<x")
    (why,) = s2.blocked
    assert "no connection feeds" in why.reason
    s.fire("done(b)")
    reasons = {b.instance: b.reason for b in s.blocked}
    assert "active only while b runs" in reasons["a"] and "runs forever" in reasons["c"]


def test_the_tree_shows_statuses_and_chains_as_one_node() -> None:
    s = session("a , b , c ; d")
    top = s.tree().children[0]
    assert top.text == "," and [c.text for c in top.children] == ["a", "b", ";"]
    assert top.children[2].children[1].status == "idle"
    s.fire("done(c)")
    assert s.tree().children[0].children[2].children[0].status == "ok"


TERMS_OPS = [",", ";", "#", ":", ":;"]


def _random_term(rng: random.Random, depth: int) -> str:
    if depth == 0 or rng.random() < 0.3:
        return rng.choice("abcd") + rng.choice(["", "", "!", "?"])
    op = rng.choice(TERMS_OPS)
    return f"({_random_term(rng, depth - 1)} {op} {_random_term(rng, depth - 1)})"


def test_random_walks_agree_with_the_lts_and_every_label_has_a_rule() -> None:
    rng = random.Random(13)
    for _ in range(40):
        term = _random_term(rng, 3)
        r = load_inline(term)
        if r.model is None:
            continue
        s = Session(r.model, lts=explore(r.model))  # disagreement with the LTS raises
        for _step in range(8):
            for st in s.last.steps:
                assert st.rule and not st.rule.startswith(("started", "aborted", "the group ended")), (
                    term,
                    st,
                )
            if not s.events:
                break
            if s.depth and rng.random() < 0.2:
                s.undo()
            else:
                s.step(rng.randint(1, len(s.events)))
