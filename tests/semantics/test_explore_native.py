"""The native flat explorer builds exactly the LTS of the Python engine and of the plain rules.

:func:`semantics.explore_native.explore_native` (the C engine of ``semantics/native/``),
the pure-Python engine of :mod:`semantics.explore` (``DCA_EXPLORER=python``) and the
reference :func:`semantics.explore_ref.explore_reference` must give equal
:class:`~semantics.lts.Lts` values, compared field by field and object for object by
:func:`tests.semantics.test_explore_fast.assert_same_lts`: the same states in the same
numbering with the same annotations, the same transitions (labels, positions, world flags)
in the same order, the same preemption and concurrent-start records and the same
completeness at a state limit. The C engine is built by ``pip install -e .`` (``setup.py``);
these tests fail, rather than skip, when it is not.
"""

from __future__ import annotations

import dataclasses
import gc
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from benchmarks.bench_explore import tidy_up_spec
from semantics import explore_native
from semantics.enabled import ROOT_STATUS
from semantics.explore import ENGINE_VARIABLE, engine_for, explore
from semantics.explore_ref import explore_reference, prepare
from semantics.frontend import load_file, load_text
from semantics.lts import Label, LabelKind, Lts, StateInfo
from semantics.lts_table import TransitionTable
from semantics.model import Model
from semantics.terms import Layout
from tests.semantics.test_explore_fast import (
    DIVERGING_AFTER_AN_EVENT,
    SHARED_AND_FED,
    SPEC_FILES,
    assert_same_lts,
)
from tests.support.strategies import GeneratedSpec, specs

ROOT = Path(__file__).resolve().parents[2]


def _model(text: str) -> Model:
    model = load_text(text).model
    assert model is not None
    return model


def native(model: Model, root: str | None = None, max_states: int = 1_000_000) -> Lts:
    """The LTS by the C engine itself (whatever the environment says)."""
    lay, name = prepare(model, root, max_states)
    assert explore_native.supports(lay)
    return explore_native.explore_native(lay, name, max_states, False)[0]


