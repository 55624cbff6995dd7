"""Secrets: encrypted at rest, a private key file, never shown, never in a run's output."""

from __future__ import annotations

import io
import os
import sys
from pathlib import Path

import pytest

from dcacli.main import dca_main
from dcagen.config import ConfigError, ConfigStore, Secret, SecretBox, ValueType, create_key_file

HERE = Path(__file__).resolve().parent
SECRET = "s3cr3t-T0ken-7f1c"


def test_a_secret_is_encrypted_at_rest_and_readable_with_the_key(tmp_path: Path) -> None:
    key = create_key_file(tmp_path / "k")
    assert (key.stat().st_mode & 0o777) == 0o600
    with ConfigStore.open(tmp_path / "c.sqlite", create=True, secrets=SecretBox(key)) as s:
        s.set("door.api_token", SECRET, vtype=ValueType.SECRET)
        e = s.get("door.api_token")
        assert SECRET not in e.text and e.shown() == "<secret>"
        assert s.reveal(e) == SECRET
    raw = b"".join(p.read_bytes() for p in tmp_path.iterdir() if p.name.startswith("c.sqlite"))
    assert SECRET.encode() not in raw


def test_a_key_file_others_can_read_is_refused(tmp_path: Path) -> None:
    key = create_key_file(tmp_path / "k")
    os.chmod(key, 0o640)
    with ConfigStore.open(tmp_path / "c.sqlite", create=True, secrets=SecretBox(key)) as s:
        with pytest.raises(ConfigError, match=r"readable or writable by others \(mode 640\); run `chmod 600"):
            s.set("door.api_token", SECRET, vtype=ValueType.SECRET)
        assert s.lookup("door.api_token") is None


def test_a_key_file_is_never_replaced(tmp_path: Path) -> None:
    key = create_key_file(tmp_path / "k")
    before = key.read_bytes()
    with pytest.raises(ConfigError, match=r"a key file is there already"):
        create_key_file(key)
    assert key.read_bytes() == before


def test_another_key_cannot_read_the_secret_and_says_so(tmp_path: Path) -> None:
    k1, k2 = create_key_file(tmp_path / "k1"), create_key_file(tmp_path / "k2")
    with ConfigStore.open(tmp_path / "c.sqlite", create=True, secrets=SecretBox(k1)) as s:
        s.set("door.api_token", SECRET, vtype=ValueType.SECRET)
    with ConfigStore.open(tmp_path / "c.sqlite", secrets=SecretBox(k2)) as s:
        with pytest.raises(ConfigError, match=r"cannot be decrypted with .*k2"):
            s.reveal(s.get("door.api_token"))
    with ConfigStore.open(tmp_path / "c.sqlite", secrets=SecretBox(tmp_path / "none")) as s:
        with pytest.raises(ConfigError, match=r"no key file"):
            s.reveal(s.get("door.api_token"))


def test_a_secret_value_never_shows_itself() -> None:
    s = Secret(SECRET)
    assert SECRET not in repr(s) + str(s) + f"{s}" + repr([s]) and s.reveal() == SECRET


def test_a_run_writes_the_secret_nowhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every output of ``dca config`` and ``dca run`` is searched for the secret's text: the
    controller uses it, and even hands it on carelessly in its ``done`` value."""
    monkeypatch.chdir(tmp_path)
    outputs: list[str] = []

    def dca(*argv: str, stdin: str = "") -> int:
        monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
        code = dca_main(list(argv))
        out, err = capsys.readouterr()
        outputs.extend([out, err])
        return code

    assert dca("config", "key-init") == 0
    assert dca("config", "set", "door.api_token", "--type", "secret", stdin=SECRET + "\n") == 0
    assert dca("config", "set", "camera.exposure", "0.01") == 0
    for argv in (("get", "door.api_token"), ("list",), ("history",), ("export",), ("export", "all.json")):
        assert dca("config", *argv) == 0
    trace = tmp_path / "trace.jsonl"
    spec, controllers = str(HERE / "door.dca"), str(HERE / "config_controllers.py")
    assert dca("run", spec, "--controllers", controllers, "--trace", str(trace)) == 0
    assert '"auth": "token=***"' in outputs[-2]  # the careless value, redacted
    files = [p for p in tmp_path.rglob("*") if p.is_file() and p.name != "config.key"]
    assert trace in files and tmp_path / "all.json" in files
    leaks = [p.name for p in files if SECRET.encode() in p.read_bytes()]
    leaks += [f"output {i}" for i, text in enumerate(outputs) if SECRET in text]
    assert not leaks
    # and the secret was really there to use: --reveal is the one way to see it
    assert dca("config", "get", "door.api_token", "--reveal") == 0 and outputs[-2] == SECRET + "\n"
