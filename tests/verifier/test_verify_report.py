"""run_checks, the human report, the JSON object, partial explorations, and dca-check's options."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from dcacli.main import build_dca_parser, check_main
from dcaverify.report import render_report, report_json
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.verify import CHECKS, Conclusion, run_checks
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
    assert report.conclusion is Conclusion.FAILED and report.failed and report.complete
    assert report.lts_sizes == {"main": {"states": 5, "transitions": 4}}
    clean = run_checks(
        load(
            "controller S(h) { terminates; }\nprocess main() { instantiated_processes "
            '{ a instof S("h"); } internal_event_actions { a } }\n'
        )
    )
    assert clean.conclusion is Conclusion.CLEAN and all(r.status is Status.PASS for r in clean.all_results)
    assert not any(r.partial for r in clean.all_results)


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


def test_dca_check_options() -> None:
    def parse(*argv: str) -> argparse.Namespace:
        return build_dca_parser().parse_args(["check", "spec.dca", *argv])

    args = parse("--only", "deadlock,dead-code", "--only", "preemption", "--max-states", "50_000")
    assert args.max_states == 50_000
    assert set().union(*args.only) == {CheckName.DEADLOCK, CheckName.DEAD_CODE, CheckName.PREEMPTION}
    for bad in (["--only", "nope"], ["--max-states", "0"], ["--max-states", "many"]):
        with pytest.raises(SystemExit) as info:
            parse(*bad)
        assert info.value.code == 2


#: Eight controllers in parallel: 3^8 configurations, far beyond a limit of 100 states.
WIDE = (
    "controller S(h) { terminates; }\nprocess main() { instantiated_processes { "
    + " ".join(f'c{i} instof S("h");' for i in range(8))
    + " } internal_event_actions { "
    + " , ".join(f"c{i}" for i in range(8))
    + " } }\n"
)


def test_a_partial_exploration_is_inconclusive_and_says_which_verdicts_are_partial() -> None:
    model = load(WIDE)
    report = run_checks(model, max_states=100)
    assert not report.complete and report.conclusion is Conclusion.INCONCLUSIVE
    assert not report.failed and all(r.partial for r in report.all_results)
    summary = render_report(report, model).splitlines()[-1]
    assert "inconclusive: the state limit stopped the exploration, so these verdicts are partial:" in summary
    assert "deadlock (main)" in summary and "non-termination (main)" in summary
    data = report_json(report)
    assert data["complete"] is False
    assert all(c["partial"] is True for c in data["checks"])  # type: ignore[union-attr, index]
    whole = run_checks(model)
    assert whole.complete and whole.conclusion is Conclusion.CLEAN
    assert report_json(whole)["complete"] is True
    assert "inconclusive" not in render_report(whole, model)


def test_a_defect_found_before_the_limit_is_real() -> None:
    # Two controllers on the one arm, beside the eight of WIDE: the conflict shows after a few
    # steps, long before the state limit stops the exploration.
    text = WIDE.replace(
        "controller S(h) { terminates; }",
        "controller S(h) { terminates; }\ncontroller Arm(h) { terminates; uses arm; }",
    ).replace("instantiated_processes { ", 'instantiated_processes { a instof Arm("h"); b instof Arm("h"); ')
    text = text.replace("internal_event_actions { ", "internal_event_actions { a , b , ")
    model = load(text)
    report = run_checks(model, max_states=300)
    assert not report.complete
    assert report.conclusion is Conclusion.FAILED  # the witness is a run of the spec
    failing = [r for r in report.all_results if r.failed]
    assert [r.check for r in failing] == [CheckName.RESOURCE_CONFLICT] and not failing[0].partial
    assert all(r.partial for r in report.all_results if not r.failed)


def test_dca_check_exits_inconclusive_on_a_partial_exploration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "wide.dca"
    spec.write_text(WIDE)
    # the flat engine's partial verdicts (`--engine auto` decides this `,` compositionally)
    assert check_main([str(spec), "--max-states", "100", "--engine", "flat"]) == 6
    out = capsys.readouterr().out
    assert "(state limit reached: the LTS is partial)" in out
    assert "verdicts are partial: deadlock (main)" in out.splitlines()[-1]
    assert check_main([str(spec), "--max-states", "100", "--json", "--engine", "flat"]) == 6
    obj = json.loads(capsys.readouterr().out)
    assert obj["complete"] is False and obj["ok"] is False
    assert {c["partial"] for c in obj["checks"]} == {True}
    assert check_main([str(spec), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["complete"] is True and obj["ok"] is True and {c["partial"] for c in obj["checks"]} == {False}
