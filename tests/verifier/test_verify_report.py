"""run_checks, the human report, the JSON object, and the dca-check plug-in."""

from __future__ import annotations

import argparse
import json

import pytest

import dcaverify.checks as plugin
from dcaverify.report import render_report, report_json
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.verify import CHECKS, run_checks
from tests.verifier.verifier_support import load

DEADLOCK = """controller Producer(h) { outputs Out; terminates; }
controller Consumer(h) { inputs In; terminates; needs In; }
process main() {
    instantiated_processes { p instof Producer("h1"); c instof Consumer("h1"); }
    internal_connections(p, data) { p, Out -> c, In; }
    internal_event_actions { p[data] ; c }
}
"""

TWO_ROOTS = """controller Step(h) { terminates; }
controller Forever(h) { runs forever; }
process First() { instantiated_processes { a instof Step("h1"); } internal_event_actions { a } }
process Second() { instantiated_processes { f instof Forever("h1"); } internal_event_actions { f } }
"""


def test_every_check_appears_and_the_exit_code_follows_failures() -> None:
    model = load(DEADLOCK)
    report = run_checks(model)
    names = {r.check for r in report.all_results}
    assert names == set(CHECKS) - {CheckName.PROPERTY}  # no property declared: none to report
    assert report.exit_code == 1 and report.failed
    assert report.lts_sizes == {"main": {"states": 5, "transitions": 4}}
    clean = run_checks(
        load(
            "controller S(h) { terminates; }\nprocess main() { instantiated_processes "
            '{ a instof S("h"); } internal_event_actions { a } }\n'
        )
    )
    assert clean.exit_code == 0 and all(r.status is Status.PASS for r in clean.all_results)


def test_only_runs_the_named_checks() -> None:
    report = run_checks(load(DEADLOCK), only={CheckName.DEADLOCK})
    assert [r.check for r in report.all_results] == [CheckName.DEADLOCK]


def test_human_report_numbers_witnesses_and_shows_source_lines() -> None:
    model = load(DEADLOCK, "door.dca")
    text = render_report(run_checks(model), model)
    lines = text.splitlines()
    assert lines[0] == "main: 5 states, 4 transitions"
    assert any(line.startswith("  ✗ deadlock") and "`main.c` waits for input `In`" in line for line in lines)
    assert "    witness 1 (trace, 4 steps):" in text
    assert "    witness 2 (trace, 4 steps):" in text  # non-termination, numbered on
    step4 = next(line for line in lines if line.strip().startswith("4. start(main.c)"))
    assert "door.dca:6:40" in step4 and step4.endswith("internal_event_actions { p[data] ; c }")
    step1 = next(line for line in lines if line.strip().startswith("1. start(main)"))
    assert "door.dca:3:1" in step1 and step1.endswith("process main() {")
    assert lines[-1] == "2 failed, 4 passed"
    assert "\x1b[" not in text and "\x1b[" in render_report(run_checks(model), model, color=True)


def test_lasso_is_marked() -> None:
    text = """controller Risky(h) { terminates; may fail; }
controller Step(h) { terminates; }
process main() {
    instantiated_processes { s instof Risky("h1"); a instof Step("h1"); }
    internal_event_actions { s :; a }
}
"""
    model = load(text)
    out = render_report(run_checks(model), model)
    assert "witness 1 (lasso, 6 steps):" in out
    assert "↻ from here the run repeats for ever:" in out


def test_json_report() -> None:
    model = load(DEADLOCK)
    data = report_json(run_checks(model))
    json.dumps(data)  # serialisable
    assert data["lts"] == {"states": 5, "transitions": 4}
    checks = data["checks"]
    assert isinstance(checks, list)
    first = checks[0]
    assert set(first) >= {"check", "status", "subject", "message", "trace", "spans"}
    assert first["check"] == "deadlock" and first["status"] == "fail"
    assert first["trace"] == ["start(main)", "start(main.p)", "done(main.p)", "start(main.c)"]
    assert first["spans"][0] == {"file": "spec.dca", "line": 6, "column": 40, "end_line": 6, "end_column": 41}
    assert {c["check"] for c in checks} <= {n.value for n in CheckName}
    assert {c["status"] for c in checks} <= {"pass", "fail", "warn"}


def test_several_roots_sum_and_list_per_root() -> None:
    model = load(TWO_ROOTS)
    report = run_checks(model)
    assert set(report.results) == {"First", "Second"}
    data = report_json(report)
    per = data["lts"]["roots"]  # type: ignore[index]
    assert data["lts"]["states"] == per["First"]["states"] + per["Second"]["states"]  # type: ignore[index]
    roots = {c["root"] for c in data["checks"]}  # type: ignore[union-attr]
    assert roots == {"First", "Second"}
    text = render_report(report, model)
    assert text.splitlines()[0].startswith("First: ") and "\nSecond: " in text


def test_check_result_json_and_names() -> None:
    r = CheckResult(CheckName.DEAD_CODE, Status.WARN, "main.x", "never started")
    assert r.to_json()["check"] == "dead-code" and r.to_json()["trace"] == []
    assert CheckName.parse("non-termination") is CheckName.NON_TERMINATION
    with pytest.raises(ValueError, match="the checks are: deadlock"):
        CheckName.parse("deadlocks")
    assert [s.symbol for s in Status] == ["✓", "✗", "!"]


def test_dca_check_plugin() -> None:
    parser = argparse.ArgumentParser()
    plugin.add_arguments(parser)
    args = parser.parse_args(["--only", "deadlock,dead-code", "--max-states", "50"])
    model = load(DEADLOCK)
    checks = plugin.run_checks(model, args)
    assert [c["check"] for c in checks] == ["deadlock", "dead-code"]
    assert "witness 1" in plugin.render_checks(checks, model, args)
    with pytest.raises(ValueError, match="unknown check"):
        plugin.run_checks(model, argparse.Namespace(only=["nope"], max_states=10, progress=False))
    for bad in (["--only", "nope"], ["--max-states", "0"], ["--max-states", "many"]):
        with pytest.raises(SystemExit) as info:
            parser.parse_args(bad)
        assert info.value.code == 2
