"""``formula "…"`` properties are parsed and validated once, by elaboration: a bad formula
is a located front-end error (E0212 syntax, E0210 a pattern naming no instance), the same
from every command, and a good one reaches the model resolved."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from semantics.formula.parse import MAX_DEPTH
from semantics.formula.syntax import show
from semantics.frontend import load_text

ROOT = Path(__file__).resolve().parents[2]

SPEC = """controller C(h) { terminates; }
process Pair(h) {
    instantiated_processes { x instof C(h); y instof C(h); }
    internal_event_actions { x ; y }
    properties {
        p: formula "%s";
    }
}
process main() {
    instantiated_processes { a instof Pair("h1"); b instof Pair("h1"); }
    internal_event_actions { a, b }
}
"""


def _codes(formula: str) -> list[tuple[str, int, int]]:
    res = load_text(SPEC % formula, "spec.dca")
    return [(d.code, d.span.line, d.span.column) for d in res.diagnostics if d.is_error]


def test_a_syntax_error_is_e0212_at_its_place_in_the_spec() -> None:
    # line 6; the formula's text starts at column 21, after the quote
    assert _codes("[true*] running(x) &&") == [("E0212", 6, 42)]
    assert _codes("[true*] running(x) @ stable") == [("E0212", 6, 40)]
    assert _codes("") == [("E0212", 6, 21)]


def test_a_semantic_error_of_the_formula_is_e0212() -> None:
    assert _codes("mu X. !X") == [("E0212", 6, 28)]  # X under a negation
    assert _codes("[true*] Y") == [("E0212", 6, 29)]  # unbound


@pytest.mark.parametrize(
    "formula", ["!" * 5000 + "true", "<true>" * 3000 + "true", "true && " * 5000 + "true"]
)
def test_deep_nesting_is_a_located_error_not_a_crash(formula: str) -> None:
    res = load_text(SPEC % formula, "spec.dca")
    (d,) = res.diagnostics
    assert (d.code, d.span.line) == ("E0212", 6)
    assert f"nested more than {MAX_DEPTH} deep" in d.message


def test_redundant_parentheses_do_not_count_as_nesting() -> None:
    assert _codes("(" * 3000 + "true" + ")" * 3000) == []


def test_a_pattern_naming_no_instance_is_e0210_once_per_place() -> None:
    # `Pair` is instantiated twice (main.a, main.b): one report for the one place
    assert _codes("<true*> running(z)") == [("E0210", 6, 29)]
    assert _codes("<true*> running(main.c.x)") == [("E0210", 6, 29)]
    assert _codes("<true* . done(main.*.z)> true") == [("E0210", 6, 30)]


def test_the_model_carries_the_resolved_formula_of_each_instance() -> None:
    res = load_text(SPEC % "[true* . done(x)] <true*> running(main.a.y)", "spec.dca")
    assert res.model is not None, res.diagnostics
    got = {p.group: show(p.formula) for p in res.model.properties if p.formula is not None}
    assert got == {
        "main.a": "[(true* . done(main.a.x))](<true*>(running(main.a.y)))",
        "main.b": "[(true* . done(main.b.x))](<true*>(running(main.a.y)))",
    }


def _scripts() -> dict[str, str]:
    with open(ROOT / "pyproject.toml", "rb") as f:
        scripts: dict[str, str] = tomllib.load(f)["project"]["scripts"]
    return scripts


def _run_script(name: str, args: list[str]) -> subprocess.CompletedProcess[str]:
    """Run console script ``name`` as the installed wrapper would (``sys.argv``, no arguments)."""
    module, func = _scripts()[name].split(":")
    code = (
        "import sys; from importlib import import_module; "
        f"sys.argv = [{name!r}, *sys.argv[1:]]; "
        f"sys.exit(getattr(import_module({module!r}), {func!r})())"
    )
    return subprocess.run(
        [sys.executable, "-c", code, *args], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    "command",
    [
        ["dca-check", "{spec}"],
        ["dca-gen", "{spec}", "-o", "{out}"],
        ["dca", "run", "{spec}", "--controllers", "{ctrl}"],
    ],
    ids=["dca-check", "dca-gen", "dca-run"],
)
def test_every_command_reports_the_same_located_code(tmp_path: Path, command: list[str]) -> None:
    spec = tmp_path / "bad.dca"
    spec.write_text(SPEC % "[true*] running(x) &&", encoding="utf-8")
    ctrl = tmp_path / "ctrl.py"
    ctrl.write_text("CONTROLLERS = {}\n", encoding="utf-8")
    subs = {"spec": str(spec), "out": str(tmp_path / "out"), "ctrl": str(ctrl)}
    name, *args = command
    proc = _run_script(name, [a.format(**subs) for a in args])
    output = proc.stdout + proc.stderr
    assert proc.returncode == 2, output
    assert f"{spec}:6:42" in output and "E0212" in output, output
    assert not (tmp_path / "out").exists()
