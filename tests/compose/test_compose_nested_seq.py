"""A ``;`` or ``:`` inside a nest group, expanded into its leaves (``decompose(...,
nested_dis=True)``): the compositional engine against the flat one on random specs whose
operands run sequence groups (the same verdicts, every witness a flat run as near as the
flat one; where a sequence group is followed down, the checks decided compositionally),
and a test of the tests (the strategy draws such operands on most specs, with a mix of
verdicts), and hand-written cases with their exact verdicts (among them the one the
differential test found). The same comparison over the compositional engine's own strategy
(roots ``;``, ``:``, ``:;``, watchdogs) is ``test_compose_nested_dis.py``'s."""

from __future__ import annotations

import re
from collections import Counter
from unittest import mock

import pytest
from hypothesis import HealthCheck, event, given, settings

from benchmarks.bench_scale import robots_spec
from dcaverify.compose import conflict, engine, nonterm_fold
from dcaverify.compose.context import Ctx
from dcaverify.compose.tree import End
from dcaverify.verdict import CheckName, Status, WitnessStep
from dcaverify.verify import Engine, VerifyReport, run_checks
from semantics.model import Bin, Model
from semantics.operators import Op
from tests.compose.nested_seq_support import expands_nested_seq, has_seq_operand, nested_seq_specs
from tests.compose.test_compose_nested_dis import _MAX, _found, compare, decided_where_expanded
from tests.verifier.verifier_support import load

#: a spec whose operand ``s`` runs the sequence group ``(a , b) ; (c)``: followed down once
#: the engine follows sequence groups (then most drawn specs must expand one too)
_CANONICAL = (
    "controller T() { terminates; }\n"
    "process Seq() { instantiated_processes { a instof T(); b instof T(); c instof T(); }"
    " internal_event_actions { (a , b) ; (c) } }\n"
    "process main() { instantiated_processes { s instof Seq(); x instof T(); }"
    " internal_event_actions { s , x } }\n"
)


def compare_seq(text: str) -> tuple[VerifyReport, VerifyReport]:
    """:func:`~tests.compose.test_compose_nested_dis.compare` (the same verdicts, every
    witness a flat run as near as the flat one), and — where a sequence group is followed
    down — the checks it decides decided compositionally (what is left to the flat engine,
    the note says why), as ``compare`` asserts where a nested ``#`` is expanded."""
    model = load(text)
    (root,) = model.roots
    expanded = expands_nested_seq(model, root)
    flat, comp = compare(text)
    if expanded:
        decided_where_expanded(comp, root, text)
    return flat, comp


@pytest.mark.timeout(120)
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nested_seq_specs())
def test_the_nested_seq_expansion_gives_the_flat_engines_verdicts(text: str) -> None:
    model = load(text)
    event("nested sequence expanded" if expands_nested_seq(model, model.roots[0]) else "not expanded")
    compare_seq(text)


#: a controller inside an instance of the drawn sequence group `Seq` (`main.s0.b1`, `main.t.s2.a0x`)
_IN_SEQ = re.compile(r"\.s\d+\.")
#: the `Seq` instance a controller's path lies in
_SEQ_INST = re.compile(r"(.*?\.s\d+)\.")


def _features(model: Model, flat: VerifyReport) -> set[str]:
    """The cases of the module docstring of :mod:`tests.compose.nested_seq_support` that a
    drawn spec shows (read off its model and its flat verdicts)."""
    out: set[str] = set()
    term = model.group_types["Seq"].term
    if isinstance(term, Bin) and term.op is Op.COND:
        out.add("`:` phases")
    if sum(i.type_name == "Seq" for i in model.instances.values()) >= 2:
        out.add("several Seq")
    if any(model.instances[g].type_name == "Seq" for g in model.runs_forever):
        out.add("Seq runs forever")
    for r in flat.all_results:
        bad = r.status is not Status.PASS
        if r.check is CheckName.DEAD_CODE and bad and _IN_SEQ.search(r.subject):
            out.add("dead code in a later phase")
        if r.check is CheckName.RESOURCE_CONFLICT and bad:
            # two controllers of one `Seq` instance run together: in one phase
            seqs = [_SEQ_INST.match(c) for c in r.subject.split(": ", 1)[1].split(", ")]
            if len(seqs) == 2 and all(seqs) and len({m[1] for m in seqs if m}) == 1:
                out.add("conflict inside a phase")
        if r.check is CheckName.DEADLOCK and bad:
            out.add("deadlock")
        if r.check is CheckName.PROPERTY and _IN_SEQ.search(r.message):
            out.add("property inside Seq")
    return out


