"""Specs too large for an engine: each engine stopped by ``--max-states`` and by
``--max-memory`` says which engine gave up, where, after how many states, at how much
memory; the verdicts another engine decided stay decided; the LTS exports of a flat LTS
that is too large write nothing and say why (exit 6, or 1 when a check failed)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from benchmarks.bench_explore import tidy_up_spec
from dcacli.main import check_main
from dcaverify.verdict import CheckName
from dcaverify.verify import Conclusion, Engine, run_checks
from tests.verifier.verifier_support import load


def _wide(n: int, prop: bool = False) -> str:
    """``a1 , … , an`` of controllers that end by themselves (optionally with a property)."""
    insts = " ".join(f"a{i} instof T();" for i in range(1, n + 1))
    term = " , ".join(f"a{i}" for i in range(1, n + 1))
    props = " properties { p: after start(a1) eventually done(a2); }" if prop else ""
    return (
        "controller T() { terminates; }\n"
        f"process main() {{ instantiated_processes {{ {insts} }}\n"
        f" internal_event_actions {{ {term} }}{props} }}\n"
    )


def test_the_flat_engine_at_the_state_limit_says_where_how_many_states_and_memory() -> None:
    rep = run_checks(load(_wide(8)), engine=Engine.FLAT, max_states=50)
    why = rep.stopped["main"]
    assert why.startswith("the flat engine stopped exploring `main` at --max-states 50: ")
    lts = rep.ltss["main"]
    assert f"{lts.n_states:,} states, {len(lts.transitions):,} transitions" in why and "MiB resident" in why
    assert rep.conclusion is Conclusion.INCONCLUSIVE and all(r.partial for r in rep.all_results)


def test_the_compositional_engine_at_the_state_limit_falls_back_and_says_why() -> None:
    # two operands `w , v`, each a group whose `(a1 , … , a8) ; b` alone passes the limit (a
    # group with a property of its own is one operand: not followed down)
    insts = " ".join(f"a{i} instof T();" for i in range(1, 9))
    term = " , ".join(f"a{i}" for i in range(1, 9))
    text = (
        "controller T() { terminates; }\n"
        f"process W() {{ instantiated_processes {{ {insts} b instof T(); }}"
        f" internal_event_actions {{ ({term}) ; b }} properties {{ never running(a1) && running(b); }} }}\n"
        "process main() { instantiated_processes { w instof W(); v instof W(); }"
        " internal_event_actions { w , v } }\n"
    )
    rep = run_checks(load(text), engine=Engine.COMPOSITIONAL, max_states=100)
    why = rep.stopped["main"]
    assert "the flat engine stopped exploring `main` at --max-states 100" in why
    assert "the compositional engine did not decide it (not decomposed: operand 1 alone exceeds" in why


def test_verdicts_the_compositional_engine_decided_stay_decided_when_the_flat_one_stops() -> None:
    # the property is left to the flat engine, which cannot hold the product
    rep = run_checks(load(_wide(10, prop=True)), engine=Engine.COMPOSITIONAL, max_states=200)
    decided = rep.engines["main"].decided_by
    assert decided["deadlock"] == "compositional" and decided["property"] == "flat"
    for r in rep.all_results:
        assert r.partial == (r.check is CheckName.PROPERTY), r
    assert "the flat engine stopped exploring `main`" in rep.stopped["main"]
    assert rep.conclusion is Conclusion.INCONCLUSIVE


def _check_json(spec: Path, *argv: str) -> tuple[int, dict[str, Any]]:
    """``dca check SPEC ARGV --json`` in a fresh interpreter: its resident memory starts from
    the same baseline whatever this test process has allocated and freed before."""
    dca = Path(sys.executable).with_name("dca")
    done = subprocess.run(
        [str(dca), "check", str(spec), *argv, "--json"], capture_output=True, text=True, timeout=120
    )
    return done.returncode, json.loads(done.stdout)


@pytest.mark.timeout(150)
def test_both_engines_at_the_memory_limit_say_so_and_decide_nothing(tmp_path: Path) -> None:
    # 5,000 branches: a model whose process passes 45 MiB before either engine starts (1,000
    # branches' 499,500 conflicting pairs, counted rather than listed, now fit)
    spec = _spec(tmp_path, tidy_up_spec(5000))
    code, obj = _check_json(spec, "--engine", "compositional", "--max-memory", "45")
    assert code == 6 and obj["complete"] is False
    why = obj["limits"]["main"]
    assert why.startswith("the flat engine gave up exploring `main` after ")
    assert "memory limit of 45 MiB reached" in why and "MiB resident" in why
    assert "the compositional engine gave up on `main`" in why
    assert all(c["partial"] and c["message"].startswith("not decided: memory limit") for c in obj["checks"])


@pytest.mark.timeout(150)
def test_the_memory_limit_message_counts_the_states_explored(tmp_path: Path) -> None:
    spec = _spec(tmp_path, tidy_up_spec(1000))
    code, obj = _check_json(spec, "--engine", "flat", "--max-memory", "120")
    assert code == 6
    why = obj["limits"]["main"]
    held = why.split(" and ", 1)[1].split(" state", 1)[0]
    assert int(held.replace(",", "")) > 1_000, why


def _spec(tmp_path: Path, text: str) -> Path:
    spec = tmp_path / "spec.dca"
    spec.write_text(text, encoding="utf-8")
    return spec


def test_exports_of_a_partial_flat_lts_write_nothing_and_exit_6(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _spec(tmp_path, _wide(8))
    aut, dot = tmp_path / "x.aut", tmp_path / "x.dot"
    argv = [str(spec), "--engine", "flat", "--max-states", "50", "--aut", str(aut), "--dot", str(dot)]
    assert check_main(argv) == 6
    err = capsys.readouterr().err
    assert "error: --aut, --dot: the flat LTS of `main` is too large to export, nothing written" in err
    assert "stopped at --max-states 50" in err and "raise --max-states" in err
    assert not aut.exists() and not dot.exists() and list(tmp_path.iterdir()) == [spec]


def test_exports_of_a_root_decided_compositionally(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _spec(tmp_path, _wide(8))
    comp, flat = tmp_path / "comp.aut", tmp_path / "flat.aut"
    # the product fits: the flat LTS is explored for the export, the same file as the flat engine's
    assert check_main([str(spec), "--engine", "compositional", "--aut", str(comp)]) == 0
    assert check_main([str(spec), "--engine", "flat", "--aut", str(flat)]) == 0
    assert comp.read_text() == flat.read_text() != ""
    capsys.readouterr()
    # the product passes the limit: nothing written, the estimate named
    big = tmp_path / "big.aut"
    assert check_main([str(spec), "--engine", "compositional", "--max-states", "100", "--aut", str(big)]) == 6
    err = capsys.readouterr().err
    assert "the compositional engine decided `main` without its flat LTS, estimated at" in err
    assert "above --max-states 100" in err and not big.exists()


def test_a_failed_check_keeps_exit_1_when_an_export_is_too_large(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _spec(tmp_path, tidy_up_spec(12))
    aut = tmp_path / "t.aut"
    assert check_main([str(spec), "--aut", str(aut), "--promela", str(tmp_path / "t.pml")]) == 1
    out, err = capsys.readouterr()
    assert "resource-conflict" in out and "--aut: the flat LTS of `main` is too large" in err
    assert not aut.exists() and (tmp_path / "t.pml").read_text().strip()  # Promela is not the LTS
