"""Each check on small specs, with exact verdicts and exact (shortest) witness traces."""

from __future__ import annotations

import dataclasses

from dcaverify.checks.concurrent_use import check_concurrent_use
from dcaverify.checks.dead_code import check_dead_code
from dcaverify.checks.deadlock import check_deadlock, deadlock_states
from dcaverify.checks.nontermination import check_nontermination
from dcaverify.checks.preemption import can_end, check_preemption, rule_violations
from dcaverify.checks.resource_conflict import check_resource_conflict
from dcaverify.verdict import CheckName, Status
from semantics.lts import Label, LabelKind
from semantics.model import Bin
from tests.verifier.verifier_support import load_lts, replay

STEP = "controller Step(h) { terminates; }\n"
RISKY = "controller Risky(h) { terminates; may fail; }\n"
FOREVER = "controller Forever(h) { runs forever; }\n"
MAYBE = "controller Maybe(h) { may terminate; }\n"
PRODUCER = "controller Producer(h) { outputs Out; terminates; }\n"
CONSUMER = "controller Consumer(h) { inputs In; terminates; needs In; }\n"


def spec(decls: str, instances: dict[str, str], term: str, extra: str = "") -> str:
    insts = " ".join(f'{n} instof {t}("h1");' for n, t in instances.items())
    return (
        f"{decls}process main() {{\n    instantiated_processes {{ {insts} }}\n{extra}"
        f"    internal_event_actions {{ {term} }}\n}}\n"
    )


def statuses(results: list) -> list[tuple[str, str]]:  # type: ignore[type-arg]
    return [(r.status.value, r.subject) for r in results]


# ------------------------------------------------------------------ deadlock
def test_deadlock_names_the_blocked_controller_and_port_with_the_shortest_trace() -> None:
    text = spec(
        PRODUCER + CONSUMER,
        {"p": "Producer", "c": "Consumer"},
        "p[l] ; c",
        "    internal_connections(p, l) { p, Out -> c, In; }\n",
    )
    model, lts = load_lts(text)
    [r] = check_deadlock(model, lts)
    assert (r.check, r.status, r.subject) == (CheckName.DEADLOCK, Status.FAIL, "main.c")
    assert r.trace == ("start(main)", "start(main.p)", "done(main.p)", "start(main.c)")
    assert "`main.c` waits for input `In`" in r.message
    end = replay(lts, r.trace)[-1]
    assert end in deadlock_states(model, lts)
    # the last step is located at the leaf `c` of the term
    assert r.steps[-1].span is not None and (r.steps[-1].span.line, r.steps[-1].span.column) == (6, 37)


def test_concurrent_feed_is_not_a_deadlock_until_the_producer_ends() -> None:
    text = spec(
        PRODUCER + CONSUMER,
        {"p": "Producer", "c": "Consumer"},
        "p[l], c",
        "    internal_connections(p, l) { p, Out -> c, In; }\n",
    )
    model, lts = load_lts(text)
    [r] = check_deadlock(model, lts)
    assert r.status is Status.FAIL
    assert r.trace == ("start(main)", "start(main.p)", "start(main.c)", "done(main.p)")


def test_stuck_with_only_runs_forever_controllers_is_non_termination_not_deadlock() -> None:
    model, lts = load_lts(spec(FOREVER + STEP, {"m": "Forever", "a": "Step"}, "a ; m"))
    assert statuses(check_deadlock(model, lts)) == [("pass", "main")]
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL and not r.intended
    assert r.trace == ("start(main)", "start(main.a)", "done(main.a)", "start(main.m)")
    assert "`main.m` (runs forever)" in r.message
    assert "can never end on any run" in r.message  # `m` will run for ever once `a` is done


def test_a_may_fail_controller_that_is_blocked_is_no_deadlock_but_need_not_fail() -> None:
    needy_risky = "controller NR(h) { inputs In; terminates; needs In; may fail; }\n"
    model, lts = load_lts(spec(needy_risky, {"n": "NR"}, "n"))
    assert statuses(check_deadlock(model, lts)) == [("pass", "main")]
    # `fail(n)` can end `main`, but fairness does not oblige a failure: the run may wait for ever.
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL and r.cycle_start is None
    assert r.trace == ("start(main)", "start(main.n)")
    assert "could still end" in r.message


# ------------------------------------------------------------------ non-termination
def test_fair_timer_ends_the_loop() -> None:
    model, lts = load_lts(spec(STEP, {"s": "Step", "a": "Step", "t": "Step"}, "(s :; a) # t"))
    assert statuses(check_nontermination(model, lts)) == [("pass", "main")]


