"""What every command shares: exit codes, the guard, shared options, ``--version``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dcacli import gate
from dcacli.exitcodes import ExitCode, epilog
from dcacli.guard import Outcome, guarded
from dcacli.main import SUBCOMMANDS, check_main, dca_main, gen_main
from dcacli.options import version
from dcagen.runtime import RunResult, RunStatus

ROOT = Path(__file__).resolve().parents[2]
TIDY = ROOT / "examples" / "tidy_up.dca"  # its checks fail: resource conflicts on the arm


def test_exit_codes_are_one_enum_with_distinct_values() -> None:
    assert [int(c) for c in ExitCode] == [0, 1, 2, 3, 4, 5, 6, 130]
    text = epilog()
    for code in ExitCode:
        assert f"  {int(code):>3}  " in text
    assert ExitCode.NOT_ENDED != ExitCode.INTERNAL  # `dca run`'s own code for "did not end"


def test_the_runtimes_exit_codes_are_the_commands() -> None:
    # The runtime cannot import dcacli: its RunResult.exit_code must give the same numbers.
    expected = {
        RunStatus.DONE: ExitCode.OK,
        RunStatus.FAILED: ExitCode.CHECK_FAILED,
        RunStatus.INIT_FAILED: ExitCode.SPEC_ERRORS,
        RunStatus.TIMEOUT: ExitCode.NOT_ENDED,
        RunStatus.STALLED: ExitCode.NOT_ENDED,
        RunStatus.HALTED: ExitCode.NOT_ENDED,
    }
    assert set(expected) == set(RunStatus)
    for status, code in expected.items():
        assert RunResult(status).exit_code == code, status


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_every_commands_help_lists_its_exit_codes(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        dca_main([name, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "exit codes:" in out
    for code in SUBCOMMANDS[name].codes:
        assert f"  {int(code):>3}  " in out
    assert "  130  interrupted (Ctrl-C)" in out


@pytest.mark.parametrize("entry", [dca_main, check_main, gen_main], ids=["dca", "dca-check", "dca-gen"])
def test_version_and_help(entry: object, capsys: pytest.CaptureFixture[str]) -> None:
    assert callable(entry)
    with pytest.raises(SystemExit) as info:
        entry(["--version"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.split()[-1] == version() and version()[0].isdigit()
    with pytest.raises(SystemExit):
        entry(["--help"])
    assert "exit codes:" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["check", "x.dca", "--max-states", "0"],
        ["gen", "x.dca", "-o", "out", "--max-states", "0"],
        ["run", "x.dca", "--controllers", "m", "--max-states", "0"],
        ["equiv", "a", "b", "--max-states", "0"],
        ["minimise", "a", "--max-states", "-3"],
        ["gen", "x.dca", "-o", "out", "--max-states", "many"],
    ],
)
def test_max_states_is_validated_alike_everywhere(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        dca_main(argv)
    assert info.value.code == ExitCode.SPEC_ERRORS
    err = capsys.readouterr().err
    assert "--max-states" in err and ("at least 1" in err or "not a number of states" in err)
    assert "internal error" not in err


def test_dca_gen_rejects_a_zero_state_limit_as_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        gen_main([str(TIDY), "-o", "out", "--max-states", "0"])
    assert info.value.code == 2
    assert "the state limit must be at least 1, not 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["check", str(TIDY)],
        ["gen", str(TIDY), "-o", "never_written"],
        ["run", str(TIDY), "--controllers", "m"],
    ],
    ids=["check", "gen", "run"],
)
def test_ctrl_c_exits_130_everywhere(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(gate, "run_checks", interrupted)
    monkeypatch.setattr("dcacli.check.run_checks", interrupted)
    assert dca_main(argv) == ExitCode.INTERRUPTED
    assert "interrupted" in capsys.readouterr().err


def test_the_guard_keeps_the_settled_code_when_the_reader_goes_away(
    capsys: pytest.CaptureFixture[str],
) -> None:
    def body(outcome: Outcome) -> int:
        outcome.settle(ExitCode.CHECK_FAILED)
        raise BrokenPipeError

    assert guarded(body) == ExitCode.CHECK_FAILED
    assert guarded(lambda outcome: 1 // 0) == ExitCode.INTERNAL
    err = capsys.readouterr().err
    assert "internal error: ZeroDivisionError" in err and "this is a bug in the DCA toolkit" in err
    assert "DCA_DEBUG=1" in err


def test_a_closed_pipe_does_not_change_the_exit_code() -> None:
    """``dca-check failing.dca | head -0``: the reader is gone before anything is written."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "dcacli", "check", str(TIDY)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == ExitCode.CHECK_FAILED, err
    assert "Traceback" not in err and "Exception ignored" not in err


def test_gen_and_check_agree_on_what_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert check_main([str(TIDY)]) == ExitCode.CHECK_FAILED
    assert gen_main([str(TIDY), "-o", str(tmp_path / "pkg")]) == ExitCode.CHECK_FAILED
    capsys.readouterr()
