"""User properties through the whole pipeline: each pattern holding and broken, exact
witnesses, relative paths, and formula errors located in the spec."""

from __future__ import annotations

from dcaverify.checks.properties import check_properties
from dcaverify.verdict import CheckName, Status
from semantics.formula import syntax as s
from semantics.frontend import load_text
from tests.verifier.verifier_support import load, load_lts, replay

BASE = """controller Step(h) { terminates; }
controller Risky(h) { terminates; may fail; }
process main() {
    instantiated_processes { a instof Step("h1"); b instof Risky("h1"); c instof Step("h1"); }
    internal_event_actions { a ; (b : c) }
    properties {
%s
    }
}
"""


def run(props: str) -> dict[str, tuple[str, tuple[str, ...], int | None]]:
    model, lts = load_lts(BASE % props)
    out = {}
    for r in check_properties(model, lts):
        assert r.check is CheckName.PROPERTY
        if r.trace:
            replay(lts, r.trace)
        out[r.subject.split(": ", 1)[1]] = (r.status.value, r.trace, r.cycle_start)
    return out


def test_never_and_always() -> None:
    got = run(
        "p1: never running(a) && running(b);\n"
        "p2: always running(a) || running(b);\n"
        "p3: always !running(a) -> (running(b) || running(c));\n"
    )
    assert got["p1"] == ("pass", (), None)
    assert got["p2"] == (
        "fail",
        ("start(main)", "start(main.a)", "done(main.a)", "start(main.b)", "done(main.b)", "start(main.c)"),
        None,
    )
    assert got["p3"] == ("pass", (), None)


def test_precedence() -> None:
    got = run("p1: start(c) only after done(b);\np2: start(b) only after done(c);\n")
    assert got["p1"] == ("pass", (), None)
    assert got["p2"] == ("fail", ("start(main)", "start(main.a)", "done(main.a)", "start(main.b)"), None)


def test_response_under_weak_fairness() -> None:
    got = run("p1: after done(a) eventually start(b);\np2: after start(b) eventually done(c);\n")
    assert got["p1"] == ("pass", (), None)
    # b may fail, and then c never runs: the run ends without done(c)
    assert got["p2"] == (
        "fail",
        ("start(main)", "start(main.a)", "done(main.a)", "start(main.b)", "fail(main.b)", "fail(main)"),
        None,
    )


def test_response_lasso_and_fairness() -> None:
    loop = """controller Step(h) { terminates; }
controller Maybe(h) { may terminate; }
process main() {
    instantiated_processes { s instof Step("h1"); a instof Step("h1"); t instof %s("h1"); }
    internal_event_actions { (s :; a) # t }
    properties { ends: after start(t) eventually done(t); }
}
"""
    model, lts = load_lts(loop % "Step")
    [r] = check_properties(model, lts)
    assert r.status is Status.PASS  # t terminates: weak fairness makes it end
    model, lts = load_lts(loop % "Maybe")
    [r] = check_properties(model, lts)
    assert r.status is Status.FAIL
    # t `may terminate`: the loop may go on for ever while t never ends (a fair lasso)
    assert r.cycle_start == 3
    assert r.trace == (
        "start(main)",
        "start(main.s)",
        "start(main.t)",
        "done(main.s)",
        "start(main.a)",
        "done(main.a)",
        "start(main.s)",
    )


def test_relative_paths_in_a_sub_group() -> None:
    text = """controller Step(h) { terminates; }
process Pair(h) {
    instantiated_processes { x instof Step(h); y instof Step(h); }
    internal_event_actions { x ; y }
    properties {
        order: start(y) only after done(x);
        f: formula "[true*] !(running(x) && running(y))";
        g: formula "[true* . done(main.p.x)] <true*> running(y)";
        h: formula "<true*> running(main.q.x)";
    }
}
process main() {
    instantiated_processes { p instof Pair("h1"); q instof Pair("h1"); }
    internal_event_actions { p, q }
}
"""
    model, lts = load_lts(text)
    results = {r.subject: r.status for r in check_properties(model, lts)}
    assert results == {
        "main.p: order": Status.PASS,
        "main.p: f": Status.PASS,
        "main.p: g": Status.PASS,
        "main.p: h": Status.PASS,
        "main.q: order": Status.PASS,
        "main.q: f": Status.PASS,
        "main.q: g": Status.FAIL,  # `done(main.p.x)`, then `main.q.y` may already have run
        "main.q: h": Status.PASS,
    }


def test_formula_failure_has_a_counterexample() -> None:
    got = run('f: formula "[true*] !running(c)";\n')
    assert got["f"][0] == "fail"
    assert got["f"][1][-1] == "start(main.c)"


def test_formula_errors_are_front_end_errors_located_in_the_spec() -> None:
    # Elaboration parses and resolves formulas, so no model (and no check) ever sees a bad one.
    bad = load_text(BASE % '        bad: formula "[true*] running(a) &&";\n', "spec.dca")
    assert bad.model is None
    assert [(d.code, d.span.line, d.span.column) for d in bad.diagnostics] == [("E0212", 7, 44)]
    assert "ends too early" in bad.diagnostics[0].message
    ghost = load_text(BASE % '        ghost: formula "<true*> running(zz)";\n', "spec.dca")
    assert ghost.model is None
    assert [(d.code, d.span.line, d.span.column) for d in ghost.diagnostics] == [("E0210", 7, 33)]
    assert "`main.zz` names no instance" in ghost.diagnostics[0].message


def test_a_model_carries_each_formula_resolved() -> None:
    model = load(BASE % '        f: formula "[true*] !running(c)";\n')
    (p,) = model.properties
    assert p.formula is not None
    assert s.show(p.formula) == "[true*](!(running(main.c)))"
