"""The term interpreter against the reaction rules of §4.2, on hand-written cases.

Each case runs a small spec with puppet controllers and compares the runtime's labels
with the order §4.2 prescribes (written out by hand here, independently of the
explorer), then checks flattening and the static tables.
"""

from __future__ import annotations

import pytest

from dcagen.runtime import Leaf, Node, Op, compile_term, flatten
from dcagen.runtime.interp import Interpreter, Outcome, ReactionLivelock
from tests.runtime.runtime_helpers import deployment_of_text, puppet_runtime


def _spec(term: str, groups: str = "", **ctrls: str) -> str:
    decls = "\n".join(f"controller {n.capitalize()}(h) {{ {c} }}" for n, c in ctrls.items())
    insts = " ".join(f'{n} instof {n.capitalize()}("h");' for n in ctrls)
    main = f"process main() {{ instantiated_processes {{ {insts} }}\n internal_event_actions {{ {term} }} }}"
    return f"{decls}\n{groups}\n{main}"


def _short(labels: list[str]) -> list[str]:
    return [x.replace("(main.", "(") for x in labels]


def _run(text: str, events: list[tuple[str, bool]]) -> list[str]:
    _, dep = deployment_of_text(text)
    rt = puppet_runtime(dep)
    rt.init()
    rt.start()
    for path, ok in events:
        impl = rt.controllers[f"main.{path}"].impl
        impl.done(None) if ok else impl.fail("x")
    return _short(rt.recorder.labels())


def test_par_waits_for_both_and_fails_if_one_failed() -> None:
    text = _spec("a, b", a="may fail;", b="")
    assert _run(text, [("a", False), ("b", True)]) == [
        "start(main)",
        "start(a)",
        "start(b)",
        "fail(a)",
        "done(b)",
        "fail(main)",
    ]


def test_seq_continues_after_failure_cond_stops() -> None:
    seq = _spec("a ; b", a="may fail;", b="")
    assert _run(seq, [("a", False), ("b", True)]) == [
        "start(main)",
        "start(a)",
        "fail(a)",
        "start(b)",
        "done(b)",
        "done(main)",
    ]
    cond = _spec("a : b", a="may fail;", b="")
    assert _run(cond, [("a", False)]) == ["start(main)", "start(a)", "fail(a)", "fail(main)"]


def test_disabling_aborts_the_loser_in_post_order_left_to_right() -> None:
    text = _spec("(a, b) # c", a="", b="", c="")
    assert _run(text, [("c", True)]) == [
        "start(main)",
        "start(a)",
        "start(b)",
        "start(c)",
        "done(c)",
        "stop(a)",
        "stop(b)",
        "done(main)",
    ]


def test_group_stop_comes_after_its_children() -> None:
    groups = (
        'process G() { instantiated_processes { x instof X("h"); y instof Y("h"); } '
        "internal_event_actions { x, y } }"
    )
    text = _spec("g # c", groups=groups, c="").replace(
        'instantiated_processes { c instof C("h"); }',
        'instantiated_processes { c instof C("h"); g instof G(); }',
    )
    text = "controller X(h) { }\ncontroller Y(h) { }\n" + text
    assert _run(text, [("c", True)]) == [
        "start(main)",
        "start(g)",
        "start(g.x)",
        "start(g.y)",
        "start(c)",
        "done(c)",
        "stop(g.x)",
        "stop(g.y)",
        "stop(g)",
        "done(main)",
    ]


def test_empty_group_ends_at_once_and_left_priority_of_disabling() -> None:
    groups = "process E() { }"
    text = (
        "controller A(h) { }\n"
        + groups
        + (
            '\nprocess main() { instantiated_processes { e instof E(); a instof A("h"); } '
            "internal_event_actions { e # a } }\n"
        )
    )
    # `e` ends at once while `#` reacts its left side first: `a` never starts.
    assert _run(text, []) == ["start(main)", "start(e)", "done(e)", "done(main)"]
    text2 = text.replace("e # a", "a # e")
    assert _run(text2, []) == ["start(main)", "start(a)", "start(e)", "done(e)", "stop(a)", "done(main)"]


def test_recurrent_composition_restarts_and_fails_on_p_failure() -> None:
    text = _spec("p :; q", p="may fail;", q="")
    assert _run(text, [("p", True), ("q", True), ("p", False)]) == [
        "start(main)",
        "start(p)",
        "done(p)",
        "start(q)",
        "done(q)",
        "start(p)",
        "fail(p)",
        "fail(main)",
    ]


def test_livelock_of_recurrent_empty_groups_is_reported() -> None:
    term = compile_term(Node(Op.REC, (Leaf("e1"), Leaf("e2"))))
    interp = Interpreter(term, lambda node, value: Outcome(True), lambda node: None)
    with pytest.raises(ReactionLivelock):
        interp.start(interp.new_state(), 0)


def test_flattening_merges_associative_chains_but_not_right_nested_disabling() -> None:
    a, b, c = Leaf("a"), Leaf("b"), Leaf("c")
    assert flatten(Node(Op.PAR, (Node(Op.PAR, (a, b)), c))) == Node(Op.PAR, (a, b, c))
    assert flatten(Node(Op.SEQ, (a, Node(Op.SEQ, (b, c))))) == Node(Op.SEQ, (a, b, c))
    assert flatten(Node(Op.DIS, (Node(Op.DIS, (a, b)), c))) == Node(Op.DIS, (a, b, c))
    right = Node(Op.DIS, (a, Node(Op.DIS, (b, c))))
    assert flatten(right) == right
    rec = Node(Op.REC, (a, Node(Op.REC, (b, c))))
    assert flatten(rec) == rec


def test_right_nested_disabling_keeps_its_abort_order() -> None:
    # P # (Q # R) with Q winning: Q#R aborts R first, then the outer # aborts P.
    text = _spec("p # (q # r)", p="", q="", r="")
    assert _run(text, [("q", True)]) == [
        "start(main)",
        "start(p)",
        "start(q)",
        "start(r)",
        "done(q)",
        "stop(r)",
        "stop(p)",
        "done(main)",
    ]
    text2 = _spec("(p # q) # r", p="", q="", r="")
    assert _run(text2, [("q", True)]) == [
        "start(main)",
        "start(p)",
        "start(q)",
        "start(r)",
        "done(q)",
        "stop(p)",
        "stop(r)",
        "done(main)",
    ]


def test_compiled_tables_and_depth_of_a_long_chain() -> None:
    leaves = [Leaf(f"c{i}") for i in range(3000)]
    t: Node | Leaf = leaves[0]
    for x in leaves[1:]:
        t = Node(Op.PAR, (t, x))
    ct = compile_term(t)
    assert ct.depth == 2 and ct.size == 3001
    assert ct.parent[0] == -1 and all(ct.parent[i] == 0 for i in range(1, 3001))
    assert [ct.leaf_child[i] for i in ct.children[0][:3]] == ["c0", "c1", "c2"]
