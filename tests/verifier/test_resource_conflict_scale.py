"""The flat resource-conflict check against its earlier, per-pair implementation (kept here
as :func:`_reference`): identical :class:`~dcaverify.verdict.CheckResult` s on the example
specs and the corpus, on random specs and random hand-built LTSs, and on a large case (60
users of one arm running together, 1,770 pairs, more than :data:`MAX_LISTED`). The
reference visited every running pair in every state; the check visits each pair once, in
``(dist, state)`` order, and must pick the same witness state for every pair, ties
included."""

from __future__ import annotations

import random
from functools import partial
from itertools import combinations
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks.bench_resource_conflict import group_spec
from dcaverify.checks.resource_conflict import (
    Overlap,
    check_resource_conflict,
    conflict_results,
    shared_users,
)
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import MAX_LISTED, CheckResult, Status, WitnessStep
from dcaverify.witness import steps_of
from semantics.explore import explore
from semantics.frontend import load_file
from semantics.lts import Lts
from semantics.model import Model
from tests.compose.compose_support import specs
from tests.verifier.verifier_support import controller, flat_model, load, make_lts, state

ROOT = Path(__file__).resolve().parents[2]
#: the exploration limit of a spec that does not set one (``// verify: max_states=N``)
_LIMIT = 20_000


def _steps_to(model: Model, lts: Lts, s: int) -> tuple[WitnessStep, ...]:
    return steps_of(model, lts, analysis(lts).path_to(s))


def _reference(model: Model, lts: Lts) -> list[CheckResult]:
    """The check as it was before it visited each pair once (verbatim but for the name and
    the users of each resource, read by the same function)."""
    shared = shared_users(model, lts.root)
    if not shared:
        return conflict_results(model, lts.root, (), lts.complete)
    an = analysis(lts)
    dist, _ = an.bfs
    first: dict[tuple[str, str, str], int] = {}
    for s, info in enumerate(lts.states):
        if dist[s] < 0:
            continue
        for r, u in shared.items():
            both = u & info.running
            if len(both) < 2:
                continue
            for a, b in combinations(sorted(both), 2):
                key = (r, a, b)
                old = first.get(key)
                if old is None or (dist[s], s) < (dist[old], old):
                    first[key] = s
    overlaps = [
        Overlap(r, a, b, dist[s], partial(_steps_to, model, lts, s)) for (r, a, b), s in first.items()
    ]
    return conflict_results(model, lts.root, overlaps, lts.complete)


def _same(model: Model, lts: Lts) -> list[CheckResult]:
    got = check_resource_conflict(model, lts)
    assert got == _reference(model, lts)
    return got


def _limit(path: Path) -> int:
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("// verify:"):
            for item in line.removeprefix("// verify:").split():
                key, _, value = item.partition("=")
                if key == "max_states":
                    return int(value)
    return _LIMIT


def _loadable() -> list[Path]:
    """The example and corpus specs that elaborate (the others have no LTS to check)."""
    paths = sorted([*ROOT.glob("examples/**/*.dca"), *ROOT.glob("tests/corpus/**/*.dca")])
    return [p for p in paths if load_file(str(p)).model is not None]


SPECS = _loadable()


def test_the_specs_exercise_the_check() -> None:
    """Enough specs elaborate, and some of them have conflicts (else the comparison is idle)."""
    assert len(SPECS) >= 20
    failing = 0
    for p in SPECS:
        if "uses " in p.read_text(encoding="utf-8"):
            model = load_file(str(p)).model
            assert model is not None
            failing += sum(
                r.status is Status.FAIL
                for root in model.roots
                for r in check_resource_conflict(model, explore(model, root, max_states=_limit(p)))
            )
    assert failing > 0


@pytest.mark.timeout(600)
@pytest.mark.parametrize("path", SPECS, ids=[str(p.relative_to(ROOT)) for p in SPECS])
def test_specs_as_before(path: Path) -> None:
    model = load_file(str(path)).model
    assert model is not None
    for root in model.roots:
        _same(model, explore(model, root, max_states=_limit(path)))


@pytest.mark.timeout(600)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_random_specs_as_before(text: str) -> None:
    model = load(text)
    for root in model.roots:
        _same(model, explore(model, root, max_states=5_000))


_NAMES = ("a", "b", "c", "d", "e", "f")
_USES = st.lists(st.sampled_from(("arm", "hand", "leg")), max_size=2, unique=True).map(tuple)


