"""A ``#`` inside a nest group, expanded into its leaves (``decompose(..., nested_dis=True)``):
the compositional engine against the flat one on random specs (the same verdicts, every
witness a flat run as near as the flat one), hand-written cases with their exact verdicts
(among them the ones the differential test found), three groups ``(w) # (b1 , … , b20)``
that the flat engine cannot hold, and planted bugs that the differential comparison
catches."""

from __future__ import annotations

import functools
import json
import re
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, event, given, settings

from dcacli.main import check_main
from dcaverify.checks.deadlock import deadlock_states
from dcaverify.compose import dis, structure
from dcaverify.compose.context import Ctx
from dcaverify.compose.tree import End
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from dcaverify.verify import Engine, VerifyReport, run_checks
from semantics.lts import Lts
from semantics.model import Model
from tests.compose.compose_support import (
    LOOP_SHAPES,
    SHAPES,
    WATCHDOG_SHAPES,
    preemption_as_near,
    specs,
    verdict_keys,
)
from tests.compose.nested_dis_support import expands_nested_dis, nested_dis_specs
from tests.verifier.verifier_support import load, replay

#: the checks decided compositionally when a nested `#` is expanded
_COMPOSED = ("deadlock", "preemption", "resource-conflict", "dead-code", "concurrent-use")
_MAX = 50_000


@contextmanager
def nested_dis() -> Iterator[None]:
    """``run_checks`` decomposes with ``nested_dis=True`` (on small specs it would not)."""
    with mock.patch("dcaverify.verify.decompose", functools.partial(structure.decompose, nested_dis=True)):
        yield


def _witness(lts: Lts, model: Model, flat: list[CheckResult], r: CheckResult) -> None:
    """``r``'s witness is a flat run that shows what it claims, as near as ``flat``'s (the
    flat results of the same check and subject)."""
    if not r.trace:
        return
    states = replay(lts, r.trace)
    if r.cycle_start is not None:  # a lasso closes
        assert states[r.cycle_start] == states[-1], r
    same = [f for f in flat if f.status is r.status and f.trace]
    nearest = same[0].trace if same else ()
    why = f"{r.check.value} `{r.subject}`: compositional {' '.join(r.trace)}\n  vs flat {' '.join(nearest)}"
    if r.check is CheckName.DEADLOCK:
        assert states[-1] in deadlock_states(model, lts), why
        assert len(r.trace) == len(nearest), why
    elif r.check is CheckName.PREEMPTION and same:
        assert any(preemption_as_near(lts, r.trace, f.trace) for f in same), why
    elif r.check is CheckName.RESOURCE_CONFLICT and not r.overlaps_total:
        a, b = r.subject.split(": ", 1)[1].split(", ")
        assert {a, b} <= lts.states[states[-1]].running, why
        assert len(r.trace) == len(nearest), why
    elif r.check is CheckName.CONCURRENT_USE:
        assert r.trace[-1] == f"start({r.subject})", why
        assert len(r.trace) == len(nearest), why
    elif r.check is CheckName.PROPERTY:
        assert len(r.trace) == len(nearest), why
    elif r.check is CheckName.NON_TERMINATION:
        an = analysis(lts)
        if "can never end" in r.message:
            assert states[-1] not in an.may_end, why
        else:
            assert states[-1] in an.can_end, why


def compare(text: str) -> tuple[VerifyReport, VerifyReport]:
    """The flat and the compositional (nested ``#`` expanded) reports of ``text``, after
    asserting that they give the same verdicts, that every compositional witness replays on
    the flat LTS as near as the flat one, and — where a nested ``#`` was expanded — that the
    checks it decides were decided compositionally."""
    model = load(text)
    (root,) = model.roots
    flat = run_checks(model, engine=Engine.FLAT, max_states=_MAX)
    assert flat.complete, f"the strategy keeps the flat LTS small: {flat.lts_sizes[root]} states\n{text}"
    with nested_dis():
        comp = run_checks(model, engine=Engine.COMPOSITIONAL, max_states=_MAX)
    mine, theirs = Counter(verdict_keys(comp)), Counter(verdict_keys(flat))
    assert mine == theirs, f"{text}\nonly compositional: {mine - theirs}\nonly flat: {theirs - mine}"
    lts = flat.ltss[root]
    by: dict[tuple[CheckName, str], list[CheckResult]] = {}
    for f in flat.all_results:
        by.setdefault((f.check, f.subject), []).append(f)
    for r in comp.all_results:
        _witness(lts, model, by.get((r.check, r.subject), []), r)
    if expands_nested_dis(model, root):
        decided_where_expanded(comp, root)
    return flat, comp


