"""Every spec in ``examples/`` keeps its verdicts, and the README shows real output.

* Each ``.dca`` file under ``examples/`` (``examples/door/`` included) is run through the
  installed ``dca-check`` from the checkout's root; its output, without the numbered
  steps of witnesses (their line numbers move whenever a spec is edited), and its exit
  code must equal ``tests/examples/expected/<path>.txt``. So every diagnostic, every
  verdict line, the witness headings and the summary line are pinned.
* Every README block marked ``<!-- check: COMMAND; exit N -->`` (the fenced block right
  after the marker) must be exactly what COMMAND prints, run from the checkout's root,
  up to trailing spaces, with exit code N.

To accept new output after an intended change, regenerate the expected files with
``DCA_UPDATE_GOLDENS=1 python -m pytest tests/examples`` and review the diff.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
EXPECTED = Path(__file__).parent / "expected"
UPDATE = os.environ.get("DCA_UPDATE_GOLDENS") == "1"

SPECS = sorted(EXAMPLES.rglob("*.dca"))
#: A numbered witness step: ``   12. start(main.x)   file.dca:3:4   text``.
WITNESS_STEP = re.compile(r"^\s+\d+\. \S")
#: ``<!-- check: COMMAND; exit N -->`` then a fenced block.
MARKER = re.compile(r"^<!-- check: (?P<cmd>.+); exit (?P<exit>\d+) -->$")


def _command(argv: list[str]) -> list[str]:
    """The console script next to this interpreter (the one this checkout installed)."""
    script = Path(sys.executable).parent / argv[0]
    found = str(script) if script.exists() else shutil.which(argv[0])
    if found is None:
        pytest.fail(f"`{argv[0]}` is not installed next to {sys.executable} nor on PATH")
    return [found, *argv[1:]]


def _run(argv: list[str]) -> tuple[str, int]:
    env = {**os.environ, "NO_COLOR": "1", "COLUMNS": "100"}
    r = subprocess.run(
        _command(argv), cwd=ROOT, env=env, capture_output=True, text=True, timeout=300, check=False
    )
    return r.stdout, r.returncode


def _golden_name(spec: Path) -> str:
    return "__".join(spec.relative_to(EXAMPLES).with_suffix("").parts) + ".txt"


def _summary(out: str, code: int) -> str:
    kept = [line.rstrip() for line in out.splitlines() if not WITNESS_STEP.match(line)]
    return "\n".join([*kept, f"exit: {code}"]) + "\n"


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: str(p.relative_to(EXAMPLES)))
def test_example_verdicts_match_the_expected_file(spec: Path) -> None:
    out, code = _run(["dca-check", str(spec.relative_to(ROOT))])
    got = _summary(out, code)
    path = EXPECTED / _golden_name(spec)
    if UPDATE:
        path.write_text(got, encoding="utf-8")
    assert path.is_file(), f"no expected file {path.name}: run with DCA_UPDATE_GOLDENS=1"
    assert got == path.read_text(encoding="utf-8")


def test_every_expected_file_belongs_to_an_example() -> None:
    names = {_golden_name(s) for s in SPECS}
    stale = sorted(p.name for p in EXPECTED.glob("*.txt") if p.name not in names)
    assert not stale, f"expected files without an example: {stale}"


def readme_blocks(text: str) -> list[tuple[str, int, str]]:
    """``(command, exit code, block text)`` for every marked block of the README."""
    lines = text.splitlines()
    out: list[tuple[str, int, str]] = []
    for i, line in enumerate(lines):
        m = MARKER.match(line)
        if m is None:
            continue
        fence = lines[i + 1] if i + 1 < len(lines) else ""
        assert fence.startswith("```"), f"README line {i + 2}: a fenced block must follow the marker"
        end = next(j for j in range(i + 2, len(lines)) if lines[j].startswith("```"))
        out.append((m["cmd"], int(m["exit"]), "\n".join(lines[i + 2 : end])))
    return out


def test_the_readme_marks_its_headline_output_and_the_qp_table() -> None:
    cmds = [cmd for cmd, _, _ in readme_blocks((ROOT / "README.md").read_text(encoding="utf-8"))]
    assert "dca-check examples/door_opening.dca" in cmds
    assert "python -m benchmarks.bench_qp_solvers" in cmds


@pytest.mark.parametrize(
    ("cmd", "code", "shown"),
    [pytest.param(*b, id=b[0]) for b in readme_blocks((ROOT / "README.md").read_text(encoding="utf-8"))],
)
def test_readme_output_is_the_real_output(cmd: str, code: int, shown: str) -> None:
    out, got_code = _run(shlex.split(cmd))
    real = "\n".join(line.rstrip() for line in out.rstrip("\n").splitlines())
    assert "\n".join(line.rstrip() for line in shown.splitlines()) == real
    assert got_code == code


def test_the_marker_parser_finds_blocks_and_rejects_unfenced_ones() -> None:
    good = "text\n<!-- check: dca-check a.dca; exit 1 -->\n```\nline 1  \nline 2\n```\n"
    assert readme_blocks(good) == [("dca-check a.dca", 1, "line 1  \nline 2")]
    with pytest.raises(AssertionError, match="fenced block"):
        readme_blocks("<!-- check: dca-check a.dca; exit 0 -->\nno fence\n")
