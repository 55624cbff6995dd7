"""``dca run``: live trace, JSON lines, exit codes, controller lookup, and ``--monitor``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcagen.cli import run_main
from dcagen.runtime import read_jsonl
from dcaverify.cli import dca_main

ROOT = Path(__file__).resolve().parents[2]
TIDY = ROOT / "examples" / "tidy_up.dca"
CTRLS = ROOT / "tests" / "runtime" / "tidy_controllers.py"


def test_run_prints_the_trace_writes_jsonl_and_exits_with_the_root_status(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "trace.jsonl"
    code = run_main([str(TIDY), "--controllers", str(CTRLS), "--trace", str(trace), "--monitor"])
    out, err = capsys.readouterr()
    assert "start(main.timeout)" in out and "start(main)" in out.splitlines()[0]
    events = read_jsonl(trace.open())
    assert events[0].label == "start(main)" and events[-1].instance == "main"
    assert [e.seq for e in events] == list(range(len(events)))
    assert all(json.loads(line)["label"] for line in trace.read_text().splitlines())
    assert code == (0 if events[-1].kind.value == "done" else 1)
    assert ("main: done" in err) == (code == 0)


def test_monitor_stops_the_run_at_the_first_event_the_lts_does_not_allow(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad_controllers.py"
    bad.write_text(
        "from dcagen.runtime import Controller\n"
        f"import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('tidy_ok', {str(CTRLS)!r})\n"
        "tidy = importlib.util.module_from_spec(spec); spec.loader.exec_module(tidy)\n"
        "tidy.SCRIPT.update({'A': (1.0, True), 'B': (50.0, True), 'C': (60.0, True)})\n"
        "class PlaceObject(Controller):\n"
        "    def run(self) -> None:\n"
        "        self.fail('dropped it')  # the spec does not say PlaceObject may fail\n"
        "CONTROLLERS = {'Timeout': tidy.Timeout, 'FindObject': tidy.FindObject, 'PlaceObject': PlaceObject}\n"
    )
    code = run_main([str(TIDY), "--controllers", str(bad), "--monitor", "--quiet"])
    err = capsys.readouterr().err
    assert code == 4
    assert "fail(main.placeA)" in err and "not allowed by the verified LTS" in err
    assert "done(main.placeA)" in err  # what the LTS allowed there
    # without the monitor the same run just follows the algebra: `:` passes the failure on
    assert run_main([str(TIDY), "--controllers", str(bad), "--quiet"]) == 1


def test_bad_inputs_exit_2_with_a_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_main([str(TIDY), "--controllers", "no_such_module_xyz"]) == 2
    assert "module not found" in capsys.readouterr().err
    empty = tmp_path / "empty_ctrls.py"
    empty.write_text("X = 1\n")
    assert run_main([str(TIDY), "--controllers", str(empty)]) == 2
    err = capsys.readouterr().err
    assert "FindObject" in err and "CONTROLLERS" in err
    assert (
        run_main([str(ROOT / "examples" / "door_opening_as_printed.dca"), "--controllers", str(CTRLS)]) == 2
    )


def test_a_run_that_never_ends_stops_at_the_time_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "forever.dca"
    spec.write_text(
        "controller Spin(h) { runs forever; }\n"
        'process main() { instantiated_processes { s instof Spin("h"); } internal_event_actions { s } }\n'
    )
    mod = tmp_path / "spin_ctrls.py"
    mod.write_text("from dcagen.runtime import Controller\nclass Spin(Controller):\n    period = 1.0\n")
    assert dca_main(["run", str(spec), "--controllers", str(mod), "--until", "10", "--monitor"]) == 3
    out, err = capsys.readouterr()
    assert "did not end (timeout" in err
    assert out.strip().splitlines()[-1].endswith("stop(main)")
