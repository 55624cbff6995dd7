"""The pipeline flows one way: a phase never imports a later one.

text -> AST -> Model -> LTS (``semantics``) -> verdicts (``dcaverify``) -> generated
supervisors (``dcagen``) -> runtime (``dcagen.runtime``) -> simulation (``models``, ``examples``).
``dcagen.runtime`` imports nothing from the compiler, and the heavy simulation stacks
(mujoco, pinocchio, casadi) appear only in ``models`` and ``examples``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: package -> top-level modules it must never import
FORBIDDEN: dict[str, set[str]] = {
    "semantics": {"dcaverify", "dcagen", "models", "examples", "mujoco", "pinocchio", "casadi", "zenoh"},
    "dcaverify": {"dcagen", "models", "examples", "mujoco", "pinocchio", "casadi", "zenoh"},
    "dcagen": {"models", "examples", "mujoco", "pinocchio", "casadi"},
    "dcagen/runtime": {"semantics", "dcaverify", "models", "examples", "mujoco", "pinocchio", "casadi"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.level > 0 and node.module:
            # relative imports stay inside their package; resolve dcagen.runtime -> dcagen escapes
            if node.level >= 2 and "runtime" in path.parts:
                found.add("dcagen-parent")
    return found


def _files(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_backward_imports(package: str) -> None:
    offenders = []
    for f in _files(package):
        if package == "dcagen" and "runtime" in f.relative_to(ROOT / "dcagen").parts[:1]:
            continue  # checked under its own, stricter entry
        bad = _imports(f) & FORBIDDEN[package]
        if package == "dcagen/runtime" and "dcagen-parent" in _imports(f):
            bad.add("dcagen (relative import out of the runtime)")
        if bad:
            offenders.append(f"{f.relative_to(ROOT)} imports {sorted(bad)}")
    assert not offenders, "\n".join(offenders)


def test_runtime_does_not_import_the_compiler_absolutely() -> None:
    offenders = []
    for f in _files("dcagen/runtime"):
        text = f.read_text(encoding="utf-8")
        tree = ast.parse(text)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if node.module.startswith("dcagen.") and not node.module.startswith("dcagen.runtime"):
                    offenders.append(f"{f.relative_to(ROOT)}: from {node.module} import ...")
    assert not offenders, "\n".join(offenders)
