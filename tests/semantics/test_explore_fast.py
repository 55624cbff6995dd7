"""The fast explorer builds exactly the LTS of the plain rules.

:func:`semantics.explore.explore` memoises reactions (:mod:`semantics.reaction_memo`),
codes configurations as ints and shares state annotations; the reference
:func:`semantics.explore_ref.explore_reference` runs every reaction through the plain
:class:`~semantics.rules.Reactor`. Their :class:`~semantics.lts.Lts` values must be
equal: the same states in the same numbering with the same annotations, the same
transitions (labels, positions, world flags) in the same order, the same preemption and
concurrent-start records, and the same completeness at a state limit.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from benchmarks.bench_explore import tidy_up_spec
from semantics.explore import ENGINE_VARIABLE, explore
from semantics.explore_ref import explore_reference
from semantics.frontend import load_file, load_text
from semantics.lts import Lts
from semantics.lts_table import TransitionTable
from semantics.model import Model
from semantics.reaction_memo import ReactionMemo
from semantics.rules import Divergence, Reactor
from semantics.terms import RUNNING, build_layout
from tests.support.strategies import GeneratedSpec, specs


@pytest.fixture(autouse=True, scope="module")
def _python_engine() -> Iterator[None]:
    """These tests hold the pure-Python engine to the reference (module-scoped: hypothesis
    refuses function-scoped fixtures); the native engine's own comparisons are
    tests/semantics/test_explore_native.py."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(ENGINE_VARIABLE, "python")
        yield


ROOT = Path(__file__).resolve().parents[2]
SPEC_FILES = sorted(
    p
    for p in [*(ROOT / "examples").rglob("*.dca"), *(ROOT / "tests" / "corpus").rglob("*.dca")]
    if "should_fail" not in p.parts
)


def _model(text: str) -> Model:
    model = load_text(text).model
    assert model is not None
    return model


def assert_same_lts(fast: Lts, ref: Lts) -> None:
    """Equal field by field (a readable first difference rather than one big ``!=``)."""
    assert fast.n_states == ref.n_states
    for i, (a, b) in enumerate(zip(fast.states, ref.states, strict=True)):
        assert a == b, f"state {i}: {a} != {b}"
    assert len(fast.transitions) == len(ref.transitions)
    for i, (ta, tb) in enumerate(zip(fast.transitions, ref.transitions, strict=True)):
        assert ta == tb, f"transition {i}: {ta} != {tb}"
    # The compact table itself, array for array, against the reference's objects.
    assert isinstance(fast.transitions, TransitionTable)
    assert fast.table == TransitionTable.of(ref.transitions)
    assert fast.preemptions == ref.preemptions
    assert fast.concurrent_starts == ref.concurrent_starts
    assert (fast.root, fast.initial, fast.complete) == (ref.root, ref.initial, ref.complete)
    assert fast == ref


def test_the_spec_files_are_found() -> None:
    assert len(SPEC_FILES) >= 10


@pytest.mark.parametrize("path", SPEC_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_example_and_corpus_spec_gives_the_reference_lts(path: Path) -> None:
    model = load_file(str(path)).model
    if model is None:  # the corpus keeps specs that only the front end should reject
        return
    for root in model.roots:
        assert_same_lts(explore(model, root), explore_reference(model, root))


@settings(max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_random_specs_give_the_reference_lts(spec: GeneratedSpec) -> None:
    model = _model(spec.text)
    assert_same_lts(explore(model), explore_reference(model))


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(specs(min_controllers=3, max_controllers=4, max_depth=4))
def test_random_specs_give_the_reference_lts_at_a_state_limit(spec: GeneratedSpec) -> None:
    model = _model(spec.text)
    for limit in (1, 3, 10):
        assert_same_lts(explore(model, max_states=limit), explore_reference(model, max_states=limit))


@pytest.mark.parametrize("n", [1, 3, 5])
def test_the_tidy_up_task_gives_the_reference_lts(n: int) -> None:
    model = _model(tidy_up_spec(n))
    fast = explore(model)
    assert_same_lts(fast, explore_reference(model))
    assert len(fast.preemptions) > 0


def test_a_truncated_tidy_up_task_gives_the_reference_lts() -> None:
    model = _model(tidy_up_spec(5))
    fast = explore(model, max_states=500)
    assert not fast.complete
    assert_same_lts(fast, explore_reference(model, max_states=500))


DIVERGING_AFTER_AN_EVENT = """
controller C(h) { terminates; may fail; }
process E() { }
process F() { }
process main() {
    instantiated_processes { c instof C("h"); e instof E(); f instof F(); }
    internal_event_actions { c ; (e :; f) , c : f }
}
"""

SHARED_AND_FED = """
controller Src(h) { outputs Out; runs forever; }
controller Dst(h) { inputs In; terminates; needs In; may fail; }
controller Once(h) { terminates; }
process main() {
    instantiated_processes { s instof Src("h"); d instof Dst("h"); o instof Once("h"); }
    internal_connections(s, on) { s, Out -> d, In; }
    internal_event_actions { (d , s[on] # o) , (d ; o) , (o :; d) }
}
"""


@pytest.mark.parametrize("text", [DIVERGING_AFTER_AN_EVENT, SHARED_AND_FED], ids=["diverging", "shared-fed"])
def test_hand_written_corner_cases_give_the_reference_lts(text: str) -> None:
    model = _model(text)
    fast = explore(model)
    assert_same_lts(fast, explore_reference(model))
    if text is SHARED_AND_FED:
        assert fast.concurrent_starts and any(s.fed for s in fast.states)


def _configurations(model: Model) -> list[bytes]:
    """Every stable configuration of ``model`` with the root running (by the plain reactor)."""
    lay = build_layout(model, model.roots[0])
    r = Reactor(lay)
    seen = {r.initial()}
    todo = list(seen)
    while todo:
        c = todo.pop()
        if c[0] != RUNNING:
            continue
        for x in lay.controllers:
            for ok in (True, False):
                try:
                    d = r.event(c, x, ok)
                except Divergence:
                    continue
                if d not in seen:
                    seen.add(d)
                    todo.append(d)
    return sorted(c for c in seen if c[0] == RUNNING)


@pytest.mark.parametrize("trial", [1, 4096])
def test_the_memo_agrees_with_the_reactor_on_every_event(trial: int) -> None:
    # Every controller event in every configuration, enabled or not, twice (the second
    # time from the cache), and with a trial short enough to switch events to the plain
    # reactor: the outcome is the reaction's.
    model = _model(tidy_up_spec(3))
    lay = build_layout(model, model.roots[0])
    plain, memo = Reactor(lay), ReactionMemo(lay, trial=trial)
    configs = _configurations(model)
    assert len(configs) > 20
    for _round in range(2):
        for c in configs:
            ci = int.from_bytes(c, "little")
            for x in lay.controllers:
                for ok in (True, False):
                    dst = plain.event(c, x, ok)
                    out = memo.event(ci, x, ok)
                    assert out.cycle_start is None
                    assert ((ci & out.keep) | out.bits).to_bytes(lay.size, "little") == dst
                    assert out.labels == tuple(plain.labels)
                    assert out.preemptions == tuple(plain.preemptions)
                    assert out.concurrent == tuple(plain.concurrent)
    hits, misses = memo.stats
    if trial > 1:
        assert hits > misses > 0