def test_a_may_terminate_timer_need_not_end_the_loop() -> None:
    model, lts = load_lts(spec(STEP + MAYBE, {"s": "Step", "a": "Step", "t": "Maybe"}, "(s :; a) # t"))
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL
    assert r.cycle_start is not None
    prefix, cycle = r.trace[: r.cycle_start], r.trace[r.cycle_start :]
    assert prefix == ("start(main)", "start(main.s)", "start(main.t)")
    assert cycle == ("done(main.s)", "start(main.a)", "done(main.a)", "start(main.s)")
    visited = replay(lts, r.trace)
    assert visited[r.cycle_start] == visited[-1]


def test_loop_that_ends_only_by_failure_is_weakly_fair_non_termination() -> None:
    model, lts = load_lts(spec(RISKY + STEP, {"s": "Risky", "a": "Step"}, "s :; a"))
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL and r.cycle_start == 2
    assert r.trace == (
        "start(main)",
        "start(main.s)",
        "done(main.s)",
        "start(main.a)",
        "done(main.a)",
        "start(main.s)",
    )
    assert "`s :; a` in `main` starts again" in r.message


def test_a_lone_may_terminate_controller_may_never_end() -> None:
    model, lts = load_lts(spec(MAYBE, {"m": "Maybe"}, "m"))
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL and r.cycle_start is None
    assert r.trace == ("start(main)", "start(main.m)")
    assert "may wait" in r.message or "nothing has to happen" in r.message


def test_runs_forever_declared_on_the_root_is_intended() -> None:
    text = spec(FOREVER + STEP, {"m": "Forever", "a": "Step"}, "m, a", "    properties { runs forever; }\n")
    model, lts = load_lts(text)
    [r] = check_nontermination(model, lts)
    assert (r.status, r.intended) == (Status.WARN, True)
    assert "declared intended" in r.message and "`main`" in r.message


def test_runs_forever_declared_on_the_cause_is_intended_and_a_separate_defect_is_not() -> None:
    text = (
        FOREVER + STEP + RISKY + "process Motion(h) { instantiated_processes { m instof Forever(h); }\n"
        "  internal_event_actions { m }\n  properties { runs forever; } }\n"
        + spec("", {"motion": "Motion", "s": "Risky", "a": "Step"}, "motion # (s :; a)")
    )
    model, lts = load_lts(text)
    results = check_nontermination(model, lts)
    # `motion` never ends and is declared; the loop never ends either, outside `motion`'s doing?
    # No: `motion` runs throughout, so every never-ending run is explained by it.
    assert [(r.status, r.intended) for r in results] == [(Status.WARN, True)]


def test_undeclared_group_not_explained_by_a_declared_sibling_that_ended() -> None:
    text = (
        FOREVER + STEP + "process Quick(h) { instantiated_processes { q instof Step(h); }\n"
        "  internal_event_actions { q }\n  properties { runs forever; } }\n"
        + spec("", {"quick": "Quick", "m": "Forever"}, "quick ; m")
    )
    model, lts = load_lts(text)
    [r] = check_nontermination(model, lts)
    assert (r.status, r.intended) == (Status.FAIL, False)


def test_divergent_reaction_never_ends() -> None:
    empty = "process Nothing() { internal_event_actions { } }\n"
    text = empty + spec(STEP, {"e": "Nothing", "f": "Nothing"}, "e :; f").replace('"h1"', "")
    model, lts = load_lts(text)
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL and r.cycle_start is not None


# ------------------------------------------------------------------ preemption
def test_race_both_sides_win() -> None:
    model, lts = load_lts(spec(STEP, {"a": "Step", "b": "Step"}, "a # b"))
    [r] = check_preemption(model, lts)
    assert (r.status, r.subject) == (Status.PASS, "main: a # b")


def test_activity_that_cannot_end_is_a_warning() -> None:
    model, lts = load_lts(
        spec(STEP + FOREVER, {"hit": "Step", "f": "Forever", "g": "Forever"}, "hit # (f, g)")
    )
    [r] = check_preemption(model, lts)
    assert (r.status, r.subject) == (Status.WARN, "main: hit # (f, g)")
    assert "cannot end by itself" in r.message
    assert r.trace == (
        "start(main)",
        "start(main.hit)",
        "start(main.f)",
        "start(main.g)",
        "done(main.hit)",
        "stop(main.f)",
        "stop(main.g)",
        "done(main)",
    )


