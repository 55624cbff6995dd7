"""``dca config get|set|list|import|export|history``: what a person types, what they see."""

from __future__ import annotations

import io
import json
import tomllib
from pathlib import Path

import pytest

from dcacli.main import dca_main


def dca(capsys: pytest.CaptureFixture[str], *argv: str, stdin: str | None = None) -> tuple[int, str, str]:
    if stdin is not None:
        import sys

        old = sys.stdin
        sys.stdin = io.StringIO(stdin)
        try:
            code = dca_main(["config", *argv])
        finally:
            sys.stdin = old
    else:
        code = dca_main(["config", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_set_get_list_history(capsys: pytest.CaptureFixture[str]) -> None:
    assert dca(capsys, "set", "door.force_limit", "60.0", "--who", "alice")[0] == 0
    assert dca(capsys, "set", "robot1.camera.exposure", "0.01")[0] == 0
    assert dca(capsys, "set", "robot1.camera.modes", '["auto", "hdr"]')[0] == 0
    assert dca(capsys, "set", "robot1.name", "R2 unit")[0] == 0
    assert dca(capsys, "set", "door.force_limit", "62", "--who", "bob")[0] == 0
    assert dca(capsys, "get", "door.force_limit")[1] == "62.0\n"
    code, out, _ = dca(capsys, "list", "robot1")
    assert code == 0
    assert out.splitlines() == [
        "robot1.camera.exposure: float = 0.01",
        'robot1.camera.modes: list = ["auto", "hdr"]',
        'robot1.name: str = "R2 unit"',
    ]
    hist = dca(capsys, "history", "door")[1].splitlines()
    assert len(hist) == 2
    assert "alice (on " in hist[0] and "door.force_limit: float = 60.0" in hist[0]
    assert "bob" in hist[1] and "door.force_limit: float = 62.0" in hist[1]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("get", "door.force_limt"), "unknown key door.force_limt; did you mean door.force_limit?"),
        (
            ("set", "door.force_limit", "strong"),
            "wrong type for door.force_limit: it is a float, got 'strong'",
        ),
        (("set", "door..x", "1"), "is not a valid key"),
        (("set", "door.force_limit", "1", "--type", "int"), "door.force_limit is a float; to store an int"),
        (("set", "door.force_limit"), "give a VALUE"),
    ],
)
def test_bad_input_is_a_clear_error_with_exit_2(
    capsys: pytest.CaptureFixture[str], argv: tuple[str, ...], message: str
) -> None:
    dca(capsys, "set", "door.force_limit", "60.0")
    code, _, err = dca(capsys, *argv)
    assert code == 2
    assert message in err and "Traceback" not in err
    assert dca(capsys, "get", "door.force_limit")[1] == "60.0\n"  # nothing lost


def test_reading_a_missing_database_says_how_to_make_one(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, _, err = dca(capsys, "list", "--db", str(tmp_path / "none.sqlite"))
    assert code == 2 and "no configuration database there" in err
    assert not (tmp_path / "none.sqlite").exists()


def test_a_corrupted_database_is_reported_and_never_overwritten(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    db = tmp_path / "c.sqlite"
    db.write_bytes(b"SQLite format 3\x00" + b"\x00\xff" * 600)
    before = db.read_bytes()
    for argv in (("list",), ("set", "a.b", "1"), ("import", str(tmp_path / "x.toml"))):
        (tmp_path / "x.toml").write_text("a = 1\n")
        code, _, err = dca(capsys, *argv, "--db", str(db))
        assert code == 2, argv
        assert "nothing was changed" in err and "Traceback" not in err
    assert db.read_bytes() == before


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_export_then_import_gives_the_same_repository(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, fmt: str
) -> None:
    dca(capsys, "key-init")
    values = {
        "door.force_limit": ("60.5", None),
        "door.retries": ("3", None),
        "door.enabled": ("true", None),
        "robot1.camera.modes": ('["auto", 2]', None),
        "robot1.limits": ('{"a": 1, "b": [1.5]}', None),
        "robot1.name": ("R2", None),
        "db.password": (None, "hunter2"),
    }
    for key, (text, secret) in values.items():
        if secret is None:
            assert dca(capsys, "set", key, str(text))[0] == 0
        else:
            assert dca(capsys, "set", key, "--type", "secret", stdin=secret + "\n")[0] == 0
    out = tmp_path / f"all.{fmt}"
    assert dca(capsys, "export", str(out))[0] == 0
    text = out.read_text()
    assert "hunter2" not in text
    tree = tomllib.loads(text) if fmt == "toml" else json.loads(text)
    assert tree["door"]["force_limit"] == 60.5 and tree["robot1"]["limits"] == {"$dict": {"a": 1, "b": [1.5]}}
    listing = dca(capsys, "list")[1]
    other = tmp_path / "other.sqlite"
    code, msg, _ = dca(capsys, "import", str(out), "--db", str(other))
    assert code == 0 and "7 key(s) set" in msg
    assert dca(capsys, "list", "--db", str(other))[1] == listing
    assert dca(capsys, "get", "db.password", "--db", str(other), "--reveal")[1] == "hunter2\n"


def test_an_import_with_one_bad_entry_changes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    dca(capsys, "set", "door.force_limit", "60.0")
    f = tmp_path / "new.toml"
    f.write_text('[door]\nspeed = 0.2\nforce_limit = "strong"\n')
    code, _, err = dca(capsys, "import", str(f))
    assert code == 2 and "wrong type for door.force_limit" in err and "nothing was imported" in err
    assert dca(capsys, "list")[1] == "door.force_limit: float = 60.0\n"
    f.write_text("[door\n")
    code, _, err = dca(capsys, "import", str(f))
    assert code == 2 and "not valid TOML" in err


def test_export_to_stdout_is_toml(capsys: pytest.CaptureFixture[str]) -> None:
    dca(capsys, "set", "door.force_limit", "60.0")
    dca(capsys, "set", "top", "1")
    assert dca(capsys, "export")[1] == "top = 1\n\n[door]\nforce_limit = 60.0\n"
