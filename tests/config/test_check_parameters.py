"""``dca-check --controllers MODULE [--config-db FILE]``: the parameters nothing provides are
errors (E0401) located at the controller instances; without ``--controllers`` nothing changes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcacli.main import check_main, dca_main

HERE = Path(__file__).resolve().parent
SPEC, CONTROLLERS = str(HERE / "door.dca"), str(HERE / "config_controllers.py")


def _db(tmp_path: Path, *settings: tuple[str, ...]) -> str:
    db = str(tmp_path / "params.sqlite")
    if not (tmp_path / "config.key").exists():
        assert dca_main(["config", "key-init"]) == 0
    for argv in settings:
        assert dca_main(["config", "set", *argv, "--db", db]) == 0
    return db


def test_without_controllers_nothing_changes(capsys: pytest.CaptureFixture[str]) -> None:
    assert check_main([SPEC]) == 0
    assert "E0401" not in capsys.readouterr().out


def test_missing_parameters_are_located_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = _db(tmp_path, ("camera.exposure", "0.01"))
    capsys.readouterr()
    assert check_main([SPEC, "--controllers", CONTROLLERS, "--config-db", db]) == 2
    out = capsys.readouterr().out
    assert "E0401" in out and "main.push (Pusher) needs door.api_token" in out
    assert "camera.exposure" not in out  # provided by the database
    assert "door.dca:7:" in out  # at the `instof` of main.push
    assert "1 error" in out


def test_with_only_defaults_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # No database at all ($DCA_CONFIG_DB names a file that does not exist): only the defaults.
    assert check_main([SPEC, "--controllers", CONTROLLERS, "--json"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert obj["ok"] is False
    found = {(d["code"], d["line"], d["message"].split(":")[0]) for d in obj["diagnostics"]}
    assert ("E0401", 7, "main.push (Pusher) needs door.api_token") in found
    assert ("E0401", 8, "main.watch (Watcher) needs camera.exposure") in found


def test_ill_typed_parameter(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = _db(
        tmp_path,
        ("camera.exposure", "0.01"),
        ("door.api_token", "tok", "--type", "secret"),
        ("door.force_limit", "strong", "--type", "str"),
    )
    capsys.readouterr()
    assert check_main([SPEC, "--controllers", CONTROLLERS, "--config-db", db]) == 2
    out = capsys.readouterr().out
    assert "needs door.force_limit" in out and "door.api_token" not in out


def test_everything_provided_and_bad_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = _db(tmp_path, ("camera.exposure", "0.01"), ("door.api_token", "tok", "--type", "secret"))
    capsys.readouterr()
    assert check_main([SPEC, "--controllers", CONTROLLERS, "--config-db", db]) == 0
    assert "E0401" not in capsys.readouterr().out
    assert check_main([SPEC, "--controllers", CONTROLLERS, "--config-db", str(tmp_path / "no.db")]) == 2
    assert "no configuration database there" in capsys.readouterr().err
    assert check_main([SPEC, "--controllers", str(tmp_path / "nope.py")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_secret_the_key_cannot_decrypt(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = _db(tmp_path, ("camera.exposure", "0.01"), ("door.api_token", "tok", "--type", "secret"))
    other = tmp_path / "other.key"
    assert dca_main(["config", "key-init", "--key-file", str(other)]) == 0
    capsys.readouterr()
    argv = [SPEC, "--controllers", CONTROLLERS, "--config-db", db, "--config-key", str(other)]
    assert check_main(argv) == 2
    out = capsys.readouterr().out
    assert "needs door.api_token" in out and "tok" not in out.replace("token", "")
