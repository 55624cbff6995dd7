"""Concurrent use (``a, a``) on the runtime: regressions found by the stateful conformance test.

Each case runs a spec on the embedded runtime with puppet controllers, does one world
event, and compares the labels with both the literal expectation (worked out by hand
from ``semantics/rules.py``) and the LTS chain after that event.
"""

from __future__ import annotations

from dcagen.runtime import RunStatus
from tests.runtime.runtime_helpers import LtsFollower, deployment_of_text, lts_of_model, puppet_runtime

BOTH_SIDES_IN_ONE_REACTION = """
controller C0(h) { outputs Out; terminates; }
controller C1(h) { inputs In; terminates; needs In; }
controller C2(h) { runs forever; }
process main() {
  instantiated_processes { c0 instof C0("h1"); c1 instof C1("h1"); c2 instof C2("h1"); }
  internal_event_actions { ((c0 # c2) , (c2 # c0)) }
}
"""


def run_events(text: str, events: list[str]) -> tuple[list[str], list[str], RunStatus]:
    """Start ``text``, do ``events`` (``done(path)``/``fail(path)``); the runtime's labels, the
    LTS's labels (both including the events) and the runtime's final status."""
    model, dep = deployment_of_text(text)
    follow = LtsFollower(lts_of_model(model))
    rt = puppet_runtime(dep)
    rt.init()
    rt.start()
    expected, follow.state = follow.chain_from(follow.lts.initial, None)
    for ev in events:
        kind, rest = ev.split("(", 1)
        proc = rt.controllers[rest[:-1]]
        if kind == "done":
            proc.impl.done(None)
        else:
            proc.impl.fail("scripted failure")
        chain, follow.state = follow.chain_from(follow.state, ev)
        expected += chain
    return rt.recorder.labels(), expected, rt.run(until=0.0).status


def test_disabling_decided_after_the_stop_it_sees() -> None:
    # c0's done ends both c0 leaves ✓. The left `#` wins with c0 and stops c2, which ends
    # the c2 leaf of the right `#` ✗ in the same reaction; the walk from the root meets
    # that `#` afterwards with both sides ended, so its left side (c2, ✗) wins: main fails.
    got, lts, status = run_events(BOTH_SIDES_IN_ONE_REACTION, ["done(main.c0)"])
    start = ["start(main)", "start(main.c0)", "start(main.c2)", "start(main.c2)", "start(main.c0)"]
    assert lts == [*start, "done(main.c0)", "stop(main.c2)", "fail(main)"]
    assert got == lts
    assert status is RunStatus.FAILED


def test_mirrored_disabling_follows_the_lts() -> None:
    # Mirrored: the first `#` met is won by c0 on its right, the second by c0 on its left.
    text = BOTH_SIDES_IN_ONE_REACTION.replace("((c0 # c2) , (c2 # c0))", "((c2 # c0) , (c0 # c2))")
    got, lts, status = run_events(text, ["done(main.c0)"])
    assert lts[-3:] == ["done(main.c0)", "stop(main.c2)", "done(main)"]
    assert got == lts
    assert status is RunStatus.DONE


GROUP_ENDS_IN_ITS_SECOND_WALK = """
controller A(h) { }
process Empty() { }
process Sub() { instantiated_processes { x instof A("h"); y instof A("h"); e instof Empty(); }
                internal_event_actions { (y ; e) , (x # y) } }
process main() {
  instantiated_processes { g instof Sub(); a instof A("h"); }
  internal_event_actions { (g # a) , (a # g) }
}
"""


def test_group_end_is_met_at_the_leaf_of_the_walk_that_ends_it() -> None:
    # done(x) stops y, whose other leaf is behind the walk: Sub's term ends only in its
    # second walk, which main's walk makes at the second leaf bound to g (in `a # g`). So
    # `a # g` is decided first (g wins, a stopped), then `g # a` in the next walk (g wins).
    got, lts, status = run_events(GROUP_ENDS_IN_ITS_SECOND_WALK, ["done(main.g.x)"])
    assert lts[-7:] == [
        "done(main.g.x)",
        "stop(main.g.y)",
        "start(main.g.e)",
        "done(main.g.e)",
        "done(main.g)",
        "stop(main.a)",
        "done(main)",
    ]
    assert got == lts
    assert status is RunStatus.DONE


GROUP_START_NEEDS_TWO_WALKS = """
controller A(h) { }
process Empty() { }
process Sub() { instantiated_processes { a instof A("h"); e instof Empty(); }
                internal_event_actions { a , (a # e) } }
process main() {
  instantiated_processes { g instof Sub(); b instof A("h"); }
  internal_event_actions { g , b }
}
"""


def test_group_start_with_work_left_waits_for_the_next_walk() -> None:
    # Starting g stops a (e wins at once), whose first leaf is behind the walk: g's term
    # ends only in its second walk, after main's first walk has started b.
    got, lts, _ = run_events(GROUP_START_NEEDS_TWO_WALKS, [])
    assert lts[-3:] == ["stop(main.g.a)", "start(main.b)", "fail(main.g)"]
    assert got == lts
