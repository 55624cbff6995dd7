"""A `#` as a part of a root `;` or `:` — the watchdog around a concurrent phase,
``init ; (timeout # (b1 , … , bN)) ; cleanup`` — decided part by part
(docs/compositional.md, "A `#` as a part of `;` or `:`"): every verdict the flat engine's,
every witness a flat run, as short as the flat engine's (a preemption witness: no longer,
or its decision as near: ``preemption_as_near``), and a deliberate bug in the part logic
caught by the same comparison."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, given, settings

from dcaverify.checks.deadlock import deadlock_states
from dcaverify.compose import ending, engine
from dcaverify.compose.context import Ctx
from dcaverify.compose.structure import Decomposition, decompose
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult, WitnessStep
from dcaverify.verify import Engine, run_checks
from semantics.lts import RootStatus
from tests.compose.compose_support import WATCHDOG_SHAPES, preemption_as_near, specs
from tests.verifier.verifier_support import load, replay

_DECLS = (
    "controller Find() { terminates; may fail; }\ncontroller Place() { terminates; uses arm; }\n"
    "controller T() { terminates; }\ncontroller TF() { terminates; may fail; }\n"
    "controller R() { runs forever; }\ncontroller N() { inputs In; terminates; needs In; }\n"
    "controller F() { may terminate; may fail; }\ncontroller M() { may terminate; }\n"
)


def watchdog(n: int, term: str, timeout: str = "T", init: str = "T", cleanup: str = "T") -> str:
    """``term`` with ``BR`` standing for ``find1 : place1 , … , findN : placeN`` (the places
    share one arm), over instances ``init``, ``timeout`` and ``cleanup`` of these types."""
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place();" for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    return _DECLS + (
        f"process main() {{ instantiated_processes {{ init instof {init}(); timeout instof {timeout}();"
        f" cleanup instof {cleanup}(); {insts} }}"
        f" internal_event_actions {{ {term.replace('BR', branches)} }} }}\n"
    )


def _verdicts(results: tuple[CheckResult, ...], check: CheckName) -> Counter[tuple[str, str, bool]]:
    return Counter((r.status.value, r.subject, r.intended) for r in results if r.check is check)


def compare(text: str) -> bool:
    """Assert that the compositional engine gives ``text``'s root the flat engine's verdicts
    with flat witnesses as short as the flat ones (see the module docstring), and that it
    decided every check it is meant to; whether the root was decomposed (``False`` too when
    the flat engine does not finish)."""
    model = load(text)
    flat = run_checks(model, engine=Engine.FLAT, max_states=50_000)
    if not flat.complete:
        return False
    comp = run_checks(model, engine=Engine.COMPOSITIONAL, max_states=50_000)
    (root,) = model.roots
    fr, cr, lts = flat.results[root], comp.results[root], flat.ltss[root]
    for check in CheckName:
        if check is CheckName.DEADLOCK:
            # ties among equally near deadlocks may be ordered differently past the first few
            assert {r.status for r in cr if r.check is check} == {r.status for r in fr if r.check is check}
        else:
            assert _verdicts(cr, check) == _verdicts(fr, check), (check, text)
    by: dict[tuple[CheckName, str], list[CheckResult]] = {}
    for r in fr:
        by.setdefault((r.check, r.subject), []).append(r)
    an = analysis(lts)
    for r in cr:
        if not r.trace:
            continue
        states = replay(lts, r.trace)
        twins = by.get((r.check, r.subject), [])
        if r.check is CheckName.DEADLOCK:
            assert states[-1] in deadlock_states(model, lts)
            if twins:  # the nearest deadlock with these blocked controllers
                assert len(r.trace) == len(twins[0].trace), (r, text)
        elif r.check is CheckName.PREEMPTION:
            same = [f for f in twins if f.status is r.status and f.trace]
            if same:
                assert any(preemption_as_near(lts, r.trace, f.trace) for f in same), (r, text)
        elif r.check is CheckName.NON_TERMINATION:
            if r.cycle_start is not None:
                assert states[r.cycle_start] == states[-1]
            assert (states[-1] not in an.may_end) == ("can never end" in r.message)
        elif r.check in (CheckName.CONCURRENT_USE, CheckName.RESOURCE_CONFLICT, CheckName.PROPERTY):
            if r.check is not CheckName.RESOURCE_CONFLICT or not r.overlaps_total:
                assert twins and len(r.trace) == len(twins[0].trace), (r, text)
    dec = decompose(model, root)
    if not isinstance(dec, Decomposition):
        return False
    info = comp.engines[root]
    for check, by_engine in info.decided_by.items():
        if by_engine == "flat":
            # what is documented to stay flat: properties of a root `;`/`:`/`:;`
            assert check == "property" and check in info.note, (check, info.note, text)
    return True


_TERMS = (
    "init ; (timeout # (BR)) ; cleanup",
    "init : (timeout # (BR)) : cleanup",
    "init ; ((BR) # timeout)",
    "(timeout # (BR)) ; cleanup",
    "init : (timeout # (BR))",
    "(timeout # (BR)) : cleanup",
    "init ; (timeout # (BR)) ; (cleanup # init2)",
)


@pytest.mark.parametrize("term", _TERMS)
@pytest.mark.parametrize("timeout", ["T", "TF", "R", "N", "F"])
def test_a_watchdog_around_a_phase_is_decided_part_by_part_with_the_flat_verdicts(
    term: str, timeout: str
) -> None:
    text = watchdog(2, term, timeout)
    if "init2" in term:
        text = text.replace("cleanup instof T();", "cleanup instof T(); init2 instof R();")
    model = load(text)
    dec = decompose(model, "main")
    assert isinstance(dec, Decomposition) and any(p.dis is not None for p in dec.phases)
    assert compare(text)
    rep = run_checks(model, engine=Engine.COMPOSITIONAL)
    decided = rep.engines["main"].decided_by
    assert {c for c, e in decided.items() if e == "flat"} <= {"non-termination"}


def test_a_watchdog_that_never_decides_leaves_what_follows_never_started() -> None:
    # neither side can end: `cleanup` never starts (a `fail`, as in the flat check)
    text = watchdog(1, "init ; (timeout # (find1 , stay)) ; cleanup", "R").replace(
        "cleanup instof T();", "cleanup instof T(); stay instof R();"
    )
    assert compare(text)
    rep = run_checks(load(text), engine=Engine.COMPOSITIONAL)
    (pre,) = [r for r in rep.all_results if r.check is CheckName.PREEMPTION]
    assert pre.status.value == "fail" and "what follows it never starts: `cleanup`" in pre.message
    dead = {r.subject for r in rep.all_results if r.check is CheckName.DEAD_CODE}
    assert "main.cleanup" in dead


_PROPERTIES = (
    ("never running(timeout) && running(cleanup);", "compositional"),  # two parts: holds
    ("always !running(place1) || !running(place2);", "compositional"),  # one part: fails
    ("never running(init);", "compositional"),  # the first part: fails at once
    ("always running(find1) || running(cleanup);", "flat"),  # would read an ended operand
    ("never running(find1) && running(timeout);", "compositional"),  # the `#`: fails
    ("start(place1) only after done(find1);", "compositional"),  # one operand: holds
    ("start(cleanup) only after done(init);", "flat"),  # two parts
    ("after start(init) eventually done(cleanup);", "flat"),  # a response
)


@pytest.mark.parametrize(("prop", "engine"), _PROPERTIES)
@pytest.mark.parametrize("term", ["init ; (timeout # (BR)) ; cleanup", "init : (timeout # (BR)) : cleanup"])
def test_the_properties_of_a_watchdog_root_that_decompose_are_decided_part_by_part(
    prop: str, engine: str, term: str
) -> None:
    text = watchdog(2, term).replace(" } }\n", f" }} properties {{ {prop} }} }}\n")
    assert "properties" in text and compare(text)
    info = run_checks(load(text), engine=Engine.COMPOSITIONAL).engines["main"]
    assert info.decided_by["property"] == engine, info.note


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs(WATCHDOG_SHAPES))
@pytest.mark.timeout(600)
def test_random_watchdog_specs_get_the_flat_engines_verdicts(text: str) -> None:
    compare(text)


def test_the_generator_reaches_the_decomposed_watchdog() -> None:
    """A test of the tests: the strategy's roots do decompose with a `#` part."""
    seen = 0

    @settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
    @given(specs(WATCHDOG_SHAPES))
    def probe(text: str) -> None:
        nonlocal seen
        dec = decompose(load(text), "main")
        if isinstance(dec, Decomposition) and any(p.dis is not None for p in dec.phases):
            seen += 1

    probe()
    assert seen >= 10


