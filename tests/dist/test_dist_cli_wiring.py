"""`dca run --deploy` and `dca executer` reach the distributed runtime, with clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcacli.main import dca_main

HERE = Path(__file__).resolve().parent


def test_run_with_a_missing_deploy_file_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "nope.toml"
    spec = str(HERE / "chain.dca")
    code = dca_main(["run", spec, "--controllers", "tests.dist.dist_controllers", "--deploy", str(missing)])
    captured = capsys.readouterr()
    assert code == 2
    assert "nope.toml" in captured.err + captured.out
    assert "Traceback" not in captured.err + captured.out


def test_run_deploy_refuses_monitor(capsys: pytest.CaptureFixture[str]) -> None:
    code = dca_main(
        ["run", str(HERE / "chain.dca"), "--controllers", "x", "--deploy", "d.toml", "--monitor"]
    )
    assert code == 2
    assert "--monitor" in capsys.readouterr().err


def test_executer_subcommand_passes_its_own_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = dca_main(["executer", "--host", "c1", "--deploy", str(tmp_path / "missing.toml")])
    captured = capsys.readouterr()
    assert code == 2
    assert "missing.toml" in captured.err + captured.out