@pytest.mark.timeout(60)
def test_the_strategy_draws_sequence_groups_on_a_good_share_with_a_mix_of_verdicts() -> None:
    """A test of the tests: on a fixed sequence of drawn specs, most have an operand that is
    (or lies in) a sequence group; where the engine follows sequence groups (it follows the
    canonical one), most are expanded; each case of the strategy's docstring comes up; and
    the flat verdicts are mixed (each check passes and fails or warns)."""
    seen: Counter[str] = Counter()

    @settings(max_examples=150, derandomize=True, database=None, deadline=None)
    @given(nested_seq_specs())
    def draw(text: str) -> None:
        model = load(text)
        (root,) = model.roots
        seen["specs"] += 1
        seen["sequence operand"] += has_seq_operand(model, root)
        seen["expanded"] += expands_nested_seq(model, root)
        flat = run_checks(model, engine=Engine.FLAT, max_states=_MAX)
        seen.update(_features(model, flat))
        for r in flat.all_results:
            seen[f"{r.check.value} {'pass' if r.status is Status.PASS else 'not'}"] += 1

    draw()
    assert seen["sequence operand"] >= seen["specs"] * 2 // 3, seen
    assert seen["expanded"] <= seen["sequence operand"], seen
    assert expands_nested_seq(load(_CANONICAL), "main")
    # about two thirds of random draws; hypothesis's fixed sequence starts with small specs
    assert seen["expanded"] >= seen["specs"] * 2 // 5, seen
    for case in (
        "`:` phases",
        "several Seq",
        "Seq runs forever",
        "dead code in a later phase",
        "conflict inside a phase",
        "deadlock",
        "property inside Seq",
    ):
        assert seen[case] >= seen["specs"] // 20, (case, seen)
    for check in ("deadlock", "preemption", "resource-conflict", "dead-code", "non-termination", "property"):
        assert seen[f"{check} pass"] and seen[f"{check} not"], seen


# hand-written cases ----------------------------------------------------------------------

_DECLS = (
    "controller T() { terminates; }\ncontroller TF() { terminates; may fail; }\n"
    "controller R() { runs forever; }\ncontroller N() { inputs In; terminates; needs In; }\n"
    "controller A() { terminates; uses arm; }\n"
)


def _spec(seq: str, insts: str, root: str = "s , x", x: str = "T", props: str = "") -> str:
    """``Seq`` runs ``seq`` over ``insts``; ``main`` runs ``root`` over instances ``s`` (and
    ``s2``, where ``root`` names it) of ``Seq`` and a controller ``x`` of type ``x``, with the
    user properties ``props``."""
    two = " s2 instof Seq();" if "s2" in root else ""
    return (
        _DECLS
        + f"process Seq() {{ instantiated_processes {{ {insts} }} internal_event_actions {{ {seq} }} }}\n"
        + f"process main() {{ instantiated_processes {{ s instof Seq();{two} x instof {x}(); }}"
        + f" internal_event_actions {{ {root} }}"
        + (f" properties {{ {props} }}" if props else "")
        + " }\n"
    )


