"""Places in machine-readable output: each JSON witness step carries its file, line and
column (the place the text report prints), and a file that cannot be read is reported
without a made-up ``1:1``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from dcacli.main import dca_main
from dcaverify.verdict import WitnessStep
from dcaverify.witness import steps_json
from semantics.diagnostics import render
from semantics.frontend import load_file
from semantics.span import Span

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
_PLACE = re.compile(r"^\s+(?:↻ )?\d+\. (\S+)\s+(\S+):(\d+):(\d+)\s")


def _check(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    dca_main(["check", *argv])
    return capsys.readouterr().out


def test_json_witness_steps_carry_the_places_the_text_report_prints(
    capsys: pytest.CaptureFixture[str],
) -> None:
    spec = str(EXAMPLES / "door_opening.dca")
    text = _check(capsys, spec)
    shown = [m.groups() for line in text.splitlines() if (m := _PLACE.match(line))]
    assert shown, text
    data = json.loads(_check(capsys, "--json", spec))
    steps = [s for c in data["checks"] for s in c["steps"]]
    assert [c["trace"] for c in data["checks"]] == [[s["label"] for s in c["steps"]] for c in data["checks"]]
    placed = [(s["label"], s["file"], str(s["line"]), str(s["column"]))
              for s in steps if s["line"] is not None]
    assert placed[: len(shown)] == [tuple(x) for x in shown]
    for s in steps:
        assert set(s) == {"label", "file", "line", "column", "end_line", "end_column"}


def test_a_step_without_a_place_has_null_positions() -> None:
    here = Span("a.dca", 3, 5, 3, 9)
    assert steps_json([WitnessStep("start(x)", 0, 1, here), WitnessStep("start(main)", 1)]) == [
        {"label": "start(x)", "file": "a.dca", "line": 3, "column": 5, "end_line": 3, "end_column": 9},
        {"label": "start(main)", "file": None, "line": None, "column": None, "end_line": None,
         "end_column": None},
    ]


def test_a_missing_file_has_no_made_up_location(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = str(tmp_path / "missing.dca")
    result = load_file(missing)
    (d,) = result.diagnostics
    assert d.code == "E0001" and not d.span.located
    assert render(d).splitlines()[0] == f"{missing}: error[E0001]: no such file `{missing}`"
    obj = d.to_json()
    assert obj["file"] == missing and obj["line"] is None and obj["column"] is None
    data = json.loads(_check(capsys, "--json", missing))
    assert data["diagnostics"][0]["line"] is None
    assert dca_main(["fmt", missing]) == 2
    err = capsys.readouterr().err
    assert f"{missing}: error[E0001]" in err and ":1:1" not in err


def test_a_directory_is_reported_without_a_location(tmp_path: Path) -> None:
    (d,) = load_file(str(tmp_path)).diagnostics
    assert d.code == "E0001" and str(d.span) == str(tmp_path)