def test_side_that_can_end_but_never_wins_is_a_failure() -> None:
    model, lts = load_lts(spec(STEP + CONSUMER, {"a": "Step", "c": "Consumer"}, "a # c"))
    [r] = check_preemption(model, lts)
    assert r.status is Status.FAIL
    assert "right side `c` never wins" in r.message


def test_composite_never_reached_is_a_warning() -> None:
    model, lts = load_lts(spec(STEP + FOREVER, {"m": "Forever", "a": "Step", "b": "Step"}, "m ; (a # b)"))
    [r] = check_preemption(model, lts)
    assert r.status is Status.WARN and "never reached" in r.message


def test_can_end_by_the_declarations() -> None:
    cases = {
        "a, f, r": (False, False),  # `,` ends when both sides have, and `f` never ends
        "a, r": (True, True),
        "f # r": (True, True),
        "r :; a": (False, True),  # a recurrence ends only when its left side fails
        "a :; r": (False, False),
        "r : f": (False, True),
        "f ; a": (False, False),
    }
    for term_text, expected in cases.items():
        model, _ = load_lts(
            spec(STEP + FOREVER + RISKY, {"a": "Step", "f": "Forever", "r": "Risky"}, term_text)
        )
        term = model.term_of("main")
        assert isinstance(term, Bin)
        assert can_end(model, "main", term) == expected, term_text


def test_winner_loser_rule_violation_is_detected_on_a_broken_lts() -> None:
    model, lts = load_lts(spec(STEP + FOREVER, {"hit": "Step", "f": "Forever"}, "hit # f"))
    [pre] = lts.preemptions
    node = model.term_of("main")
    assert isinstance(node, Bin)
    assert rule_violations(model, lts, pre, node) == []
    # An implementation that forgets to stop the loser: replace stop(main.f) by tau.
    broken = tuple(
        dataclasses.replace(t, label=Label(LabelKind.TAU)) if str(t.label) == "stop(main.f)" else t
        for t in lts.transitions
    )
    bad = dataclasses.replace(lts, transitions=broken)
    problems = rule_violations(model, bad, pre, node)
    assert problems == [
        "`done(main)` ends the composite's group before the losing side is stopped",
        "`main.f` of the losing side is never stopped",
    ]
    [r] = [r for r in check_preemption(model, bad) if r.status is Status.FAIL]
    assert "winner/loser rule is broken" in r.message
    assert r.trace[-3:] == ("done(main.hit)", "tau", "done(main)")


def test_loser_acting_after_the_decision_is_detected() -> None:
    model, lts = load_lts(spec(STEP + FOREVER, {"hit": "Step", "f": "Forever"}, "hit # f"))
    [pre] = lts.preemptions
    node = model.term_of("main")
    assert isinstance(node, Bin)
    broken = tuple(
        dataclasses.replace(t, label=Label(LabelKind.DONE, "main.f")) if str(t.label) == "stop(main.f)" else t
        for t in lts.transitions
    )
    problems = rule_violations(model, dataclasses.replace(lts, transitions=broken), pre, node)
    assert "`done(main.f)` of the losing side happens after the decision, before it is stopped" in problems


# ------------------------------------------------------------------ concurrent use, resources, dead code
def test_concurrent_use_shortest_witness_ends_with_the_second_start() -> None:
    model, lts = load_lts(spec(STEP, {"a": "Step"}, "a, a"))
    [r] = check_concurrent_use(model, lts)
    assert (r.status, r.subject) == (Status.FAIL, "main.a")
    assert r.trace == ("start(main)", "start(main.a)", "start(main.a)")
    assert r.steps[-1].transition in {cs.transition for cs in lts.concurrent_starts}


def test_resource_conflict_and_its_absence() -> None:
    arm = "controller Arm(h) { terminates; uses arm; }\n"
    model, lts = load_lts(spec(arm, {"a": "Arm", "b": "Arm"}, "a, b"))
    [r] = check_resource_conflict(model, lts)
    assert (r.status, r.subject) == (Status.FAIL, "arm: main.a, main.b")
    assert r.trace == ("start(main)", "start(main.a)", "start(main.b)")
    model, lts = load_lts(spec(arm, {"a": "Arm", "b": "Arm"}, "a ; b"))
    assert statuses(check_resource_conflict(model, lts)) == [("pass", "main")]


