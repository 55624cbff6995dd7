"""The model checker: fixpoint semantics on hand-made LTSs, normal forms, counterexamples."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from dcaverify.logic.checker import ModelChecker, counterexample, matches, nnf
from semantics.formula import syntax as s
from semantics.formula.parse import parse_formula
from semantics.lts import Label, LabelKind, Lts, RootStatus
from tests.verifier.verifier_support import formulas, make_lts, state

#   0 --start(main.a)--> 1 --done(main.a)--> 2 --done(main.b)--> 3 (final)
#                        1 --fail(main.a)--> 3        2 --start(main.b)--> 2 (a loop)
SMALL = make_lts(
    [
        state(stable=False, root=RootStatus.IDLE, running=()),
        state(running=("main", "main.a")),
        state(running=("main", "main.b")),
        state(root=RootStatus.DONE, running=()),
    ],
    [
        (0, "start(main.a)", 1),
        (1, "done(main.a)", 2),
        (1, "fail(main.a)", 3),
        (2, "start(main.b)", 2),
        (2, "done(main.b)", 3),
    ],
)


def sat(text: str, lts: Lts = SMALL) -> set[int]:
    return set(ModelChecker(lts).sat(parse_formula(text)))


def test_actions_match_labels() -> None:
    lab = Label(LabelKind.DONE, "main.hit.force")
    assert matches(s.ALabel("done", "main.*"), lab)
    assert matches(s.ALabel("done", "*.force"), lab)
    assert not matches(s.ALabel("start", "main.*"), lab)
    assert not matches(s.ALabel("done", "main.hit"), lab)
    assert matches(s.ANot(s.ATau()), lab) and matches(s.ATau(), Label(LabelKind.TAU))
    assert not matches(s.ALabel("done", "*"), Label(LabelKind.TAU))


def test_state_predicates() -> None:
    assert sat("running(main.a)") == {1}
    assert sat("running(main.*)") == {1, 2}
    assert sat("stable") == {1, 2, 3}
    assert sat("final") == {3}


def test_modalities() -> None:
    assert sat("<done(main.a)> true") == {1}
    assert sat("[fail(*)] false") == {0, 2, 3}
    assert sat("<start(main.a) . done(main.a)> true") == {0}
    assert sat("<start(main.b)+> true") == {2}
    assert sat("<true*> final") == {0, 1, 2, 3}
    assert sat("[start(main.a) . (done(*) | fail(*))] final") == {1, 2, 3}  # from 0, done(a) leads to 2
    assert sat("[true] false") == {3}
    assert sat("<(start(main.a) . done(main.a))*> running(main.b)") == {0, 2}


def test_fixpoints() -> None:
    inevitably_final = "mu X. final || (<true>true && [true]X)"
    assert sat(inevitably_final) == {3}  # state 2 may loop on start(main.b) for ever
    assert sat("nu X. <start(main.b)> X") == {2}
    assert sat("nu X. <true> X") == {0, 1, 2}
    # alternation depth 2: infinitely often start(main.b) / done(main.b)
    assert sat("nu Z. mu Y. (<start(main.b)> Z || <true> Y)") == {0, 1, 2}
    assert sat("nu Z. mu Y. (<done(main.b)> Z || <true> Y)") == set()


def test_box_star_is_a_greatest_fixpoint() -> None:
    mc = ModelChecker(SMALL)
    for body in ("running(main.b) || final", "!running(main.a)", "<true*> final"):
        boxed = mc.sat(parse_formula(f"[true*] ({body})"))
        fix = mc.sat(parse_formula(f"nu X. ({body}) && [true] X"))
        assert boxed == fix, body


def test_counterexamples_are_shortest_and_stop_where_no_path_shows_more() -> None:
    mc = ModelChecker(SMALL)
    # a safety property: the shortest path to a state where `main.b` runs
    assert [
        str(SMALL.transitions[t].label) for t in counterexample(mc, parse_formula("[true*] !running(main.b)"))
    ] == [
        "start(main.a)",
        "done(main.a)",
    ]
    # the same property as a greatest fixpoint: unfolding follows the approximants
    path = counterexample(mc, parse_formula("nu X. !final && [true] X"))
    assert [str(SMALL.transitions[t].label) for t in path] == ["start(main.a)", "fail(main.a)"]
    # a failing diamond has no finite witness
    assert counterexample(mc, parse_formula("<done(main.b)> true")) == []
    # a holding formula has none either
    assert counterexample(mc, parse_formula("<true*> final")) == []
    # the failing conjunct is the one explained
    path = counterexample(mc, parse_formula("<true*> final && [start(main.a)] running(main.b)"))
    assert [str(SMALL.transitions[t].label) for t in path] == ["start(main.a)"]


# ------------------------------------------------------------------ random LTSs and formulas
_LABELS = ["start(main.a)", "done(main.a)", "fail(main.b)", "start(main.b)", "tau"]


@st.composite
def small_ltss(draw: st.DrawFn) -> Lts:
    n = draw(st.integers(1, 5))
    states = [
        state(
            stable=draw(st.booleans()),
            root=draw(st.sampled_from([RootStatus.RUNNING, RootStatus.DONE])),
            running=draw(st.sets(st.sampled_from(["main", "main.a", "main.b"]))),
        )
        for _ in range(n)
    ]
    edges = draw(
        st.lists(
            st.tuples(st.integers(0, n - 1), st.sampled_from(_LABELS), st.integers(0, n - 1)), max_size=8
        )
    )
    return make_lts(states, edges)


@settings(max_examples=150, deadline=None)
@given(small_ltss(), formulas(patterns=("main.a", "main.b", "main.*")))
def test_negation_normal_form_keeps_the_meaning(lts: Lts, f: s.Formula) -> None:
    mc = ModelChecker(lts)
    assert mc.sat(nnf(f)) == mc.sat(f)
    assert mc.sat(nnf(f, negated=True)) == mc.all - mc.sat(f)


@settings(max_examples=150, deadline=None)
@given(small_ltss(), formulas(depth=2, patterns=("main.a", "main.b")))
def test_counterexample_of_a_box_reaches_a_violation(lts: Lts, f: s.Formula) -> None:
    mc = ModelChecker(lts)
    box = s.FBox(s.RStar(s.RAct(s.ATrue())), f)
    if lts.initial in mc.sat(box):
        assert counterexample(mc, box) == []
        return
    path = counterexample(mc, box)
    # follow the path: it is a path of the LTS from the initial state …
    cur = lts.initial
    for t in path:
        assert lts.transitions[t].src == cur
        cur = lts.transitions[t].dst
    # … and its first prefix that ends outside `f` is as short as any (breadth-first)
    bad = mc.all - mc.sat(f)
    from tests.verifier.verifier_support import distances

    k = next(i for i in range(len(path) + 1) if _state_after(lts, path[:i]) in bad)
    assert k == min(d for st_, d in distances(lts).items() if st_ in bad)


def _state_after(lts: Lts, path: list[int]) -> int:
    return lts.initial if not path else lts.transitions[path[-1]].dst


def test_least_fixpoint_failures_give_lassos() -> None:
    mc = ModelChecker(SMALL)
    from dcaverify.logic.checker import counterexample_run

    for text in (
        "[true*] mu X. (<true>true && [!done(main.b)] X)",  # after anything, eventually done(main.b)
        "mu X. final || (<true>true && [true]X)",  # inevitably final
    ):
        path, cycle = counterexample_run(mc, parse_formula(text))
        assert [str(SMALL.transitions[t].label) for t in path] == [
            "start(main.a)",
            "done(main.a)",
            "start(main.b)",
        ]
        assert cycle == 2, text  # state 2 loops on start(main.b) for ever
    # a least fixpoint that fails at a dead end gives a finite trace
    path, cycle = counterexample_run(mc, parse_formula("mu X. <true>true && [!start(main.b)] X"))
    assert [str(SMALL.transitions[t].label) for t in path] == [
        "start(main.a)",
        "done(main.a)",
        "done(main.b)",
    ]
    assert cycle is None


@settings(max_examples=150, deadline=None)
@given(small_ltss(), formulas(depth=3, patterns=("main.a", "main.b")))
def test_every_counterexample_is_a_run_of_the_lts(lts: Lts, f: s.Formula) -> None:
    from dcaverify.logic.checker import counterexample_run

    mc = ModelChecker(lts)
    path, cycle = counterexample_run(mc, f)
    if lts.initial in mc.sat(f):
        assert (path, cycle) == ([], None)
        return
    visited = [lts.initial]
    for t in path:
        assert lts.transitions[t].src == visited[-1]
        visited.append(lts.transitions[t].dst)
    if cycle is not None:
        assert visited[cycle] == visited[-1]
