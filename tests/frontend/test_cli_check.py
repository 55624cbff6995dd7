"""``dca-check`` / ``dca check``: compiler-like output, exit codes, ``--json``, robustness."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from dcacli import check, main, spec
from dcacli.guard import Outcome
from dcacli.registry import Subcommand
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.verify import VerifyReport

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

CLEAN = (
    "controller C(h) { terminates; }\n"
    'process main() { instantiated_processes { c instof C("h"); } internal_event_actions { c } }\n'
)
WARN = 'process main() { instantiated_processes { c instof Thing("h"); } internal_event_actions { c } }\n'
BROKEN = (
    "controller GripperControl(h, mode) { terminates; }\n"
    "process main() {\n"
    '    instantiated_processes { opengrip instof GripperControl("h", "open"); }\n'
    "    internal_event_actions { OpenGripper }\n"
    "}\n"
)


def _no_checks(model: Any, args: argparse.Namespace) -> VerifyReport:
    return VerifyReport({}, {})


@pytest.fixture(autouse=True)
def _front_end_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """These tests are about the front end: the verifier's checks are left out (they have
    their own tests), except where a test plugs in its own verifier."""
    monkeypatch.setattr(check, "verify", _no_checks)


def _spec(tmp_path: Path, text: str | bytes, name: str = "spec.dca") -> str:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return str(p)


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    code = main.check_main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------- text output
def test_clean_spec_exits_0_with_summary_and_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = _run(capsys, [_spec(tmp_path, CLEAN)])
    assert code == 0
    assert "no errors, no warnings" in out
    assert "roots: main" in out and "instances: 2 (1 controller, 1 group)" in out
    assert "hosts: h, localhost" in out


def test_warnings_only_exit_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [_spec(tmp_path, WARN)])
    assert code == 0
    assert "warning[W0001]" in out and ": 1 warning\n" in out
    assert "controller types: 1 (1 undeclared)" in out


def test_errors_print_like_a_compiler_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _spec(tmp_path, BROKEN)
    code, out, _ = _run(capsys, [path, "--color", "never"])
    assert code == 2
    assert f"{path}:4:30: error[E0201]: unknown instance `OpenGripper`" in out
    assert "4 |     internal_event_actions { OpenGripper }\n" in out
    assert "  |                              ^^^^^^^^^^^\n" in out
    assert "= hint: did you mean `opengrip` (instance of GripperControl)?" in out
    assert out.rstrip().endswith(": 1 error")
    assert "roots:" not in out
    assert "\x1b[" not in out


def test_colour_only_when_asked_or_on_a_terminal(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _spec(tmp_path, BROKEN)
    _, out, _ = _run(capsys, [path])  # captured output is not a TTY
    assert "\x1b[" not in out
    _, out, _ = _run(capsys, [path, "--color", "always"])
    assert "\x1b[1;31m" in out


def test_the_paper_examples(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [str(EXAMPLES / "door_opening.dca")])
    assert code == 0 and "instances: 25 (19 controllers, 6 groups)" in out
    assert "hosts: c1.nada.kth.se, c2.nada.kth.se, c3.nada.kth.se, localhost" in out
    code, out, _ = _run(capsys, [str(EXAMPLES / "door_opening_as_printed.dca")])
    assert code == 2 and "19 errors, 17 warnings" in out


# ---------------------------------------------------------------- JSON
def test_json_is_exactly_one_object(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _spec(tmp_path, BROKEN)
    code, out, _ = _run(capsys, ["--json", path])
    assert code == 2
    obj = json.loads(out)  # the whole output is one JSON document
    assert obj["version"] == 1 and obj["spec"] == path and obj["ok"] is False and obj["checks"] == []
    (d,) = obj["diagnostics"]
    assert set(d) == {
        "severity", "code", "message", "file", "line", "column", "end_line", "end_column", "hint",
    }  # fmt: skip
    assert (d["severity"], d["code"], d["line"], d["column"], d["end_column"]) == (
        "error",
        "E0201",
        4,
        30,
        41,
    )
    code, out, _ = _run(capsys, ["--json", _spec(tmp_path, CLEAN, "ok.dca")])
    assert code == 0 and json.loads(out)["ok"] is True


@pytest.mark.parametrize("content", ["", b"\xff\xfe\x00binary", "process main( {"])
def test_json_for_unreadable_or_broken_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str | bytes
) -> None:
    code, out, err = _run(capsys, ["--json", _spec(tmp_path, content)])
    assert code == 2 and err == ""
    obj = json.loads(out)
    assert obj["ok"] is False and obj["diagnostics"]


# ---------------------------------------------------------------- the verifier's report
def test_the_verifiers_report_decides_the_exit_code(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[Any] = []

    def verify(model: Any, args: argparse.Namespace) -> VerifyReport:
        seen.append((model.roots, args.spec))
        stuck = CheckResult(CheckName.DEADLOCK, Status.FAIL, "main", "stuck")
        return VerifyReport({"main": (stuck,)}, {"main": {"states": 3, "transitions": 2}})

    monkeypatch.setattr(check, "verify", verify)
    path = _spec(tmp_path, CLEAN)
    code, out, _ = _run(capsys, ["--json", path])
    assert code == 1
    obj = json.loads(out)
    assert obj["checks"][0]["check"] == "deadlock" and obj["ok"] is False and obj["complete"] is True
    assert obj["lts"] == {"states": 3, "transitions": 2}
    assert seen == [(("main",), path)]
    code, out, _ = _run(capsys, [path])
    assert code == 1 and "✗ deadlock" in out and "main: stuck" in out and "1 failed, 0 passed" in out


def test_checks_do_not_run_on_a_spec_with_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def boom(model: Any, args: Any) -> VerifyReport:
        raise AssertionError("must not run")

    monkeypatch.setattr(check, "verify", boom)
    code, _, _ = _run(capsys, [_spec(tmp_path, BROKEN)])
    assert code == 2


# ---------------------------------------------------------------- never a traceback
def test_internal_error_exits_3_with_a_bug_report_hint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def explode(path: str) -> None:
        raise RuntimeError("kaboom")

    monkeypatch.setattr(spec, "load_file", explode)
    monkeypatch.delenv("DCA_DEBUG", raising=False)
    code, out, err = _run(capsys, [_spec(tmp_path, CLEAN)])
    assert code == 3
    assert "internal error: RuntimeError: kaboom" in err and "please report it" in err
    assert "Traceback" not in err + out
    assert main.dca_main(["check", _spec(tmp_path, CLEAN)]) == 3


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main.check_main([])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main.dca_main(["no-such-command"])
    assert e.value.code == 2
    capsys.readouterr()


def _fifo(path: Path) -> str:
    os.mkfifo(path)  # reading it would block for ever
    return str(path)


def _hostile_inputs(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "a_directory.dca").mkdir()
    return {
        "empty": _spec(tmp_path, "", "empty.dca"),
        "binary": _spec(tmp_path, bytes(range(256)) * 40, "binary.dca"),
        "latin1": _spec(tmp_path, "process main() { } // caf\xe9\n".encode("latin-1"), "latin1.dca"),
        "10MB": _spec(tmp_path, "/*" + "x" * (10 * 1024 * 1024) + "*/\nprocess main() { }\n", "big.dca"),
        "10MB of lines": _spec(tmp_path, "process main() { }\n" + "garbage (\n" * (1024 * 1024), "big2.dca"),
        "10000 parens": _spec(
            tmp_path,
            'controller C(h) { terminates; }\nprocess main() { instantiated_processes { c instof C("h"); } '
            "internal_event_actions { " + "(" * 10_000 + "c" + ")" * 10_000 + " } }\n",
            "parens.dca",
        ),
        "too many parens": _spec(
            tmp_path, "process main() { internal_event_actions { " + "(" * 20_000 + "c", "p2.dca"
        ),
        "missing": str(tmp_path / "does_not_exist.dca"),
        "a device": "/dev/zero",
        "imports a device": _spec(tmp_path, 'import "/dev/zero";\nprocess main() { }\n', "imp.dca"),
        "a FIFO": _fifo(tmp_path / "fifo.dca"),
        "directory": str(tmp_path / "a_directory.dca"),
    }


#: Hostile inputs that are nevertheless valid specs.
VALID = {"10MB", "10000 parens"}


def test_hostile_inputs_give_diagnostics_not_tracebacks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for what, path in _hostile_inputs(tmp_path).items():
        start = time.perf_counter()
        for argv in ([path], ["--json", path]):
            code, out, err = _run(capsys, argv)
            assert code in (0, 2), (what, code, err)
            assert "Traceback" not in out + err and "internal error" not in err, what
        assert time.perf_counter() - start < 60, what
        assert code == (0 if what in VALID else 2), what


# ---------------------------------------------------------------- the entry points
def test_python_dash_m_and_console_script(tmp_path: Path) -> None:
    path = _spec(tmp_path, BROKEN)
    proc = subprocess.run(
        [sys.executable, "-m", "dcacli", "check", "--json", path],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert json.loads(proc.stdout)["diagnostics"][0]["code"] == "E0201"
    script = Path(sys.executable).with_name("dca-check")
    if script.exists():  # installed with `pip install -e .` (the Makefile does)
        proc = subprocess.run([str(script), path], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and "error[E0201]" in proc.stdout


def test_subcommands_are_a_registry(capsys: pytest.CaptureFixture[str]) -> None:
    calls: list[str] = []

    def configure(p: argparse.ArgumentParser) -> None:
        p.add_argument("name")

    def run(args: argparse.Namespace, outcome: Outcome) -> int:
        calls.append(args.name)
        return 5

    commands = {**main.SUBCOMMANDS, "hello": Subcommand("hello", "say hello", configure, run)}
    assert main.dca_main(["hello", "world"], commands) == 5
    assert calls == ["world"]
    assert list(main.SUBCOMMANDS)[:2] == ["check", "fmt"]
    with pytest.raises(SystemExit):
        main.dca_main(["--help"], commands)
    out = capsys.readouterr().out
    assert "hello" in out and "check" in out and "fmt" in out
    assert "hello" not in main.SUBCOMMANDS  # the registry itself is not changed


def test_files_over_the_size_limit_are_not_read(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from semantics import elab_imports

    monkeypatch.setattr(elab_imports, "MAX_FILE_BYTES", 50)
    code, out, _ = _run(capsys, [_spec(tmp_path, CLEAN)])
    assert code == 2 and "error[E0001]" in out and "a spec file may have" in out