def test_a_phase_that_cannot_end_leaves_the_next_phase_dead_code() -> None:
    flat, comp = compare_seq(_spec("(a , b) ; (c)", "a instof R(); b instof T(); c instof T();"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.DEAD_CODE) == [("warn", "main.s.c")]
        assert _found(rep, CheckName.NON_TERMINATION) == [("fail", "main")]
        assert _found(rep, CheckName.DEADLOCK) == [("pass", "main")]


def test_arm_users_in_different_phases_never_conflict_in_the_same_phase_they_do() -> None:
    flat, comp = compare_seq(_spec("(a) ; (b)", "a instof A(); b instof A();"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.RESOURCE_CONFLICT) == [("pass", "main")]
    flat, comp = compare_seq(_spec("(a , b) ; (c)", "a instof A(); b instof A(); c instof T();"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.RESOURCE_CONFLICT) == [("fail", "arm: main.s.a, main.s.b")]


def test_two_sequence_groups_conflict_across_their_phases() -> None:
    """``s`` and ``s2`` run side by side: each one's ``a`` and ``b`` overlap with both of the
    other's (never with their own)."""
    flat, comp = compare_seq(_spec("(a) ; (b)", "a instof A(); b instof A();", root="s , s2"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.RESOURCE_CONFLICT) == [
            ("fail", f"arm: main.s.{p}, main.s2.{q}") for p in "ab" for q in "ab"
        ]


def test_a_failing_part_under_cond_ends_the_group_and_a_needy_controller_beside_deadlocks() -> None:
    """``(a) : (b , c)``, ``a`` may fail: its ✗ ends ``s`` ✗ (``b`` and ``c`` not started),
    the nearest deadlock; ``x`` waits for ever."""
    text = _spec("(a) : (b , c)", "a instof TF(); b instof T(); c instof T();", x="N")
    for rep in compare_seq(text):
        assert _found(rep, CheckName.DEADLOCK) == [("fail", "main.x")]
        (r,) = [r for r in rep.all_results if r.check is CheckName.DEADLOCK]
        assert r.trace[-2:] == ("fail(main.s.a)", "fail(main.s)"), r.trace
        assert _found(rep, CheckName.DEAD_CODE) == [("pass", "main")]


def test_a_root_property_over_two_phases_holds_over_one_phase_it_is_violated() -> None:
    prop = "never running(s.a) && running(s.b);"
    flat, comp = compare_seq(_spec("(a) ; (b)", "a instof T(); b instof T();", props=prop))
    for rep in (flat, comp):
        assert _found(rep, CheckName.PROPERTY) == [("pass", f"main: {prop[:-1]}")]
    flat, comp = compare_seq(_spec("(a , b) ; (c)", "a instof T(); b instof T(); c instof T();", props=prop))
    for rep in (flat, comp):
        assert _found(rep, CheckName.PROPERTY) == [("fail", f"main: {prop[:-1]}")]


def test_the_property_of_a_group_in_a_part_that_never_starts_is_reported() -> None:
    """Found by the differential test: ``(c0) ; (g)``, ``c0`` waits for ever, so ``g`` never
    starts; ``g``'s own property holds (nothing of it ever runs), and the compositional
    engine must say so too, not drop it."""
    text = _DECLS + (
        "process G() { instantiated_processes { a instof R(); b instof A(); }"
        " internal_event_actions { (a) ; (b) } properties { never running(a) && running(b); } }\n"
        "process main() { instantiated_processes { c0 instof N(); g instof G(); }"
        " internal_event_actions { (c0) ; (g) } }\n"
    )
    for rep in compare_seq(text):
        assert _found(rep, CheckName.PROPERTY) == [("pass", "main.g: never running(a) && running(b)")]


_SENSED = (
    "controller S() {{ outputs Out; runs forever; }}\n"
    "process Seq() {{ instantiated_processes {{ a0 instof {a0}(); b0s instof S(); b0n instof N();"
    " b1 instof A(); }} internal_connections(b0s, l) {{ b0s, Out -> b0n, In; }}"
    " internal_event_actions {{ (a0) ; ((b0s[l] # b0n) , b1) }} }}\n"
    "process main() {{ instantiated_processes {{ s0 instof Seq(); x instof T(); }}"
    " internal_event_actions {{ s0 , x }} properties {{ never running(s0.b0s) && running(s0.b0n); }} }}\n"
)


@pytest.mark.parametrize(("a0", "status"), [("R", "pass"), ("T", "fail")])
def test_a_property_inside_a_later_phase_is_decided_where_it_starts_or_never_does(
    a0: str, status: str
) -> None:
    """Found by the differential test: a property over one part of the second phase. When
    the first phase never ends (``a0`` runs for ever) the part never starts and the property
    holds (the engine crashed there); when it ends, the violation's witness is the whole
    chain that starts the phase, as the flat one (it was cut after the part's own steps)."""
    text = _DECLS + _SENSED.format(a0=a0)
    for rep in compare_seq(text):
        assert _found(rep, CheckName.PROPERTY) == [(status, "main: never running(s0.b0s) && running(s0.b0n)")]


def test_a_rounds_group_beside_another_operand_cycles_through_both_phases_as_the_flat_engine_says() -> None:
    """``s`` runs ``(a , c) :; (b)`` beside ``x``: ``a`` may fail (ending ``s`` ✗), else ``b``
    runs and ``a , c`` start again — the one flat component through both phases, a weakly
    fair cycle; its witness is the flat one, step for step, the lasso through ``s``'s
    restart."""
    text = _spec("(a , c) :; (b)", "a instof TF(); b instof A(); c instof T();", x="A")
    flat, comp = compare_seq(text)
    (f,) = [r for r in flat.all_results if r.check is CheckName.NON_TERMINATION]
    (c,) = [r for r in comp.all_results if r.check is CheckName.NON_TERMINATION]
    assert c.message == f.message and c.trace == f.trace and c.cycle_start == f.cycle_start
    assert "starts again each time its right side ends" in c.message
    assert c.trace[c.cycle_start :] == (
        "done(main.s.a)", "done(main.s.c)", "start(main.s.b)", "done(main.s.b)",
        "start(main.s.a)", "start(main.s.c)",
    )  # fmt: skip


def test_a_component_through_both_phases_left_out_is_caught() -> None:
    """Without the rounds' component (and with the combinations in it taken for components of
    their own), the fair cycle through both phases goes unreported."""
    text = _spec("(a , c) :; (b)", "a instof TF(); b instof A(); c instof T();", x="A")
    compare_seq(text)
    with (
        mock.patch.object(nonterm_fold, "through_both", lambda ctx, g: False),
        pytest.raises(AssertionError, match="non-termination"),
    ):
        compare_seq(text)


# at a size the flat engine cannot hold -------------------------------------------------


@pytest.mark.timeout(120)
def test_robots_whose_branches_run_in_rounds_are_decided_by_the_default_engine() -> None:
    """``robot1 , robot2 , robot3``, each ``(find1 : place1 , … , find20 : place20) :;
    reset``: followed down phase by phase, every check decided; the rounds never end unless
    a find fails, so a weakly fair run repeats them."""
    text = (
        robots_spec(3, 20)
        .replace("internal_event_actions { find1", "internal_event_actions { (find1")
        .replace("place20 }", "place20) :; reset }")
    )
    text = text.replace(
        "instantiated_processes { find1", "instantiated_processes { reset instof Find(); find1"
    )
    rep = run_checks(load(text), engine=Engine.AUTO)
    info = rep.engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}, info.note
    assert rep.complete and info.compositional["operands"] == 3 * 21  # 20 branches and `reset`
    (nt,) = [r for r in rep.all_results if r.check is CheckName.NON_TERMINATION]
    assert nt.status is Status.FAIL and "starts again each time its right side ends" in nt.message
    assert nt.cycle_start is not None


@pytest.mark.timeout(120)
def test_three_robots_with_twenty_branches_in_a_middle_phase_are_decided_by_the_default_engine() -> None:
    """``robot1 , robot2 , robot3``, each ``init ; (find1 : place1 , … , find20 : place20) ;
    cleanup`` with an arm of its own: one robot alone has more states than the probe allows,
    so the engine follows each robot down phase by phase, and decides every check."""
    rep = run_checks(load(robots_spec(3, 20, phases=True)), engine=Engine.AUTO)
    info = rep.engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}, info.note
    assert rep.complete and "nested `;`" in info.split
    assert info.compositional["operands"] == 3 * 22
    for check in (
        CheckName.DEADLOCK,
        CheckName.NON_TERMINATION,
        CheckName.DEAD_CODE,
        CheckName.CONCURRENT_USE,
    ):
        assert _found(rep, check) == [("pass", "main")], check
    conflicts = [r for r in rep.all_results if r.check is CheckName.RESOURCE_CONFLICT]
    # the placing actions of one robot overlap (its own arm), never those of two robots
    assert sorted((r.subject, r.overlaps_total) for r in conflicts) == [
        (f"arm{j}: 20 controllers", 190) for j in (1, 2, 3)
    ]
    for r in conflicts:
        # the witness ends the robot's `init` first: its branches start only after it
        j = r.subject[3]
        assert r.trace.index(f"done(main.robot{j}.init)") < r.trace.index(f"start(main.robot{j}.place1)")


# the comparison catches planted bugs ------------------------------------------------------

_PHASES = _spec("(a , b) ; (c , d)", "a instof T(); b instof A(); c instof A(); d instof T();", x="A")


def test_a_witness_that_forgets_the_next_phases_first_chain_is_caught() -> None:
    """A phase's end without the next phase's first chain: the witness never reaches what
    it claims (``c`` of the second phase running)."""
    compare_seq(_PHASES)
    real = Ctx._group_end

    def forgetful(self: Ctx, e: End, running: set[str], like: WitnessStep) -> list[WitnessStep]:
        return [] if e.enter is not None else real(self, e, running, like)

    with (
        mock.patch.object(Ctx, "_group_end", forgetful),
        pytest.raises(AssertionError, match=r"main\.s\.c"),  # a witness that never starts `c`
    ):
        compare_seq(_PHASES)


def test_a_later_phase_reported_started_when_it_never_is_is_caught() -> None:
    """The operands of a phase that never starts taken for started: dead code is missed."""
    text = _spec("(a , b) ; (c)", "a instof R(); b instof T(); c instof T();")
    compare_seq(text)
    with (
        mock.patch.object(engine, "unstarted", lambda ctx: frozenset()),
        pytest.raises(AssertionError, match="only flat"),
    ):
        compare_seq(text)


def test_a_distance_without_the_phases_before_is_caught() -> None:
    """A later phase's operands reached as if their phase had started with the head: the
    nearest overlap across two robots is then another pair than the flat one's."""
    text = _spec("(a) ; (b , c)", "a instof T(); b instof A(); c instof T();", root="s , s2 , x", x="T")
    compare_seq(text)
    with (
        mock.patch.object(conflict, "_enter", lambda ctx, k: 0),
        pytest.raises(AssertionError, match="resource-conflict"),
    ):
        compare_seq(text)