def test_dead_code_reports_the_topmost_never_started_instance() -> None:
    text = (
        FOREVER
        + STEP
        + "process Tail(h) { instantiated_processes { t instof Step(h); } internal_event_actions { t } }\n"
        + spec("", {"m": "Forever", "tail": "Tail"}, "m ; tail")
    )
    model, lts = load_lts(text)
    [r] = check_dead_code(model, lts)
    assert (r.status, r.subject) == (Status.WARN, "main.tail")
    assert "nor the 1 instance below it" in r.message
    model, lts = load_lts(spec(STEP, {"a": "Step"}, "a"))
    assert statuses(check_dead_code(model, lts)) == [("pass", "main")]


# ------------------------------------------------------------------ partial LTS
def test_every_check_is_honest_about_a_partial_lts() -> None:
    from dcaverify.verify import CHECKS
    from semantics.explore import explore

    text = spec(STEP + FOREVER, {"a": "Step", "b": "Step", "c": "Step", "d": "Step"}, "(a # b), c, d")
    model, _ = load_lts(text)
    lts = explore(model, max_states=4)
    assert not lts.complete
    for name, check in CHECKS.items():
        if name is CheckName.PROPERTY:
            continue
        results = check(model, lts)
        assert results, name
        assert all(r.status is not Status.PASS for r in results), name
        assert any("state limit reached, the result is partial" in r.message for r in results), name


def test_undecided_composite_fails_when_something_follows_it() -> None:
    model, lts = load_lts(spec(STEP + FOREVER, {"f": "Forever", "g": "Forever", "a": "Step"}, "(f # g) ; a"))
    [r] = check_preemption(model, lts)
    assert (r.status, r.subject) == (Status.FAIL, "main: f # g")
    assert "neither side ever wins" in r.message and "what follows it never starts: `a`" in r.message
    assert r.trace == ("start(main)", "start(main.f)", "start(main.g)")
    model, lts = load_lts(spec(FOREVER, {"f": "Forever", "g": "Forever"}, "f # g"))
    [r] = check_preemption(model, lts)
    assert r.status is Status.WARN and "neither side ever wins" in r.message


def _followed_by_an_outer_race(term: str) -> None:
    """``a``, ``b`` run forever, ``c``, ``d`` terminate; ``d`` follows the inner ``a # b``,
    which never ends, but starts once ``c`` wins the outer ``#``."""
    text = spec(STEP + FOREVER, {"a": "Forever", "b": "Forever", "c": "Step", "d": "Step"}, term)
    model, lts = load_lts(text)
    by_subject = {r.subject: r for r in check_preemption(model, lts)}
    inner = by_subject["main: a # b"]
    assert inner.status is Status.WARN, inner.message
    assert "never starts" not in inner.message
    assert "neither side ever wins" in inner.message
    assert "what follows it still starts" in inner.message and "`d`" in inner.message
    # the claim comes from the LTS: `d` is started on some run, after `c` wins
    [outer] = [r for s, r in by_subject.items() if s != "main: a # b"]
    tail = outer.trace[-4:]
    assert tail == ("done(main.c)", "stop(main.a)", "stop(main.b)", "start(main.d)"), outer.trace
    replay(lts, outer.trace)
    assert not any(r.failed for r in check_preemption(model, lts))


def test_what_follows_an_undecided_composite_is_judged_on_the_lts() -> None:
    _followed_by_an_outer_race("(a # b) # c ; d")


def test_what_follows_an_undecided_right_operand_is_judged_on_the_lts() -> None:
    _followed_by_an_outer_race("c # (a # b) ; d")


def test_what_follows_still_fails_when_no_run_starts_it() -> None:
    # the same shape, but `c` runs forever too: nothing ever ends the outer race, so `d` never starts
    insts = {"a": "Forever", "b": "Forever", "c": "Forever", "d": "Step"}
    text = spec(FOREVER + STEP, insts, "(a # b) # c ; d")
    model, lts = load_lts(text)
    by_subject = {r.subject: r for r in check_preemption(model, lts)}
    inner = by_subject["main: a # b"]
    assert inner.status is Status.FAIL and "what follows it never starts: `d`" in inner.message
    assert not any(t.label.instance == "main.d" for t in lts.transitions)


_EMPTY_GROUP = "process Nothing() { internal_event_actions { } }\n"


def _divergent(term: str) -> tuple:  # type: ignore[type-arg]
    text = _EMPTY_GROUP + spec(STEP, {"c": "Step", "e": "Nothing", "f": "Nothing"}, term)
    return load_lts(text.replace('Nothing("h1")', "Nothing()"))


