"""`dca-check` writes the LTS exports, reports the LTS size in JSON, and reports a bad
property formula as a located front-end error; `dca equiv`/`dca minimise` are wired."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcacli.main import check_main, dca_main
from dcaverify.formats import read_aut
from dcaverify.spin import run_spin

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

SPEC = """
controller A(h) { terminates; }
controller B(h) { terminates; may fail; }
process main() {
    instantiated_processes { a instof A("x"); b instof B("x"); }
    internal_event_actions { a ; b }
    properties { ends: formula "%s"; }
}
"""


def test_exports_are_written_and_consistent(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    aut, dot, js = tmp_path / "t.aut", tmp_path / "t.dot", tmp_path / "t.json"
    code = check_main(
        [str(EXAMPLES / "tidy_up.dca"), "--json", "--aut", str(aut), "--dot", str(dot), "--json-lts", str(js)]
    )
    report = json.loads(capsys.readouterr().out)
    assert code in (0, 1)
    lts = read_aut(aut.read_text(), str(aut))
    assert report["lts"]["states"] == lts.n_states
    assert report["lts"]["transitions"] == len(lts.transitions)
    assert dot.read_text().startswith("digraph")
    assert len(json.loads(js.read_text())["transitions"]) == len(lts.transitions)


def test_promela_export_is_accepted_by_spin(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pml = tmp_path / "t.pml"
    check_main([str(EXAMPLES / "compliant_motion.dca"), "--promela", str(pml)])
    capsys.readouterr()
    result = run_spin(pml.read_text(), workdir=tmp_path / "spin")
    assert result.errors == 0


def test_unwritable_export_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = check_main([str(EXAMPLES / "tidy_up.dca"), "--aut", str(tmp_path / "no" / "such" / "dir.aut")])
    captured = capsys.readouterr()
    assert code != 0
    assert "Traceback" not in captured.out + captured.err
    assert "dir.aut" in captured.out + captured.err


def test_bad_formula_is_a_located_front_end_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "p.dca"
    spec.write_text(SPEC % "[true*] <true*> done(main)")
    assert check_main([str(spec), "--json"]) == 2
    report = json.loads(capsys.readouterr().out)
    (diag,) = [d for d in report["diagnostics"] if d["code"] == "E0212"]
    assert (diag["line"], diag["file"]) == (7, str(spec))


def test_good_formula_is_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "p.dca"
    spec.write_text(SPEC % "[true*] <true* . done(main)> true")
    assert check_main([str(spec), "--json"]) == 1  # b may fail: main cannot always still end well
    report = json.loads(capsys.readouterr().out)
    (prop,) = [c for c in report["checks"] if c["check"] == "property"]
    assert prop["status"] == "fail"
    assert prop["trace"][-1] == "fail(main.b)"


def test_equiv_and_minimise_subcommands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert dca_main(["equiv", "a ; b", "a : b"]) == 0
    assert dca_main(["equiv", "a ; b", "a : b", "--may-fail", "a"]) == 1
    out = tmp_path / "m.aut"
    assert dca_main(["minimise", str(EXAMPLES / "tidy_up.dca"), "-o", str(out)]) == 0
    assert read_aut(out.read_text()).n_states > 0
    capsys.readouterr()
