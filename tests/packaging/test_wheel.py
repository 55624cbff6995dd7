"""The built wheel installs the toolkit and nothing else, and works outside the checkout.

Builds the wheel from a copy of the checkout's files (what git tracks or would track, so
the build writes nothing into the checkout), installs it into a fresh virtual environment
with its dependencies from the package index, and then:

* its top level (``top_level.txt`` and the roots of ``RECORD``) is exactly the toolkit's
  own import roots: no ``examples``, ``models``, ``benchmarks`` or ``tests``;
* the license is an SPDX expression, and the build gives no setuptools deprecation warning;
* the installed ``dca-check`` checks a spec that imports another and has a ``formula``
  property (both grammars are read from the installed package data), run from a temporary
  directory with no ``PYTHONPATH``, and prints the verdicts with the right exit code.

Slow (a build and an install, about a minute): it needs the package index for the
build backend and the dependencies.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: The import roots the wheel may install (``dcacli``: the command layer).
TOOLKIT_ROOTS = ("semantics", "dcaverify", "dcagen", "dcacli")

LIB = """\
// A library of declarations, imported by the spec below.
controller Sensor(host) {
    outputs Out;
    runs forever;
}
controller Detector(host) {
    inputs In;
    terminates;
    needs In;
}
"""

SPEC = """\
import "lib/parts.dca";

process main() {
    instantiated_processes {
        sensor instof Sensor("pc");
        detect instof Detector("pc");
    }
    internal_connections(sensor, data) {
        sensor, Out -> detect, In;
    }
    internal_event_actions { sensor[data] # detect }
    properties {
        ends: formula "<true* . done(main)> true";
    }
}
"""


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=540, check=False)


def _checkout_copy(dst: Path) -> None:
    """The files git tracks or would track (new, unignored files included)."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout.decode()
    for rel in filter(None, listed.split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_wheel_installs_only_the_toolkit_and_runs_outside_the_checkout(tmp_path: Path) -> None:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.fail("the packaging test builds from the git checkout: git and .git are needed")
    src, wheels, env_dir, work = (tmp_path / n for n in ("src", "wheels", "venv", "work"))
    _checkout_copy(src)
    clean_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PIP_NO_INDEX")}

    build = _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-v", "-w", str(wheels), str(src)],
        tmp_path,
        clean_env,
    )
    assert build.returncode == 0, build.stdout[-4000:] + build.stderr[-4000:]
    assert "SetuptoolsDeprecationWarning" not in build.stdout + build.stderr
    (wheel,) = wheels.glob("dca_toolkit-*.whl")

    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        (dist_info,) = {n.split("/")[0] for n in names if n.split("/")[0].endswith(".dist-info")}
        top_level = set(zf.read(f"{dist_info}/top_level.txt").decode().split())
        record = zf.read(f"{dist_info}/RECORD").decode().splitlines()
        metadata = zf.read(f"{dist_info}/METADATA").decode()
    expected = {r for r in TOOLKIT_ROOTS if (ROOT / r / "__init__.py").is_file()}
    assert {"semantics", "dcaverify", "dcagen"} <= expected
    assert top_level == expected
    record_roots = {line.split(",")[0].split("/")[0] for line in record if line}
    assert record_roots == expected | {dist_info}
    assert "semantics/grammar.lark" in names
    assert any(n.endswith("/formula.lark") for n in names)
    assert "License-Expression: Apache-2.0" in metadata.splitlines()

    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    bin_dir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    install = _run([str(bin_dir / "python"), "-m", "pip", "install", "-q", str(wheel)], tmp_path, clean_env)
    assert install.returncode == 0, install.stdout[-4000:] + install.stderr[-4000:]

    (work / "lib").mkdir(parents=True)
    (work / "lib" / "parts.dca").write_text(LIB, encoding="utf-8")
    (work / "spec.dca").write_text(SPEC, encoding="utf-8")
    check = _run([str(bin_dir / "dca-check"), "spec.dca"], work, clean_env)
    assert check.returncode == 0, check.stdout + check.stderr
    lines = check.stdout.splitlines()
    assert lines[-1] == "0 failed, 6 passed, 1 warning"
    assert "  ✓ property           main: ends: the formula holds" in lines
    assert lines[0] == "spec.dca: no errors, no warnings"

    # the names left in the checkout are not importable from the installed toolkit
    probe = (
        "import importlib.util as u; "
        "print([n for n in ('examples', 'models', 'benchmarks', 'tests') if u.find_spec(n)])"
    )
    found = _run([str(bin_dir / "python"), "-c", probe], work, clean_env)
    assert found.returncode == 0 and found.stdout.strip() == "[]", found.stdout + found.stderr