def test_preemption_witness_into_a_divergent_reaction_is_a_lasso() -> None:
    model, lts = _divergent("c # (e :; f)")
    [r] = check_preemption(model, lts)
    assert r.status is Status.WARN and "neither side ever wins" in r.message
    assert "livelock" in r.message and "no controller event taking part" in r.message
    assert r.cycle_start is not None and len(r.trace) < 20, r.trace
    assert r.trace[: r.cycle_start] == (
        "start(main)",
        "start(main.c)",
        "start(main.e)",
        "done(main.e)",
        "start(main.f)",
        "done(main.f)",
    )
    cycle = r.trace[r.cycle_start :]
    assert cycle == ("start(main.e)", "done(main.e)", "start(main.f)", "done(main.f)")
    # the lasso is a run of the LTS: its cycle, entirely of non-stable states, returns where it began
    states = replay(lts, r.trace)
    assert states[r.cycle_start] == states[-1]
    assert not any(lts.states[s].stable for s in states[r.cycle_start :])


def test_non_termination_in_a_divergent_reaction_says_no_controller_can_act() -> None:
    model, lts = _divergent("c # (e :; f)")
    [r] = check_nontermination(model, lts)
    assert r.status is Status.FAIL and r.cycle_start is not None
    assert "livelock" in r.message and "no controller event taking part" in r.message
    assert "can end" not in r.message  # `c` terminates, but cannot act inside the reaction
    assert "`main.c`" in r.message and "unable to act" in r.message


def test_partial_verdicts_are_marked_and_real_violations_are_not() -> None:
    from dcaverify.verify import CHECKS
    from semantics.explore import explore

    text = spec(STEP, {"a": "Step", "b": "Step", "c": "Step", "d": "Step"}, "(a # b), c, d, a")
    model, _ = load_lts(text)
    lts = explore(model, max_states=6)
    assert not lts.complete
    results = [r for check in CHECKS.values() for r in check(model, lts)]
    # every absence claim is partial; the concurrent use of `a` found is a real run
    for r in results:
        assert r.partial == (r.status is not Status.FAIL), (r.check, r.status, r.message)
    [use] = [r for r in results if r.check is CheckName.CONCURRENT_USE and r.failed]
    replay(lts, use.trace)
    full = [r for check in CHECKS.values() for r in check(model, explore(model))]
    assert not any(r.partial for r in full)


# ------------------------------------------------------------------ hand-built LTSs
def test_checks_on_a_hand_built_lts() -> None:
    from semantics.lts import RootStatus
    from semantics.syntax import Termination
    from tests.verifier.verifier_support import controller, flat_model, make_lts, state

    model = flat_model(
        {
            "c": controller("Needy", needs=("In",)),
            "x": controller("Step"),
            "m": controller("M", Termination.RUNS_FOREVER),
        }
    )
    states = [
        state(stable=False, root=RootStatus.IDLE, running=()),
        state(stable=False, running=("main",)),
        state(running=("main", "main.c"), blocked=("main.c",)),
    ]
    edges = [(0, "start(main)", 1), (1, "start(main.c)", 2)]
    lts = make_lts(states, edges)
    [r] = check_deadlock(model, lts)
    assert (r.status, r.subject, r.trace) == (Status.FAIL, "main.c", ("start(main)", "start(main.c)"))
    # The same picture cut short by the state limit, with `x` able to end in the last state:
    # an unexplored state, not a deadlock.
    states[2] = state(running=("main", "main.c", "main.x"), enabled=("main.x",), blocked=("main.c",))
    partial = make_lts(states, edges, complete=False)
    [r] = check_deadlock(model, partial)
    assert r.status is Status.WARN and "partial" in r.message
    [r] = check_nontermination(model, partial)
    assert r.status is Status.WARN and "partial" in r.message


def test_declared_loop_is_intended_weakly_fair_non_termination() -> None:
    text = (
        RISKY
        + STEP
        + "process Loop(h) { instantiated_processes { s instof Risky(h); a instof Step(h); }\n"
        "  internal_event_actions { s :; a }\n  properties { runs forever; } }\n"
        + spec("", {"loop": "Loop"}, "loop")
    )
    model, lts = load_lts(text)
    [r] = check_nontermination(model, lts)
    assert (r.status, r.intended) == (Status.WARN, True)
    assert r.cycle_start is not None and "`main.loop` `runs forever`" in r.message