def _wrong_side_ends(ctx: Ctx) -> tuple[bool, bool]:
    # the bug: a `#` part's ends read from its left side only
    kinds = [
        {c.local.lts.states[s].root for s in c.local.an.final if c.local.dist(s) >= 0}
        for k, c in enumerate(ctx.comps)
        if ctx.sides[k] == 0
    ]
    ok = all(RootStatus.DONE in k for k in kinds)
    return ok, all(k for k in kinds) and any(RootStatus.FAILED in k for k in kinds)


def caught_in(texts: list[str]) -> int:
    """How many of ``texts`` :func:`compare` fails on (a deliberate bug patched in)."""
    caught = 0
    for t in texts:
        try:
            compare(t)
        except AssertionError:
            caught += 1
    return caught


def _longer_decision(ctx: Ctx, ok_only: bool = False) -> list[WitnessStep] | None:
    # the bug: the next part's prefix through the farther decision of a `#` part
    runs = []
    for side in (0, 1) if ctx.dec.dis is not None else (0,):
        segments = []
        for k, c in enumerate(ctx.comps):
            if ctx.sides[k] == side:
                s = ending.nearest_end(c, ok_only)
                if s is None:
                    break
                segments.append(c.to_state(s))
        else:
            run = ctx.witness(segments)
            if ctx.dec.dis is not None:
                run.extend(ctx.stops(side))
            runs.append(run)
    return max(runs, key=len) if runs else None


_BUGGY: dict[str, tuple[str, Callable[..., object]]] = {
    "wrong side's ends": ("ends", _wrong_side_ends),
    "farther decision": ("end_run", _longer_decision),
}


@pytest.mark.parametrize("bug", sorted(_BUGGY))
def test_a_deliberate_bug_in_the_part_logic_is_caught(bug: str, monkeypatch: pytest.MonkeyPatch) -> None:
    name, fake = _BUGGY[bug]
    texts = [watchdog(2, t, to) for t in _TERMS if "init2" not in t for to in ("T", "R", "F")]
    texts += [
        watchdog(2, t, to, init=i) for t in _TERMS if "init2" not in t for to in ("R", "TF") for i in "FM"
    ]
    # a deadlock after the watchdog: its witness starts with the watchdog's nearest decision
    texts += [watchdog(2, t, "T", cleanup="N") for t in _TERMS if "cleanup" in t and "init2" not in t]
    assert all(compare(t) for t in texts)  # the comparison passes without the bug
    monkeypatch.setattr(engine, name, fake)
    assert caught_in(texts), f"the {bug} bug went unnoticed"
