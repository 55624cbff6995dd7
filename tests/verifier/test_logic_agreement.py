"""The property patterns: their translations into the logic agree with the direct checks,
on random specs from ``tests/support/strategies.py`` (nested groups, exports, connection
sets, concurrent use), and the direct witnesses are real (replayed on the LTS) and as
short as the logic's counterexamples. Events and state formulas name any instance below
the root, controllers and groups at every depth."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from dcaverify.graph.fairness import fair_events
from dcaverify.logic import patterns as pat
from dcaverify.logic.checker import ModelChecker, counterexample
from semantics import syntax as ast
from semantics.explore import explore
from semantics.formula import syntax as s
from semantics.lts import Label, LabelKind, Lts
from tests.support.strategies import GeneratedSpec, specs
from tests.verifier.verifier_support import load, replay

KINDS = [LabelKind.START, LabelKind.DONE, LabelKind.FAIL, LabelKind.STOP]


def _explored(g: GeneratedSpec) -> tuple[Lts, list[str]]:
    """The LTS, and every instance below ``main`` (its path without the ``main.``)."""
    model = load(g.text)
    return explore(model), sorted(p.removeprefix("main.") for p in model.instances if p != "main")


def _state_formulas(names: list[str]) -> st.SearchStrategy[ast.StateFormula]:
    leaf = st.sampled_from(names).map(
        lambda n: ast.Running(ast.PathRef(tuple(ast.Ident(part) for part in n.split("."))))
    )
    return st.recursive(
        leaf,
        lambda inner: st.one_of(
            inner.map(ast.Not),
            st.builds(ast.BoolBin, st.sampled_from(list(ast.BoolOp)), inner, inner),
        ),
        max_leaves=4,
    )


@settings(max_examples=60, deadline=None)
@given(specs(max_controllers=3), st.data())
def test_response_direct_check_agrees_with_its_formula(g: GeneratedSpec, data: st.DataObject) -> None:
    lts, names = _explored(g)
    model = load(g.text)
    mc = ModelChecker(lts)
    for _ in range(3):
        e1 = Label(data.draw(st.sampled_from(KINDS)), "main." + data.draw(st.sampled_from(names)))
        e2 = Label(data.draw(st.sampled_from(KINDS)), "main." + data.draw(st.sampled_from(names)))
        for fair in (None, fair_events(model, "main")):
            w = pat.check_response(lts, e1, e2, fair)
            assert (w is None) == mc.holds(pat.response_formula(e1, e2, fair)), (g.text, e1, e2, fair)
            if w is None:
                continue
            trace = [str(lts.transitions[t].label) for t in (*w.path, *w.cycle)]
            visited = replay(lts, trace)
            assert str(e1) in trace[: len(w.path)]
            last_trigger = max(i for i, lab in enumerate(trace[: len(w.path)]) if lab == str(e1))
            assert str(e2) not in trace[last_trigger + 1 :]
            if w.cycle:
                assert visited[len(w.path)] == visited[-1]


@settings(max_examples=60, deadline=None)
@given(specs(max_controllers=3), st.data())
def test_precedence_direct_check_agrees_and_is_shortest(g: GeneratedSpec, data: st.DataObject) -> None:
    lts, names = _explored(g)
    mc = ModelChecker(lts)
    for _ in range(3):
        ev = Label(data.draw(st.sampled_from(KINDS)), "main." + data.draw(st.sampled_from(names)))
        after = Label(data.draw(st.sampled_from(KINDS)), "main." + data.draw(st.sampled_from(names)))
        f = pat.precedence_formula(ev, after)
        w = pat.check_precedence(lts, ev, after)
        assert (w is None) == mc.holds(f)
        if w is not None:
            trace = [str(lts.transitions[t].label) for t in w.path]
            replay(lts, trace)
            assert trace[-1] == str(ev) and str(after) not in trace[:-1]
            assert len(w.path) == len(counterexample(mc, f))


@settings(max_examples=60, deadline=None)
@given(specs(max_controllers=3), st.data())
def test_never_and_always_agree_with_their_formulas_and_are_shortest(
    g: GeneratedSpec, data: st.DataObject
) -> None:
    lts, names = _explored(g)
    mc = ModelChecker(lts)
    for _ in range(3):
        sf = data.draw(_state_formulas(names))
        pred = pat.state_predicate(sf, "main")
        logic = pat.state_formula(sf, "main")
        for never in (True, False):
            bad = pred if never else (lambda st_, p=pred: not p(st_))  # type: ignore[misc]
            f = pat.invariant_formula(s.FNot(logic) if never else logic)
            w = pat.check_state_invariant(lts, bad)
            assert (w is None) == mc.holds(f)
            if w is not None:
                end = replay(lts, [str(lts.transitions[t].label) for t in w.path])[-1]
                assert lts.states[end].stable and bad(lts.states[end])
                assert len(w.path) == len(counterexample(mc, f))
