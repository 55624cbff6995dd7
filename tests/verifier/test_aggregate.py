"""Findings at scale (:mod:`dcaverify.aggregate`): more than ``AGGREGATE_ABOVE`` findings of
one kind are one line of the text report and one entry of ``--json``, with their count,
the first subjects and one witness; at most ``AGGREGATE_ABOVE`` are reported as they are."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import dcaverify.aggregate as aggregate_module
from benchmarks.bench_scale import DOOR, fleet_spec
from dcacli.main import check_main
from dcaverify.report import render_report, report_json
from dcaverify.verdict import AGGREGATE_ABOVE, CheckName
from dcaverify.verify import Engine, VerifyReport, run_checks
from semantics.model import Model
from tests.verifier.verifier_support import load

HEAD = (
    "controller R() { runs forever; }\ncontroller T() { terminates; }\n"
    "process G() { instantiated_processes { a instof R(); b instof T(); c instof T(); }\n"
    " internal_event_actions { GTERM } }\n"
)


def _groups(k: int, gterm: str = "a # b") -> tuple[Model, VerifyReport]:
    insts = " ".join(f"g{i} instof G();" for i in range(1, k + 1))
    term = " , ".join(f"g{i}" for i in range(1, k + 1))
    text = HEAD.replace("GTERM", gterm) + (
        f"process main() {{ instantiated_processes {{ {insts} }} internal_event_actions {{ {term} }} }}\n"
    )
    model = load(text)
    return model, run_checks(model, engine=Engine.COMPOSITIONAL)


def _lines(text: str, check: CheckName) -> list[str]:
    return [line for line in text.splitlines() if line[4:].startswith(check.value + " ")]


def test_one_preemption_of_a_group_type_in_many_groups_is_one_finding() -> None:
    model, rep = _groups(12)
    assert len([r for r in rep.all_results if r.check is CheckName.PREEMPTION]) == 12
    text = render_report(rep, model)
    (line,) = _lines(text, CheckName.PREEMPTION)
    assert (
        "a # b (in 12 groups): in `main.g1`, `main.g2`, `main.g3` and 9 more: the left side `a` never wins"
        in line
    )
    assert text.count("witness") == 1 + sum(
        1 for r in rep.all_results if r.steps and r.check is not CheckName.PREEMPTION
    )
    (entry,) = [c for c in report_json(rep)["checks"] if c["check"] == "preemption"]  # type: ignore[index]
    assert entry["members"] == {
        "total": 12,
        "listed": 12,
        "subjects": [f"main.g{i}: a # b" for i in range(1, 13)],
    }
    assert entry["steps"] and entry["trace"]
    # the summary still counts every finding (`c` is dead code in each group)
    assert text.splitlines()[-1].endswith("24 warnings")


def test_at_most_aggregate_above_findings_are_reported_as_they_are() -> None:
    model, rep = _groups(AGGREGATE_ABOVE)
    text = render_report(rep, model)
    assert len(_lines(text, CheckName.PREEMPTION)) == AGGREGATE_ABOVE
    assert all("members" not in c for c in report_json(rep)["checks"])  # type: ignore[union-attr]


def test_the_json_lists_at_most_max_listed_subjects(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(aggregate_module, "MAX_LISTED", 5)
    _, rep = _groups(12)
    (entry,) = [c for c in report_json(rep)["checks"] if c["check"] == "preemption"]  # type: ignore[index]
    assert entry["members"]["total"] == 12 and entry["members"]["listed"] == 5
    assert len(entry["members"]["subjects"]) == 5


def test_dead_code_and_concurrent_use_in_many_groups_aggregate_too() -> None:
    model, rep = _groups(12, "(a # b) , (b , b)")
    text = render_report(rep, model)
    (dead,) = _lines(text, CheckName.DEAD_CODE)
    assert (
        "12 instances never started: `main.g1.c`, `main.g2.c`, `main.g3.c` and 9 more; as for `main.g1.c`"
        in dead
    )
    (twice,) = _lines(text, CheckName.CONCURRENT_USE)
    assert "12 instances started while running" in twice and "`main.g1.b`" in twice


def test_many_different_composites_of_one_kind_are_one_line() -> None:
    insts = " ".join(f"a{i} instof R(); b{i} instof T();" for i in range(12))
    term = " , ".join(f"(a{i} # b{i})" for i in range(12))
    text = "controller R() { runs forever; }\ncontroller T() { terminates; }\n" + (
        f"process main() {{ instantiated_processes {{ {insts} }} internal_event_actions {{ {term} }} }}\n"
    )
    model = load(text)
    rep = run_checks(model, engine=Engine.COMPOSITIONAL)
    (line,) = _lines(render_report(rep, model), CheckName.PREEMPTION)
    assert "12 `#` composites: `main`; " in line and "as for `main: a0 # b0`" in line


@pytest.mark.timeout(120)
def test_the_fleet_report_stays_readable(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for f in DOOR.glob("*.dca"):
        shutil.copy(f, tmp_path / f.name)
    spec = tmp_path / "fleet.dca"
    spec.write_text(fleet_spec(20), encoding="utf-8")
    assert check_main([str(spec), "--color", "never"]) == 1
    out = capsys.readouterr().out
    assert len(_lines(out, CheckName.PREEMPTION)) == 8  # the eight `#` of the door system
    assert "and 50 more" in out.splitlines()[6]  # runs forever (intended): the first ten and a count
    assert len(out.splitlines()) < 600
    assert check_main([str(spec), "--json"]) == 1
    obj = json.loads(capsys.readouterr().out)
    assert sum(c["check"] == "preemption" for c in obj["checks"]) == 8
