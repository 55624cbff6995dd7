"""``dca run``: live trace, JSON lines, exit codes, controller lookup, and ``--monitor``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcacli.main import dca_main, gen_main
from dcagen.runtime import read_jsonl

ROOT = Path(__file__).resolve().parents[2]
TIDY = ROOT / "examples" / "tidy_up.dca"
CTRLS = ROOT / "tests" / "runtime" / "tidy_controllers.py"
#: tidy_up.dca's three resource conflicts (two place actions on the one arm), accepted by name.
TIDY_ACCEPT = [
    "--accept",
    "resource-conflict:arm: main.placeA, main.placeB",
    "--accept",
    "resource-conflict:arm: main.placeA, main.placeC",
    "--accept",
    "resource-conflict:arm: main.placeB, main.placeC",
]


def run_main(argv: list[str]) -> int:
    return dca_main(["run", *argv])


def tidy(*argv: str) -> int:
    """``dca run tidy_up.dca ARGV`` with its findings accepted."""
    return run_main([str(TIDY), *argv, *TIDY_ACCEPT])


def test_run_prints_the_trace_writes_jsonl_and_exits_with_the_root_status(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "trace.jsonl"
    code = tidy("--controllers", str(CTRLS), "--trace", str(trace), "--monitor")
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
    code = tidy("--controllers", str(bad), "--monitor", "--quiet")
    err = capsys.readouterr().err
    assert code == 4
    assert "fail(main.placeA)" in err and "not allowed by the verified LTS" in err
    assert "done(main.placeA)" in err  # what the LTS allowed there
    # without the monitor the same run just follows the algebra: `:` passes the failure on
    assert tidy("--controllers", str(bad), "--quiet") == 1


def test_bad_inputs_exit_2_with_a_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert tidy("--controllers", "no_such_module_xyz") == 2
    assert "module not found" in capsys.readouterr().err
    empty = tmp_path / "empty_ctrls.py"
    empty.write_text("X = 1\n")
    assert tidy("--controllers", str(empty)) == 2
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
    argv = ["run", str(spec), "--controllers", str(mod), "--until", "10", "--monitor"]
    assert dca_main([*argv, "--accept", "non-termination:main"]) == 5
    out, err = capsys.readouterr()
    assert "did not end (timeout" in err
    assert out.strip().splitlines()[-1].endswith("stop(main)")


def test_run_refuses_a_spec_whose_checks_fail_exactly_as_gen_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gen = gen_main([str(TIDY), "-o", str(tmp_path / "pkg")])
    gen_err = capsys.readouterr().err
    run = run_main([str(TIDY), "--controllers", str(CTRLS)])
    out, run_err = capsys.readouterr()
    assert gen == run == 1
    assert run_err == gen_err and out == ""  # nothing ran: no trace
    assert "3 failing checks: nothing generated or run" in run_err
    assert "--accept 'resource-conflict:arm: main.placeA, main.placeB'" in run_err
    assert not (tmp_path / "pkg").exists()
    # the same --accept lets both through; a partial accept still refuses
    assert run_main([str(TIDY), "--controllers", str(CTRLS), "--quiet", *TIDY_ACCEPT[:2]]) == 1
    assert tidy("--controllers", str(CTRLS), "--quiet") in (0, 1)
    assert "main: " in capsys.readouterr().err.splitlines()[-1]


def test_run_refuses_an_exploration_stopped_by_the_state_limit(capsys: pytest.CaptureFixture[str]) -> None:
    code = tidy("--controllers", str(CTRLS), "--max-states", "5")
    err = capsys.readouterr().err
    assert code == 6
    assert "inconclusive: the state limit stopped the exploration" in err
    assert "nothing generated or run" in err


BAD_INIT_SIGNATURE = """\
from dcagen.runtime import Controller


class Spin(Controller):
    def __init__(self, gain):
        super().__init__()
        self.gain = gain
"""

BAD_INIT_HOOK = """\
from dcagen.runtime import Controller


class Spin(Controller):
    def init(self):
        self.camera = open_camera()


def open_camera():
    raise OSError("no camera on /dev/video0")
"""

ENDS = "controller Spin(h) { terminates; }\n" + (
    'process main() { instantiated_processes { s instof Spin("h"); } internal_event_actions { s } }\n'
)


@pytest.mark.parametrize(
    ("source", "line", "message"),
    [
        (BAD_INIT_SIGNATURE, 5, "Spin.__init__() missing 1 required positional argument: 'gain'"),
        (BAD_INIT_HOOK, 10, "init() raised OSError: no camera on /dev/video0"),
    ],
    ids=["__init__ signature", "error in init()"],
)
def test_an_exception_in_a_controller_class_is_the_users_error_located_in_their_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], source: str, line: int, message: str
) -> None:
    spec = tmp_path / "ends.dca"
    spec.write_text(ENDS)
    mod = tmp_path / "my_controllers.py"
    mod.write_text(source)
    code = run_main([str(spec), "--controllers", str(mod), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{mod}:{line}" in err and message in err
    assert "internal error" not in err and "bug" not in err and "Traceback" not in err