def python(model: Model, root: str | None = None, max_states: int = 1_000_000) -> Lts:
    """The LTS by the pure-Python engine (``DCA_EXPLORER=python``)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(ENGINE_VARIABLE, "python")
        return explore(model, root, max_states=max_states)


def assert_three_agree(model: Model, root: str | None = None, max_states: int = 1_000_000) -> Lts:
    got = native(model, root, max_states)
    assert_same_lts(got, python(model, root, max_states))
    assert_same_lts(got, explore_reference(model, root, max_states=max_states))
    return got


def test_the_native_engine_is_built() -> None:
    # `pip install -e .` (the Makefile's install) compiles it; the fallback is for machines
    # without a C compiler, not an excuse for a broken build here.
    assert explore_native.available(), "semantics._explore_native is not built: run `pip install -e .`"


@pytest.mark.parametrize("path", SPEC_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_example_and_corpus_spec_gives_the_same_lts(path: Path) -> None:
    model = load_file(str(path)).model
    if model is None:  # the corpus keeps specs that only the front end should reject
        return
    for root in model.roots:
        assert_three_agree(model, root)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_the_tidy_up_task_gives_the_same_lts(n: int) -> None:
    lts = assert_three_agree(_model(tidy_up_spec(n)))
    assert lts.preemptions


@pytest.mark.parametrize("limit", [1, 2, 50, 500])
def test_a_truncated_tidy_up_task_gives_the_same_lts(limit: int) -> None:
    lts = assert_three_agree(_model(tidy_up_spec(5)), max_states=limit)
    assert not lts.complete


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_random_specs_give_the_same_lts(spec: GeneratedSpec) -> None:
    assert_three_agree(_model(spec.text))


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(specs(min_controllers=3, max_controllers=4, max_depth=4))
def test_random_specs_give_the_same_lts_at_a_state_limit(spec: GeneratedSpec) -> None:
    model = _model(spec.text)
    for limit in (1, 3, 10):
        assert_three_agree(model, max_states=limit)


DIVERGING_AT_ONCE = """
process E() { }
process F() { }
process main() {
    instantiated_processes { e instof E(); f instof F(); }
    internal_event_actions { e :; f }
}
"""

# `a` is bound to two leaves; in the first stable state only the second runs, so the
# event's position is the second leaf's (semantics.enabled.event_pos: first running leaf).
SECOND_LEAF_RUNS = """
controller A(h) { terminates; may fail; }
controller B(h) { terminates; }
process main() {
    instantiated_processes { a instof A("h"); b instof B("h"); }
    internal_event_actions { (b ; a) , a }
}
"""


@pytest.mark.parametrize(
    "text",
    [DIVERGING_AFTER_AN_EVENT, DIVERGING_AT_ONCE, SHARED_AND_FED, SECOND_LEAF_RUNS],
    ids=["diverging-after-an-event", "diverging-at-once", "shared-fed", "second-leaf-runs"],
)
def test_hand_written_corner_cases_give_the_same_lts(text: str) -> None:
    lts = assert_three_agree(_model(text))
    if text is SHARED_AND_FED:
        assert lts.concurrent_starts and any(s.fed for s in lts.states)
    if text is DIVERGING_AT_ONCE:
        assert not any(s.stable for s in lts.states)  # the first reaction never ends


def test_an_event_of_a_shared_instance_is_at_its_first_running_leaf() -> None:
    model = _model(SECOND_LEAF_RUNS)
    lay, _root = prepare(model, None, 1000)
    a = lay.instances.index("main.a")
    first, second = lay.inst_leaves[a]
    assert lay.pos[first] != lay.pos[second]
    lts = native(model)
    done_a = Label(LabelKind.DONE, "main.a")
    # From the first stable state, `done(a)` is the second leaf's; once `b` has ended and
    # the first leaf runs too, it is the first leaf's.
    poss = [t.pos for t in lts.transitions if t.world and t.label == done_a]
    assert poss[0] == lay.pos[second]
    assert lay.pos[first] in poss


def test_the_python_engine_runs_when_the_environment_asks(monkeypatch: pytest.MonkeyPatch) -> None:
    model = _model(tidy_up_spec(3))
    expected = native(model)

    def refuse(*_args: object) -> object:
        raise AssertionError("the native engine ran although DCA_EXPLORER=python")

    monkeypatch.setattr(explore_native, "explore_native", refuse)
    monkeypatch.setenv(ENGINE_VARIABLE, "python")
    assert_same_lts(explore(model), expected)
    lay, _root = prepare(model, None, 10)
    assert engine_for(lay) == "python"


def test_explore_runs_the_native_engine_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    model = _model(tidy_up_spec(3))
    ran: list[str] = []
    real = explore_native.explore_native

    def spy(*args: object) -> object:
        ran.append("native")
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.delenv(ENGINE_VARIABLE, raising=False)
    monkeypatch.setattr(explore_native, "explore_native", spy)
    lts = explore(model, progress=True)
    assert ran == ["native"]
    assert_same_lts(lts, explore_reference(model))


def test_a_term_too_deep_for_the_native_engine_falls_back(monkeypatch: pytest.MonkeyPatch) -> None:
    model = _model(tidy_up_spec(2))
    lay, _root = prepare(model, None, 10)
    monkeypatch.setattr(explore_native, "MAX_DEPTH", lay.depth - 1)
    monkeypatch.delenv(ENGINE_VARIABLE, raising=False)
    assert engine_for(lay) == "python"
    monkeypatch.setenv(ENGINE_VARIABLE, "native")
    with pytest.raises(ValueError, match=r"nested .* deep"):
        explore(model)


def test_an_unknown_engine_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ENGINE_VARIABLE, "fortran")
    with pytest.raises(ValueError, match="DCA_EXPLORER='fortran' is not an explorer engine: use one of auto"):
        explore(_model(tidy_up_spec(2)))


def test_the_comparison_catches_one_changed_label_or_annotation() -> None:
    # The C rules cannot be changed at run time, so show instead that the comparison these
    # tests rely on fails on an LTS that differs in one transition's label, one position,
    # or one state's annotation.
    lts = native(_model(tidy_up_spec(3)))
    t = lts.table
    k = len(t) // 2
    changed = TransitionTable()
    for lab in t.labels:
        changed.label_id(lab)
    for name in ("src", "dst", "label", "pos"):
        getattr(changed, name).extend(getattr(t, name))
    changed.world.extend(t.world)
    changed.label[k] = changed.label_id(Label(LabelKind.TAU))
    with pytest.raises(AssertionError, match=f"transition {k}"):
        assert_same_lts(lts, dataclasses.replace(lts, transitions=changed))
    moved = TransitionTable.of(lts.transitions)
    moved = TransitionTable.of(
        [dataclasses.replace(x, pos=(x.pos or 0) + 1) if i == k else x for i, x in enumerate(moved)]
    )
    with pytest.raises(AssertionError, match=f"transition {k}"):
        assert_same_lts(lts, dataclasses.replace(lts, transitions=moved))
    states = list(lts.states)
    s = next(i for i, x in enumerate(states) if x.stable and x.enabled)
    states[s] = dataclasses.replace(states[s], enabled=frozenset())
    with pytest.raises(AssertionError, match=f"state {s}"):
        assert_same_lts(lts, dataclasses.replace(lts, states=tuple(states)))


def _no_events(*_args: object) -> tuple[bool, bool, bool]:
    return False, False, False


def _objects(lay: Layout) -> tuple[object, ...]:
    return (StateInfo, tuple(ROOT_STATUS[c] for c in range(4)), lay.instances, ())


def test_bad_tables_are_a_clear_error_not_a_crash() -> None:
    lay, _root = prepare(_model(tidy_up_spec(2)), None, 10)
    tables, ports = explore_native.layout_tables(lay)
    run = explore_native._native
    assert run is not None
    with pytest.raises(TypeError, match="tuple of 18 layout tables"):
        run.explore(tables[:-1], len(ports), _no_events, 10, None, _objects(lay))
    bad = list(tables)
    bad[1] = bad[1][:]
    bad[1][1] = 10_000  # a child out of range
    with pytest.raises(ValueError, match="layout table left: entry 1 is 10000"):
        run.explore(tuple(bad), len(ports), _no_events, 10, None, _objects(lay))
    not_ints: list[object] = list(tables)
    not_ints[0] = bytes(len(tables[0]))  # not an array('i')
    with pytest.raises(TypeError, match="layout table kind must be an array"):
        run.explore(tuple(not_ints), len(ports), _no_events, 10, None, _objects(lay))
    bad = list(tables)
    bad[3] = bad[3][:-1]  # one node short
    with pytest.raises(ValueError, match="inconsistent lengths"):
        run.explore(tuple(bad), len(ports), _no_events, 10, None, _objects(lay))


def test_an_error_in_the_callback_propagates() -> None:
    lay, _root = prepare(_model(tidy_up_spec(2)), None, 10)
    tables, ports = explore_native.layout_tables(lay)
    run = explore_native._native
    assert run is not None

    def raising(*_args: object) -> tuple[bool, bool, bool]:
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        run.explore(tables, len(ports), raising, 10, None, _objects(lay))

    def wrong(*_args: object) -> object:
        return "yes"

    with pytest.raises(TypeError, match=r"must return \(done, fail, blocked\)"):
        run.explore(tables, len(ports), wrong, 10, None, _objects(lay))
    objects = (StateInfo, (), lay.instances, tuple(ports))  # no root statuses
    with pytest.raises(ValueError, match="objects must be"):
        run.explore(tables, len(ports), _no_events, 10, None, objects)


def test_equal_annotations_are_one_object() -> None:
    # Memory: a state's StateInfo is shared by every state with the same annotation, and
    # the running sets by every annotation with the same set.
    lts = native(_model(tidy_up_spec(4)))
    distinct = {id(s) for s in lts.states}
    assert len(distinct) == len(set(lts.states))
    runs = {s.running for s in lts.states}
    assert len({id(s.running) for s in lts.states}) == len(runs)
    assert isinstance(lts.states[0], StateInfo) and not lts.states[0].stable


def _deep_disabling(n: int) -> str:
    """``c1 # (c2 # (… # cn))``: ``#`` keeps its nesting, so the term is ``n`` deep. Only
    ``c1`` ends (the others run forever), so the one event aborts all the levels."""
    insts = "\n".join(f'        c{i} instof {"C" if i == 1 else "F"}("h");' for i in range(1, n + 1))
    term = "c1"
    for i in range(2, n + 1):
        term = f"{term} # c{i}" if i == n else f"{term} # (c{i}"
    term += ")" * (n - 2)
    return f"""
controller C(h) {{ terminates; }}
controller F(h) {{ runs forever; }}
process main() {{
    instantiated_processes {{
{insts}
    }}
    internal_event_actions {{ {term} }}
}}
"""


def test_a_deep_term_within_the_native_limit_gives_the_same_lts() -> None:
    # The C reactor recurses along the term: 1,500 levels of `#`, which the abort walks.
    model = _model(_deep_disabling(1500))
    lay, _root = prepare(model, None, 10)
    assert 1500 <= lay.depth <= explore_native.MAX_DEPTH
    lts = native(model)
    assert sum(t.world for t in lts.transitions) == 1
    assert_same_lts(lts, python(model))


def test_large_objects_are_not_walked_by_the_collector() -> None:
    """The native engine untracks the states tuple and the preemption records (nothing in them
    can be in a cycle; walking millions of them was most of the collection after a run). Their
    fields are set in place, in the interpreter's inline values, so no per-record dict exists
    until something reads ``__dict__``."""
    lts = explore(_model(tidy_up_spec(4)))
    assert not gc.is_tracked(lts.states)
    assert lts.preemptions and not gc.is_tracked(lts.preemptions[0])
