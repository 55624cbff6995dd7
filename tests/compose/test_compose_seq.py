"""A `;` at the root: ``init ; (o1 , … , oN) ; cleanup`` decided part by part, each part's
witnesses after the shortest run that ends the parts before it — the flat engine's
verdicts, witnesses that replay on the flat LTS; a part that never ends leaves the later
ones never started; a `:;` leaves non-termination to the flat engine and says why (the
rest: test_compose_loop.py; a part that is a `#`: test_compose_watchdog.py). A `:` at the
root (``probe : (o1 , … , oN)``) likewise, after the shortest ✓-end run."""

from __future__ import annotations

import pytest

from dcaverify.compose.structure import Decomposition, decompose
from dcaverify.verdict import CheckName
from dcaverify.verify import Engine, run_checks
from tests.compose.compose_support import same_as_flat, verdict_keys
from tests.verifier.verifier_support import load, replay

_DECLS = (
    "controller Find() { terminates; may fail; }\ncontroller Place() { terminates; uses arm; }\n"
    "controller T() { terminates; }\ncontroller R() { runs forever; }\n"
    "controller N() { inputs In; terminates; needs In; }\n"
)


def tidy_seq(n: int, init: str = "T", cleanup: str = "T") -> str:
    """``init ; (find1 : place1 , … , findN : placeN) ; cleanup``."""
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place();" for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    return _DECLS + (
        f"process main() {{ instantiated_processes {{ init instof {init}(); cleanup instof {cleanup}();"
        f" {insts} }}"
        f" internal_event_actions {{ init ; ({branches}) ; cleanup }} }}\n"
    )


@pytest.mark.parametrize(("init", "cleanup"), [("T", "T"), ("R", "T"), ("T", "N"), ("T", "R")])
def test_a_sequence_is_decided_part_by_part_with_the_flat_verdicts(init: str, cleanup: str) -> None:
    model = load(tidy_seq(3, init, cleanup))
    dec = decompose(model, "main")
    assert isinstance(dec, Decomposition) and len(dec.phases) == 3
    same_as_flat(
        model, lambda r: r.check in (CheckName.DEADLOCK, CheckName.CONCURRENT_USE, CheckName.PREEMPTION)
    )


def test_the_parts_after_one_that_never_ends_never_start() -> None:
    comp = run_checks(load(tidy_seq(2, init="R")), engine=Engine.COMPOSITIONAL)
    dead = {
        r.subject for r in comp.all_results if r.check is CheckName.DEAD_CODE and r.status.value == "warn"
    }
    assert {"main.find1", "main.cleanup"} <= dead


def test_a_loop_and_preempting_parts_are_decided_part_by_part() -> None:
    # a `:;`, non-termination included (tests/compose/test_compose_loop.py and
    # test_compose_loop_nonterm.py have the rest)
    text = tidy_seq(1).replace("init ; (find1 : place1) ; cleanup", "init :; cleanup")
    same_as_flat(load(text), lambda r: r.check is CheckName.DEADLOCK)
    # a `#` part (tests/compose/test_compose_watchdog.py has the rest)
    for term in ("init ; (cleanup # find1)", "init : (cleanup # find1)"):
        model = load(tidy_seq(1).replace("init ; (find1 : place1) ; cleanup", term))
        same_as_flat(model, lambda r: r.check in (CheckName.DEADLOCK, CheckName.CONCURRENT_USE))


def probe_spec(n: int, probe: str = "Find", then: str = "") -> str:
    """``probe : (find1 : place1 , … , findN : placeN)`` (``then``: `` : cleanup`` after it,
    a ``T``)."""
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place();" for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    return _DECLS + (
        f"process main() {{ instantiated_processes {{ probe instof {probe}(); cleanup instof T(); {insts} }}"
        f" internal_event_actions {{ probe : ({branches}){then} }} }}\n"
    )


@pytest.mark.parametrize(
    ("probe", "then"), [("Find", ""), ("T", ""), ("R", ""), ("N", ""), ("T", " : cleanup")]
)
def test_a_condition_at_the_root_is_decided_part_by_part_with_the_flat_verdicts(
    probe: str, then: str
) -> None:
    model = load(probe_spec(3, probe, then))
    dec = decompose(model, "main")
    assert isinstance(dec, Decomposition) and dec.cond and len(dec.phases) == (3 if then else 2)
    flat = run_checks(model, engine=Engine.FLAT)
    comp = run_checks(model, engine=Engine.COMPOSITIONAL)
    assert verdict_keys(comp) == verdict_keys(flat)
    assert set(comp.engines["main"].decided_by.values()) == {"compositional"}
    lts = flat.ltss["main"]
    lengths = {(r.check, r.subject): len(r.trace) for r in flat.all_results}
    for r in comp.all_results:
        if r.trace:
            replay(lts, r.trace)
            if r.check is not CheckName.NON_TERMINATION:
                assert len(r.trace) == lengths[(r.check, r.subject)], r


def test_a_condition_that_may_fail_before_a_part_that_never_ends_is_decided_too() -> None:
    # probe ✗ ends the root; probe ✓ starts `cleanup`, which runs for ever: a state of the
    # probe can end the root iff it can end it ✗ (test_compose_loop_nonterm.py has the rest)
    text = _DECLS + (
        "process main() { instantiated_processes { probe instof Find(); cleanup instof R(); }"
        " internal_event_actions { probe : cleanup } }\n"
    )
    same_as_flat(load(text), lambda r: r.check is CheckName.DEADLOCK)


def test_a_hundred_branches_after_a_probe_are_one_exploration() -> None:
    rep = run_checks(load(probe_spec(100)), engine=Engine.COMPOSITIONAL)
    info = rep.engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}
    assert info.compositional["distinct"] == 2  # the probe, and one branch
    (conflict,) = [r for r in rep.all_results if r.check is CheckName.RESOURCE_CONFLICT]
    assert conflict.overlaps_total == 100 * 99 // 2
