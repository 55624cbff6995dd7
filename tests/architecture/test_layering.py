"""The pipeline flows one way: a phase never imports a later one.

text -> AST -> Model -> LTS (``semantics``) -> verdicts (``dcaverify``) -> generated
supervisors (``dcagen``) -> runtime (``dcagen.runtime``) -> simulation (``models``, ``examples``).
``dcagen.runtime`` imports nothing from the compiler (only the configuration repository
``dcagen.config``, which imports no other part of ``dcagen``), and the heavy simulation stacks
(mujoco, pinocchio, casadi) appear only in ``models`` and ``examples``. The command layer
``dcacli`` is the only package that imports every phase; no phase imports it. No phase
reaches a phase package by a string (``importlib.import_module("dcagen...")``), and no
module imports another top-level package's private module (a name starting with ``_``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: package -> top-level modules it must never import
FORBIDDEN: dict[str, set[str]] = {
    "semantics": {
        "dcaverify", "dcagen", "dcacli", "models", "examples", "mujoco", "pinocchio", "casadi", "zenoh",
    },
    "dcaverify": {"dcagen", "dcacli", "models", "examples", "mujoco", "pinocchio", "casadi", "zenoh"},
    "dcagen": {"dcacli", "models", "examples", "mujoco", "pinocchio", "casadi"},
    "dcagen/runtime": {
        "semantics", "dcaverify", "dcacli", "models", "examples", "mujoco", "pinocchio", "casadi",
    },
    # The configuration repository: the runtime reads it, so it is below the runtime.
    "dcagen/config": {
        "semantics", "dcaverify", "dcacli", "models", "examples", "mujoco", "pinocchio", "casadi",
    },
    # The command layer wires every phase; only the simulation is beyond it.
    "dcacli": {"models", "examples", "mujoco", "pinocchio", "casadi"},
}  # fmt: skip

#: The toolkit's phase packages, in pipeline order, and the command layer above them.
PHASES = ("semantics", "dcaverify", "dcagen")
PACKAGES = (*PHASES, "dcacli")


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
        if package == "dcagen" and f.relative_to(ROOT / "dcagen").parts[0] in ("runtime", "config"):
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
                if node.module.startswith("dcagen.") and not node.module.startswith(
                    ("dcagen.runtime", "dcagen.config")
                ):
                    offenders.append(f"{f.relative_to(ROOT)}: from {node.module} import ...")
    assert not offenders, "\n".join(offenders)


def test_the_configuration_repository_imports_no_other_part_of_dcagen() -> None:
    offenders = [
        f"{f.relative_to(ROOT)} imports {module}"
        for f in _files("dcagen/config")
        for module in _imported_modules(f)
        if module.startswith("dcagen.") and not module.startswith("dcagen.config")
    ]
    assert not offenders, "\n".join(offenders)


def _string_imports(path: Path) -> list[tuple[int, str]]:
    """``(line, name)`` of every ``importlib.import_module("name")`` / ``import_module(...)`` /
    ``__import__(...)`` whose first argument is a string literal."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if not isinstance(node, ast.Call) or not node.args:
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
        arg = node.args[0]
        if name in ("import_module", "__import__") and isinstance(arg, ast.Constant):
            if isinstance(arg.value, str):
                found.append((node.lineno, arg.value))
    return found


@pytest.mark.parametrize("package", PHASES)
def test_no_string_imports_of_phase_packages(package: str) -> None:
    offenders = [
        f"{f.relative_to(ROOT)}:{line} imports {name!r} by a string"
        for f in _files(package)
        for line, name in _string_imports(f)
        if name.split(".")[0] in PACKAGES
    ]
    assert not offenders, "\n".join(offenders)


def test_the_string_import_detector_finds_them(tmp_path: Path) -> None:
    sample = tmp_path / "sample.py"
    sample.write_text(
        "import importlib\nfrom importlib import import_module\n"
        "importlib.import_module('dcagen.commands')\nimport_module('json')\n__import__('dcacli.main')\n"
    )
    assert _string_imports(sample) == [(3, "dcagen.commands"), (4, "json"), (5, "dcacli.main")]


def _imported_modules(path: Path) -> list[str]:
    """Every absolute module an ``import`` or ``from ... import`` names (``from a import b``
    also names ``a.b``: ``b`` may be a module)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
            out.extend(f"{node.module}.{alias.name}" for alias in node.names)
    return out


def _private_module_of_another_package(importer: str, module: str) -> bool:
    parts = module.split(".")
    if parts[0] not in PACKAGES or parts[0] == importer:
        return False
    # ``pkg.sub._private`` (or ``pkg._private``, or a name inside either): a module whose
    # name starts with `_`, not a dunder such as ``__version__``.
    for i, part in enumerate(parts[1:], 2):
        if part.startswith("_") and not part.startswith("__"):
            return _is_module(parts[:i])
    return False


def _is_module(parts: list[str]) -> bool:
    base = ROOT.joinpath(*parts)
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


@pytest.mark.parametrize("package", [*PACKAGES, "models", "examples", "benchmarks", "tests"])
def test_no_imports_of_another_packages_private_modules(package: str) -> None:
    offenders = [
        f"{f.relative_to(ROOT)} imports {module}"
        for f in _files(package)
        for module in _imported_modules(f)
        if _private_module_of_another_package(package, module)
    ]
    assert not offenders, "\n".join(offenders)


def test_only_the_command_layer_imports_every_phase() -> None:
    importers: dict[str, set[str]] = {}
    for package in PACKAGES:
        for f in _files(package):
            importers.setdefault(package, set()).update(_imports(f) & set(PHASES))
    assert importers["dcacli"] == set(PHASES)
    assert all(importers[p] != set(PHASES) for p in PHASES)


def test_the_private_module_detector_finds_them(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "dcaverify" / "checks").mkdir(parents=True)
    (tmp_path / "dcaverify" / "checks" / "_support.py").write_text("")
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    assert _private_module_of_another_package("dcagen", "dcaverify.checks._support")
    assert _private_module_of_another_package("tests", "dcaverify.checks._support.bfs")
    assert not _private_module_of_another_package("dcaverify", "dcaverify.checks._support")
    assert not _private_module_of_another_package("dcagen", "dcaverify.checks._private_function")
    assert not _private_module_of_another_package("dcagen", "dcacli.__version__")
