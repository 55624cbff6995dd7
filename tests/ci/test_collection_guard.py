"""The collection guard of tests/conftest.py fires: a temporary tree whose ``tests/dist`` is
hidden by pytest's default ``norecursedirs`` fails, alone and under xdist, and passes once
the folder is collected."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CONFTEST = Path(__file__).resolve().parents[1] / "conftest.py"
HIDDEN_BY_DEFAULT = '[tool.pytest.ini_options]\ntestpaths = ["tests"]\n'
COLLECTED = HIDDEN_BY_DEFAULT + 'norecursedirs = [".*", "__pycache__"]\n'


def _tree(tmp: Path, ini: str) -> Path:
    (tmp / "pyproject.toml").write_text(ini)
    tests = tmp / "tests"
    for sub in ("unit", "dist"):
        (tests / sub).mkdir(parents=True)
        (tests / sub / f"test_{sub}.py").write_text(f"def test_{sub}() -> None:\n    assert True\n")
    (tests / "support").mkdir()
    (tests / "support" / "helpers.py").write_text("X = 1\n")  # no test files: not required
    shutil.copy(CONFTEST, tests / "conftest.py")
    return tmp


def _pytest(root: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "PYTHONPATH"))}
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
        cwd=root, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip


@pytest.mark.parametrize("xdist", [[], ["-n", "2"]], ids=["single", "xdist"])
def test_a_hidden_test_folder_fails_the_run(tmp_path: Path, xdist: list[str]) -> None:
    r = _pytest(_tree(tmp_path, HIDDEN_BY_DEFAULT), *xdist)
    out = r.stdout + r.stderr
    assert r.returncode == 1, out
    assert "were not collected: tests/dist " in out, out
    assert "1 failed, 1 passed" in out, out


def test_an_ignored_folder_fails_the_run_too(tmp_path: Path) -> None:
    r = _pytest(_tree(tmp_path, COLLECTED), "--ignore=tests/unit")
    assert r.returncode == 1 and "were not collected: tests/unit " in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize("xdist", [[], ["-n", "2"]], ids=["single", "xdist"])
def test_every_folder_collected_passes(tmp_path: Path, xdist: list[str]) -> None:
    r = _pytest(_tree(tmp_path, COLLECTED), *xdist)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 passed" in r.stdout and "collection-guard" not in r.stdout, r.stdout


def test_a_run_of_one_folder_asks_nothing_of_the_others(tmp_path: Path) -> None:
    r = _pytest(_tree(tmp_path, HIDDEN_BY_DEFAULT), "tests/unit")
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout + r.stderr
