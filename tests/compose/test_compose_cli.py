"""``dca-check --engine`` / ``--max-memory``, aggregated resource conflicts, and the report
of which engine decided what."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcacli.main import check_main
from dcaverify.verdict import CheckName, Status
from dcaverify.verify import Engine, run_checks
from tests.verifier.verifier_support import load, replay


def _placing(n: int, root_op: str = ",") -> str:
    insts = " ".join(f'f{i} instof F("o{i}"); p{i} instof P("o{i}");' for i in range(n))
    branches = f" {root_op} ".join(f"f{i} : p{i}" for i in range(n))
    return (
        "controller F(o) { terminates; may fail; }\ncontroller P(o) { terminates; uses arm; }\n"
        f"process main() {{ instantiated_processes {{ {insts} }} internal_event_actions {{ {branches} }} }}\n"
    )


def test_many_conflicting_pairs_aggregate_to_one_finding_per_resource_on_both_engines() -> None:
    model = load(_placing(6))
    flat = run_checks(model, engine=Engine.FLAT)
    comp = run_checks(model, engine=Engine.COMPOSITIONAL)
    for rep in (flat, comp):
        (conflict,) = [r for r in rep.all_results if r.check is CheckName.RESOURCE_CONFLICT]
        assert conflict.status is Status.FAIL and conflict.subject == "arm: 6 controllers"
        assert conflict.overlaps_total == 15 and len(conflict.overlaps) == 15
        states = replay(flat.ltss["main"], conflict.trace)
        a, b = conflict.overlaps[0]
        assert {a, b} <= flat.ltss["main"].states[states[-1]].running
    f = next(r for r in flat.all_results if r.check is CheckName.RESOURCE_CONFLICT)
    c = next(r for r in comp.all_results if r.check is CheckName.RESOURCE_CONFLICT)
    assert len(f.trace) == len(c.trace) and set(f.overlaps) == set(c.overlaps)
    assert comp.engines["main"].decided_by["resource-conflict"] == "compositional"
    assert flat.engines["main"].decided_by["resource-conflict"] == "flat"


def test_a_thousand_placing_actions_report_readably_and_quickly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "tidy.dca"
    spec.write_text(_placing(300))
    assert check_main([str(spec), "--color", "never"]) == 1
    out = capsys.readouterr().out
    assert "decided compositionally: 300 independent operands of `,` (1 distinct" in out
    assert out.count("resource-conflict") == 1 and "44,850 pairs" in out
    assert len(out.splitlines()) < 1_000
    assert check_main([str(spec), "--json"]) == 1
    obj = json.loads(capsys.readouterr().out)
    (conflict,) = [c for c in obj["checks"] if c["check"] == "resource-conflict"]
    assert conflict["overlaps_total"] == 44_850 and len(conflict["overlaps"]) == 1_000
    assert obj["engines"]["main"]["decided_by"]["deadlock"] == "compositional"
    assert obj["engines"]["main"]["compositional"]["distinct"] == 1


def test_auto_keeps_small_specs_on_the_flat_engine_and_says_why() -> None:
    rep = run_checks(load(_placing(3)), engine=Engine.AUTO)
    info = rep.engines["main"]
    assert set(info.decided_by.values()) == {"flat"} and "small enough" in info.note


def test_a_root_that_is_not_a_comma_falls_back_and_says_so() -> None:
    # `;`, `:` and `:;` of single operands are composed part by part
    loop = _placing(1).replace("f0 : p0", "f0 :; p0")
    for text in (_placing(3, ";"), _placing(3, ":"), loop):
        rep = run_checks(load(text), engine=Engine.COMPOSITIONAL)
        assert set(rep.engines["main"].decided_by.values()) == {"compositional"}
        flat = run_checks(load(text), engine=Engine.FLAT)
        verdicts = [
            {(r.check, r.status, r.subject, len(r.trace)) for r in x.all_results} for x in (rep, flat)
        ]
        assert verdicts[0] == verdicts[1]


def test_the_memory_limit_ends_a_flat_exploration_with_a_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "wide.dca"
    spec.write_text(_placing(9, ","))
    assert check_main([str(spec), "--engine", "flat", "--max-memory", "16", "--color", "never"]) == 6
    out = capsys.readouterr().out
    assert "the flat engine gave up exploring `main`" in out and "memory limit of 16 MiB" in out
    assert "inconclusive: an engine gave up" in out.splitlines()[-1]


def test_bad_engine_and_memory_values_are_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["x.dca", "--engine", "fast"],
        ["x.dca", "--max-memory", "lots"],
        ["x.dca", "--max-memory", "1"],
    ):
        with pytest.raises(SystemExit) as e:
            check_main(argv)
        assert e.value.code == 2
    assert "--max-memory" in capsys.readouterr().err