@st.composite
def _hand_built(draw: st.DrawFn) -> tuple[Model, Lts]:
    """Controllers with random resources, and an LTS over them with random running sets: a
    random tree from state 0 over a random permutation of the state numbers (so numbering and
    breadth-first order disagree), some states left off it (unreachable unless an extra edge
    reaches them), and random extra edges (many states at one distance: the ties)."""
    kinds = draw(st.lists(_USES, min_size=len(_NAMES), max_size=len(_NAMES)))
    model = flat_model({n: controller(n.upper(), uses=u) for n, u in zip(_NAMES, kinds, strict=True)})
    n = draw(st.integers(1, 14))
    running = st.sets(st.sampled_from([f"main.{x}" for x in _NAMES])).map(lambda r: ("main", *sorted(r)))
    states = [state(running=draw(running)) for _ in range(n)]
    order = draw(st.permutations(range(1, n)))
    tree = order[: draw(st.integers(0, len(order)))]
    pairs = [(([0, *tree])[draw(st.integers(0, i))], t) for i, t in enumerate(tree)]
    pairs += draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=8))
    edges = [(s, f"start(main.{_NAMES[i % len(_NAMES)]})", t) for i, (s, t) in enumerate(pairs)]
    return model, make_lts(states, edges, complete=draw(st.booleans()))


@pytest.mark.timeout(600)
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_hand_built())
def test_random_ltss_as_before(built: tuple[Model, Lts]) -> None:
    _same(*built)


def test_ties_go_to_the_lowest_state_and_nearness_beats_numbering() -> None:
    """``a`` and ``b`` run together in states 1 and 2, both at distance 1: the witness ends in
    state 1. ``c`` and ``d`` run together in state 3 (distance 2) and state 4 (distance 1):
    the witness ends in state 4, the nearer, though it is numbered after state 3."""
    model = flat_model({x: controller(x.upper(), uses=("arm",)) for x in "abcd"})
    ab, cd = ("main", "main.a", "main.b"), ("main", "main.c", "main.d")
    states = [state(), state(running=ab), state(running=ab), state(running=cd), state(running=cd)]
    lts = make_lts(
        states,
        [(0, "start(main.b)", 2), (0, "start(main.a)", 1), (2, "start(main.c)", 3), (0, "start(main.d)", 4)],
    )
    got = _same(model, lts)
    by_subject = {r.subject: r.trace for r in got}
    assert by_subject == {
        "arm: main.a, main.b": ("start(main.a)",),
        "arm: main.c, main.d": ("start(main.d)",),
    }


@pytest.mark.parametrize("seed", range(8))
def test_pairs_meeting_one_at_a_time(seed: int) -> None:
    """A chain of states, each running one pair of six users of one arm, every pair once, in
    a shuffled order (then the pairs again, farther): each pair's witness is its first state,
    found however the pairs met before it were recorded."""
    names = "abcdef"
    model = flat_model({x: controller(x.upper(), uses=("arm",)) for x in names})
    pairs = list(combinations(names, 2))
    random.Random(seed).shuffle(pairs)
    states = [state(), *(state(running=("main", f"main.{a}", f"main.{b}")) for a, b in pairs * 2)]
    lts = make_lts(states, [(i, f"start(main.{names[i % 6]})", i + 1) for i in range(len(states) - 1)])
    got = _same(model, lts)
    found = next(r for r in got if r.status is Status.FAIL)
    # 15 pairs: one aggregated finding, its pairs nearest first (the chain's order)
    assert found.overlaps_total == 15
    assert found.overlaps == tuple((f"main.{a}", f"main.{b}") for a, b in pairs)
    assert len(found.trace) == 1  # the nearest pair's witness: the chain's first step


@pytest.mark.timeout(600)
@pytest.mark.parametrize("then_z", [False, True], ids=["groups", "groups-then-z"])
def test_many_users_of_one_arm_as_before(then_z: bool) -> None:
    """3 groups of 20 users of one arm (the case that was slow), on a partial LTS the
    reference still checks in a test's time: one aggregated finding listing the nearest
    MAX_LISTED pairs; with ``; z`` after them, the pairs of ``z`` never overlap (the check
    visits every state)."""
    model = load(group_spec(3, 20, then_z))
    got = _same(model, explore(model, "main", max_states=2_000))
    fail = [r for r in got if r.status is Status.FAIL]
    assert len(fail) == 1
    assert fail[0].overlaps_total == 60 * 59 // 2 and len(fail[0].overlaps) == MAX_LISTED