def decided_where_expanded(comp: VerifyReport, root: str, text: str = "") -> None:
    """Where a nest group was followed down, the checks it decides were decided
    compositionally, and what the engine left to the flat engine there, it says why."""
    info = comp.engines[root]
    for check in _COMPOSED:
        assert info.decided_by[check] == "compositional", (check, info.note, text)
    for check in ("non-termination", "property"):
        if info.decided_by[check] == "flat":
            assert f"{check} (" in info.note, (check, info.note, text)


@pytest.mark.timeout(60)
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nested_dis_specs())
def test_the_nested_dis_expansion_gives_the_flat_engines_verdicts(text: str) -> None:
    model = load(text)
    event("nested `#` expanded" if expands_nested_dis(model, model.roots[0]) else "not expanded")
    compare(text)


@pytest.mark.timeout(120)
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs((*SHAPES, *WATCHDOG_SHAPES, *LOOP_SHAPES)))
def test_nested_dis_groups_in_the_parts_of_a_root_sequence_are_followed_down_too(text: str) -> None:
    """The compositional engine's strategy (roots ``,``, ``#``, ``;``, ``:``, ``:;`` and
    watchdogs around a part; its nest groups run ``u # v`` or ``(x # y) , q``) with the
    nested ``#`` forced: the flat engine's verdicts, witnesses as near."""
    model = load(text)
    flat = run_checks(model, engine=Engine.FLAT, max_states=_MAX)
    if not flat.complete:
        return  # the strategy's rare large spec: nothing to compare with
    event("nested `#` expanded" if expands_nested_dis(model, model.roots[0]) else "not expanded")
    compare(text)


@pytest.mark.timeout(60)
def test_the_strategy_expands_a_nested_dis_on_a_good_share_with_a_mix_of_verdicts() -> None:
    """A test of the tests: on a fixed sequence of drawn specs, a nested ``#`` is expanded on
    most, and the flat verdicts are mixed (each check passes and fails or warns)."""
    seen: Counter[str] = Counter()

    @settings(max_examples=80, derandomize=True, database=None, deadline=None)
    @given(nested_dis_specs())
    def draw(text: str) -> None:
        model = load(text)
        seen["specs"] += 1
        seen["expanded"] += expands_nested_dis(model, model.roots[0])
        flat = run_checks(model, engine=Engine.FLAT, max_states=_MAX)
        for r in flat.all_results:
            seen[f"{r.check.value} {'pass' if r.status is Status.PASS else 'not'}"] += 1

    draw()
    assert seen["expanded"] >= seen["specs"] // 2, seen
    for check in ("deadlock", "preemption", "resource-conflict", "dead-code", "non-termination"):
        assert seen[f"{check} pass"] and seen[f"{check} not"], seen


# hand-written cases --------------------------------------------------------------------

_DECLS = (
    "controller T() { terminates; }\ncontroller R() { runs forever; }\n"
    "controller N() { inputs In; terminates; needs In; }\ncontroller A() { terminates; uses arm; }\n"
)


def _spec(w: str, b1: str, b2: str, root: str = "g , x", x: str = "T") -> str:
    """``G`` runs ``(w) # (b1 , b2)`` (of the given types); ``main`` runs ``root`` over
    instances ``g``, ``g1``, ``g2`` of ``G`` and a controller ``x``."""
    names = [n for n in ("g", "g1", "g2") if n in re.findall(r"\w+", root)]
    return (
        _DECLS
        + f"process G() {{ instantiated_processes {{ w instof {w}(); b1 instof {b1}(); b2 instof {b2}(); }}"
        " internal_event_actions { (w) # (b1 , b2) } }\n"
        "process main() { instantiated_processes { "
        + " ".join(f"{n} instof G();" for n in names)
        + f" x instof {x}(); }} internal_event_actions {{ {root} }} }}\n"
    )


