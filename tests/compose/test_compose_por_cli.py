"""``dca-check`` decides deadlock by stubborn sets where the flat exploration of a root stops
at a limit (the root's operands interact, so the compositional engine cannot split it)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.bench_por import guarded, shared
from dcacli.main import check_main
from dcaverify.verdict import CheckName, Status
from dcaverify.verify import Engine, run_checks
from tests.verifier.verifier_support import load


def test_shared_family_past_the_state_limit_decides_deadlock_by_stubborn_sets(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # N = 12 passes the default 1,000,000 states flat (bench_por); a lower limit keeps it quick
    # tangled: every operand runs `m` inside its `;`, so the operands form one cluster
    spec = tmp_path / "shared.dca"
    spec.write_text(shared(12, tangled=True))
    assert check_main([str(spec), "--json", "--max-states", "20000"]) == 1
    obj = json.loads(capsys.readouterr().out)
    info = obj["engines"]["main"]
    assert info["decided_by"]["deadlock"] == "stubborn sets"
    # no `#`: the goal-directed reduction has nothing to look for and says so at once
    assert info["decided_by"]["preemption"] == "stubborn sets"
    assert {e for c, e in info["decided_by"].items() if c not in ("deadlock", "preemption")} == {"flat"}
    assert info["stubborn_sets"]["states"] < 100 and info["flat"]["states"] >= 20_000
    assert "deadlock was decided by stubborn sets" in obj["stopped"]["main"]
    assert obj["complete"] is False
    checks = {c["check"]: c for c in obj["checks"] if c["status"] != "pass" or c["check"] == "deadlock"}
    dead = checks["deadlock"]
    assert dead["status"] == "fail" and not dead["partial"] and dead["subject"] == "main.m"
    # the first chain (start(main), then each a_i and m started: 1 + 2N), then every operand's
    # `a_i ; b_i` ends (3 steps each): the flat engine's nearest deadlock (test_por, N <= 10)
    assert len(dead["trace"]) == 1 + 2 * 12 + 3 * 12
    # what stubborn sets do not decide stays honestly partial
    for name in ("non-termination", "resource-conflict", "dead-code"):
        assert checks[name]["partial"] and checks[name]["status"] == "warn"


def test_the_flat_engine_and_a_complete_exploration_keep_the_flat_verdict() -> None:
    model = load(shared(12, tangled=True))
    flat = run_checks(model, engine=Engine.FLAT, max_states=20_000)
    assert flat.engines["main"].decided_by["deadlock"] == "flat" and not flat.engines["main"].stubborn
    (dead,) = [r for r in flat.all_results if r.check is CheckName.DEADLOCK]
    assert dead.partial and dead.status is Status.WARN
    small = run_checks(load(shared(4, tangled=True)), engine=Engine.AUTO)
    assert small.engines["main"].decided_by["deadlock"] == "flat" and small.complete


def test_guarded_family_past_the_state_limit_decides_preemption_by_stubborn_sets(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # each `((a_i ; b_i) , m) # t_i` with a starved `t_i`, `m` shared by all (one cluster): 12
    # `fail`s (the right side never wins); the flat explorer stops at the limit, the
    # goal-directed reduction decides them
    spec = tmp_path / "guarded.dca"
    spec.write_text(guarded(12, starved=True, tangled=True))
    assert check_main([str(spec), "--json", "--max-states", "20000"]) == 1
    obj = json.loads(capsys.readouterr().out)
    info = obj["engines"]["main"]
    assert info["decided_by"]["preemption"] == "stubborn sets"
    # no deadlock to find: proving that takes the deadlock reduction past this low limit
    assert info["decided_by"]["deadlock"] == "flat"
    assert info["stubborn_sets"]["preemption_states"] < 1_000 <= 20_000 <= info["flat"]["states"]
    assert "preemption was decided by stubborn sets" in obj["stopped"]["main"]
    # one finding for the 12 alike (the report aggregates them), decided, not partial
    (pre,) = [c for c in obj["checks"] if c["check"] == "preemption"]
    assert pre["status"] == "fail" and not pre["partial"] and pre["members"]["total"] == 12
    # the nearest run on which the left side wins: the first chain (start(main), then each
    # a_i, m and t_i started: 1 + 3N), then `a_i`, `b_i` and `m` end and the decision's chain
    # (done(a), start(b), done(b), done(m), stop(t))
    assert len(pre["trace"]) == 1 + 3 * 12 + 5


def test_the_flat_engine_keeps_preemption_partial_past_the_limit() -> None:
    rep = run_checks(load(guarded(12, starved=True, tangled=True)), engine=Engine.FLAT, max_states=20_000)
    assert rep.engines["main"].decided_by["preemption"] == "flat"
    pre = [r for r in rep.all_results if r.check is CheckName.PREEMPTION]
    assert pre and all(r.partial or r.status is Status.FAIL for r in pre)
