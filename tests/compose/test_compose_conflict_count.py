"""Resource conflict counted, not enumerated (``dcaverify.compose.conflict_count``): the
same finding as the pair-by-pair enumeration, and as the flat engine's."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from hypothesis import HealthCheck, given, settings

import dcaverify.compose.conflict as conflict
from benchmarks.bench_scale import robots_spec
from dcaverify.compose.conflict_count import User, cross_total
from dcaverify.verdict import CheckName, Status
from dcaverify.verify import Engine, VerifyReport, run_checks
from tests.compose.compose_support import specs
from tests.verifier.verifier_support import load, replay

_ONLY = frozenset({CheckName.RESOURCE_CONFLICT})


@contextmanager
def _count_above(n: int) -> Iterator[None]:
    old = conflict.COUNT_ABOVE
    conflict.COUNT_ABOVE = n
    try:
        yield
    finally:
        conflict.COUNT_ABOVE = old


def _findings(rep: VerifyReport) -> list[tuple[object, ...]]:
    return [
        (r.status, r.subject, r.message, r.trace, r.overlaps, r.overlaps_total)
        for r in rep.all_results
        if r.check is CheckName.RESOURCE_CONFLICT
    ]


def _both(text: str) -> tuple[list[tuple[object, ...]], list[tuple[object, ...]]]:
    model = load(text)
    with _count_above(10**18):
        listed = _findings(run_checks(model, engine=Engine.COMPOSITIONAL, only=_ONLY))
    with _count_above(0):
        counted = _findings(run_checks(model, engine=Engine.COMPOSITIONAL, only=_ONLY))
    return listed, counted


def _mixed(n: int) -> str:
    """Branches of four shapes on one arm: after a step that may fail, alone (started in the
    first chain), after a step, and racing another user (two users in one operand)."""
    insts, branches = [], []
    for i in range(n):
        insts.append(f"f{i} instof F(); p{i} instof P(); t{i} instof T(); q{i} instof P(); w{i} instof W();")
        branches.append([f"(f{i} : p{i})", f"q{i}", f"(t{i} ; q{i})", f"(w{i} # q{i})"][i % 4])
    return (
        "controller F() { terminates; may fail; }\ncontroller P() { terminates; uses arm; }\n"
        "controller T() { terminates; }\ncontroller W() { terminates; uses arm; }\n"
        f"process main() {{ instantiated_processes {{ {' '.join(insts)} }}"
        f" internal_event_actions {{ {' , '.join(branches)} }} }}\n"
    )


def test_the_count_of_cross_pairs_is_the_pairs_of_different_operands_with_a_stable_user() -> None:
    users = [User("a", 0, 1, 2), User("b", 0, 1, None), User("c", 1, 1, None), User("d", 2, 3, 4)]
    # a-c, a-d, b-d, c-d (b-c: neither ever runs in a stable state; a-b: one operand)
    assert cross_total(users) == 4


def test_mixed_shapes_count_as_they_enumerate_and_as_the_flat_engine_finds() -> None:
    text = _mixed(6)
    listed, counted = _both(text)
    assert listed == counted
    flat = run_checks(load(text), engine=Engine.FLAT, only=_ONLY)
    (f,) = [r for r in flat.all_results if r.check is CheckName.RESOURCE_CONFLICT]
    ((status, subject, _, trace, overlaps, total),) = counted
    assert (status, subject, total) == (f.status, f.subject, f.overlaps_total)
    assert set(overlaps) == set(f.overlaps) and len(trace) == len(f.trace)  # type: ignore[arg-type]
    replay(flat.ltss["main"], trace)  # type: ignore[arg-type]


def test_more_pairs_than_are_listed_keep_the_nearest_in_order() -> None:
    listed, counted = _both(_mixed(60))  # 120 users, 7,000 pairs: more than MAX_LISTED
    assert listed == counted and counted[0][5] > 1_000 and len(counted[0][4]) == 1_000  # type: ignore[operator, arg-type]


def test_one_arm_for_a_hundred_robots_counts_fifty_million_pairs() -> None:
    rep = run_checks(load(robots_spec(10, 30, one_arm=True)), engine=Engine.COMPOSITIONAL, only=_ONLY)
    (r,) = [r for r in rep.all_results if r.check is CheckName.RESOURCE_CONFLICT]
    assert r.status is Status.FAIL and r.subject == "arm: 300 controllers"
    assert r.overlaps_total == 300 * 299 // 2 and len(r.overlaps) == 1_000


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_counting_gives_the_enumerations_findings_on_random_specs(text: str) -> None:
    listed, counted = _both(text)
    assert listed == counted