def _found(rep: VerifyReport, check: CheckName) -> list[tuple[str, str]]:
    return sorted((r.status.value, r.subject) for r in rep.all_results if r.check is check)


def _message(rep: VerifyReport, check: CheckName) -> str:
    (r,) = [r for r in rep.all_results if r.check is check]
    return r.message


def test_a_needy_controller_inside_a_nested_dis_deadlocks_when_the_other_side_cannot_end() -> None:
    # w runs for ever: b1 waits for In for ever, nothing can happen
    flat, comp = compare(_spec("R", "N", "T"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.DEADLOCK) == [("fail", "main.g.b1")]
        assert _found(rep, CheckName.PREEMPTION) == [("warn", "main.g: w # (b1, b2)")]
        assert "neither side ever wins" in _message(rep, CheckName.PREEMPTION)


def test_no_deadlock_when_the_other_side_can_always_end_and_win() -> None:
    # w terminates: whatever b1 waits for, w's end wins and stops it, so nothing is stuck;
    # the right side never wins (b1 never ends)
    flat, comp = compare(_spec("T", "N", "T"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.DEADLOCK) == [("pass", "main")]
        assert _found(rep, CheckName.PREEMPTION) == [("fail", "main.g: w # (b1, b2)")]
        assert "the right side `b1, b2` never wins, although it can end by itself" in _message(
            rep, CheckName.PREEMPTION
        )
        assert _found(rep, CheckName.NON_TERMINATION) == [("pass", "main")]


def test_a_nested_dis_whose_left_side_cannot_end_never_wins() -> None:
    flat, comp = compare(_spec("R", "T", "T"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.PREEMPTION) == [("warn", "main.g: w # (b1, b2)")]
        assert "the left side `w` never wins: it cannot end by itself" in _message(rep, CheckName.PREEMPTION)
        assert _found(rep, CheckName.DEADLOCK) == [("pass", "main")]


def test_controllers_on_both_sides_of_a_nested_dis_conflict_on_their_resource() -> None:
    flat, comp = compare(_spec("A", "A", "T", x="A"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.RESOURCE_CONFLICT) == [
            ("fail", "arm: main.g.b1, main.g.w"),
            ("fail", "arm: main.g.b1, main.x"),
            ("fail", "arm: main.g.w, main.x"),
        ]
        assert _found(rep, CheckName.PREEMPTION) == [("pass", "main.g: w # (b1, b2)")]
        assert "either side can win" in _message(rep, CheckName.PREEMPTION)


def test_two_instances_of_a_nested_dis_group_share_one_exploration() -> None:
    flat, comp = compare(_spec("R", "T", "A", root="g1 , g2"))
    for rep in (flat, comp):
        assert _found(rep, CheckName.PREEMPTION) == [
            ("warn", "main.g1: w # (b1, b2)"),
            ("warn", "main.g2: w # (b1, b2)"),
        ]
        assert _found(rep, CheckName.RESOURCE_CONFLICT) == [("fail", "arm: main.g1.b2, main.g2.b2")]
    info = comp.engines["main"].compositional
    # g1's leaves w, b1, b2 and g2's, renamed: three explorations
    assert info["operands"] == 6 and info["distinct"] == 3


def test_a_nested_dis_under_a_root_dis_is_expanded_too() -> None:
    """``(x) # (g)``: ``g`` never ends (``w`` runs for ever, ``b1`` waits for ever), so ``x``
    always wins the root's ``#``, and stops ``g``."""
    text = _spec("R", "N", "A", root="(x) # (g)", x="A")
    flat, comp = compare(text)
    model = load(text)
    dec = structure.decompose(model, "main", nested_dis=True)
    assert isinstance(dec, structure.Decomposition)
    assert [(op.children, op.sides) for op in dec.operands] == [
        (("main.x",), ()),
        (("main.g.w",), (0,)),
        (("main.g.b1",), (1,)),
        (("main.g.b2",), (1,)),
    ]
    for rep in (flat, comp):
        assert _found(rep, CheckName.PREEMPTION) == [
            ("fail", "main: x # g"),
            ("warn", "main.g: w # (b1, b2)"),
        ]
        assert _found(rep, CheckName.DEADLOCK) == [("pass", "main")]
        assert _found(rep, CheckName.RESOURCE_CONFLICT) == [("fail", "arm: main.g.b2, main.x")]


# the nearest end of a nested `#`: found by the differential test, kept as cases ------------

_SIDES = (
    "process G() { instantiated_processes { a instof T(); b instof T(); r0 instof T(); r1 instof T();"
    " r2 instof T(); } internal_event_actions { (a ; b) # (r0 , r1 , r2) } }\n"
)


def _ends_as(text: str, check: CheckName, chain: tuple[str, ...]) -> None:
    """Both engines' witness of ``check`` on ``text`` (one each) ends with ``chain``."""
    for rep in compare(text):
        (r,) = [r for r in rep.all_results if r.check is check and r.trace]
        assert r.trace[-len(chain) :] == chain, r.trace


def _main(insts: str, term: str) -> str:
    return f"process main() {{ instantiated_processes {{ {insts} }} internal_event_actions {{ {term} }} }}\n"


def test_a_deadlock_beside_a_nested_dis_takes_the_side_with_fewer_steps_and_stops() -> None:
    """Both sides of ``g`` end after three local steps, but the left side's win stops three
    instances and the right side's one: the nearest deadlock (``n`` waits) takes the right."""
    text = _DECLS + _SIDES + _main("g instof G(); n instof N();", "g , n")
    _ends_as(
        text, CheckName.DEADLOCK, ("done(main.g.r1)", "done(main.g.r2)", "stop(main.g.a)", "done(main.g)")
    )


def test_the_witness_of_a_root_side_that_never_wins_takes_the_nearest_nested_decision() -> None:
    """``(g) # (x)``, ``x`` runs for ever: the witness of "the right side never wins" ends
    ``g``, whose right side ``r0 , r1`` decides one step sooner than ``a ; b``."""
    sides = _SIDES.replace(" r2 instof T();", "").replace(" , r2", "")
    text = _DECLS + sides + _main("g instof G(); x instof R();", "(g) # (x)")
    _ends_as(text, CheckName.PREEMPTION, ("stop(main.g.a)", "done(main.g)", "stop(main.x)", "done(main)"))


def test_a_deadlock_takes_a_parts_failure_when_it_is_nearer_than_its_next_step() -> None:
    """``a : b`` (``a`` may fail, ``b`` runs for ever) beside ``v``, which waits for ever:
    ``fail(a)`` ends the part in one step, ``done(a)`` needs ``start(b)`` too."""
    text = _DECLS + (
        "controller TF() { terminates; may fail; }\n"
        "process G() { instantiated_processes { w instof R(); a instof TF(); b instof R(); v instof N(); }"
        " internal_event_actions { (w , (a : b)) # (v) } }\n"
    )
    _ends_as(
        text + _main("g instof G(); x instof T();", "g , x"),
        CheckName.DEADLOCK,
        ("fail(main.g.a)", "done(main.x)"),
    )


# at a size the flat engine cannot hold -------------------------------------------------


def _wide(k: int, n: int, b: str, props: str = "") -> str:
    """``main`` runs ``g1 , … , gK``, each ``(w) # (b1 , … , bN)`` (``b``: the bs' type),
    with the user properties ``props``."""
    bs = " ".join(f"b{i} instof {b}();" for i in range(1, n + 1))
    team = " , ".join(f"b{i}" for i in range(1, n + 1))
    gs = " ".join(f"g{j} instof G();" for j in range(1, k + 1))
    return (
        _DECLS + f"process G() {{ instantiated_processes {{ w instof T(); {bs} }}"
        f" internal_event_actions {{ (w) # ({team}) }} }}\n"
        f"process main() {{ instantiated_processes {{ {gs} }}"
        f" internal_event_actions {{ {' , '.join(f'g{j}' for j in range(1, k + 1))} }}"
        + (f" properties {{ {props} }}" if props else "")
        + " }\n"
    )


@pytest.mark.timeout(120)
def test_three_wide_nested_dis_groups_are_decided_by_the_default_engine() -> None:
    """``g1 , g2 , g3``, each ``(w) # (b1 , … , b20)``, through ``--engine auto`` (the CLI's
    default) at the default state limit: one ``g`` alone has more than 2**20 states, past
    it, so the engine expands the nested ``#``, and decides every check."""
    rep = run_checks(load(_wide(3, 20, "A")), engine=Engine.AUTO)
    info = rep.engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}, info.note
    assert rep.complete and "nested `#`" in info.split
    assert info.compositional["operands"] == 3 * 21 and info.compositional["distinct"] == 2
    assert _found(rep, CheckName.DEADLOCK) == [("pass", "main")]
    assert _found(rep, CheckName.NON_TERMINATION) == [("pass", "main")]
    assert _found(rep, CheckName.PREEMPTION) == [
        ("pass", f"main.g{j}: w # ({', '.join(f'b{i}' for i in range(1, 21))})") for j in (1, 2, 3)
    ]
    (conflict,) = [r for r in rep.all_results if r.check is CheckName.RESOURCE_CONFLICT]
    # every b of every g overlaps with every other b: one finding for the resource
    assert conflict.status is Status.FAIL and conflict.subject == "arm: 60 controllers"
    assert conflict.overlaps_total == 60 * 59 // 2
    assert _found(rep, CheckName.DEAD_CODE) == [("pass", "main")]
    assert _found(rep, CheckName.CONCURRENT_USE) == [("pass", "main")]


@pytest.mark.timeout(120)
def test_a_property_left_to_the_flat_engine_makes_the_wide_groups_partial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A user property over two leaves goes to the flat engine, which stops at the state
    limit: that verdict is partial, the note says why, and with no defect found the CLI
    exits 6 (inconclusive); the other checks are still decided compositionally."""
    spec = tmp_path / "wide.dca"
    spec.write_text(_wide(3, 20, "T", "order: start(g1.b1) only after start(g1.w);"))
    assert check_main([str(spec), "--json", "--max-states", "100000"]) == 6
    obj = json.loads(capsys.readouterr().out)
    engines = obj["engines"]["main"]
    assert {c: engines["decided_by"][c] for c in _COMPOSED} == dict.fromkeys(_COMPOSED, "compositional")
    assert engines["decided_by"]["non-termination"] == "compositional"
    assert engines["decided_by"]["property"] == "flat" and "property (" in engines["note"]
    by = {c["check"]: c for c in obj["checks"]}
    assert by["property"]["status"] == "warn" and by["property"]["partial"]
    assert all(by[c]["status"] == "pass" and not by[c]["partial"] for c in _COMPOSED)


# the comparison catches planted bugs ------------------------------------------------------


def test_a_witness_that_forgets_the_losers_stops_is_caught() -> None:
    """A nested ``#`` group's end without the ``stop`` s of its losing side is no flat run."""
    text = _spec("R", "T", "T")  # the right side wins, stopping `w`
    compare(text)
    real = Ctx._group_end

    def forgetful(self: Ctx, e: End, running: set[str], like: WitnessStep) -> list[WitnessStep]:
        return [st for st in real(self, e, running, like) if not st.label.startswith("stop(")]

    with (
        mock.patch.object(Ctx, "_group_end", forgetful),
        pytest.raises(AssertionError, match="cannot be replayed"),
    ):
        compare(text)


def test_a_side_reported_winning_when_it_cannot_is_caught() -> None:
    """A nested ``#`` side that cannot end, said to win (with the other side's run)."""
    text = _spec("R", "T", "T")  # `w` never wins
    compare(text)
    real = dis._win_nested

    def boastful(ctx: Ctx, group: str, side: int) -> list[WitnessStep] | None:
        return real(ctx, group, side) or real(ctx, group, 1 - side)

    with mock.patch.object(dis, "_win_nested", boastful), pytest.raises(AssertionError, match="only flat"):
        compare(text)


def test_a_distance_that_counts_the_ends_above_a_leaf_is_caught() -> None:
    """The bug the differential test found: a leaf's distance to its end counted with the
    ends of the groups above it (which the flat run shows once, or not at all)."""
    text = (
        _DECLS
        + _SIDES
        + (
            "process main() { instantiated_processes { g instof G(); n instof N(); }"
            " internal_event_actions { g , n } }\n"
        )
    )
    compare(text)

    def local_distance(self: Ctx, k: int, s: int) -> int:
        return self.comps[k].local.dist(s)

    with (
        mock.patch.object(Ctx, "cost", local_distance),
        pytest.raises(AssertionError, match=re.escape("deadlock `main.n`")),
    ):
        compare(text)
