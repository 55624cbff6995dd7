"""dca-gen: refusal, determinism, safety of spec strings, lint/type cleanliness of the output,
--check-only, and that the generated package is the deployment the model describes."""

from __future__ import annotations

import ast
import importlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from dcacli.main import dca_main, gen_main
from dcagen.build import deployment_of
from dcagen.generate import SpecInfo, render_package
from dcagen.runtime import Controller, RunStatus, Runtime, SimClock
from semantics.frontend import load_file
from semantics.model import Model
from tests.runtime.runtime_helpers import model_of

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
EVIL = Path(__file__).parent / "evil_strings.dca"
VENV_BIN = Path(sys.executable).parent
TIDY_ACCEPT = [
    "--accept",
    "resource-conflict:arm: main.placeA, main.placeB",
    "--accept",
    "resource-conflict:arm: main.placeA, main.placeC",
    "--accept",
    "resource-conflict:arm: main.placeB, main.placeC",
]


def _gen(spec: Path, out: Path, *extra: str) -> int:
    return gen_main([str(spec), "-o", str(out), *extra])


def _accept_all(spec: Path) -> list[str]:
    """``--accept`` for every failing finding: these tests are about generation, not verdicts
    (the examples' verdicts are the verifier's business and may change as it grows)."""
    from dcaverify.verify import run_checks

    report = run_checks(_model_of_file(spec))
    out: list[str] = []
    for r in report.all_results:
        if r.failed:
            out += ["--accept", f"{r.check.value}:{r.subject}"]
    return out


def _model_of_file(spec: Path) -> Model:
    """The model of the spec at ``spec``, its imports resolved next to it."""
    model = load_file(str(spec)).model
    assert model is not None, spec
    return model


def _gen_ok(spec: Path, out: Path, *extra: str) -> int:
    return _gen(spec, out, *_accept_all(spec), *extra)


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _import(pkg_dir: Path, name: str):  # type: ignore[no-untyped-def]
    dst = pkg_dir.parent / name
    if dst != pkg_dir:
        shutil.copytree(pkg_dir, dst)
    sys.path.insert(0, str(pkg_dir.parent))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(pkg_dir.parent))


# ------------------------------------------------------------------ refusal
def test_refuses_a_spec_with_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _gen(EXAMPLES / "door_opening_as_printed.dca", tmp_path / "out") == 2
    assert not (tmp_path / "out").exists()
    assert "error[" in capsys.readouterr().err


def test_refuses_failing_checks_unless_each_is_accepted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _gen(EXAMPLES / "tidy_up.dca", tmp_path / "out") == 1
    err = capsys.readouterr().err
    assert "resource-conflict" in err and "--accept 'resource-conflict:arm: main.placeA, main.placeB'" in err
    assert not (tmp_path / "out").exists()
    # accepting only some is not enough
    assert _gen(EXAMPLES / "tidy_up.dca", tmp_path / "out", *TIDY_ACCEPT[:2]) == 1
    assert _gen(EXAMPLES / "tidy_up.dca", tmp_path / "out", *TIDY_ACCEPT) == 0
    assert (tmp_path / "out" / "manifest.json").is_file()
    assert _gen(EXAMPLES / "tidy_up.dca", tmp_path / "o2", *TIDY_ACCEPT, "--accept", "deadlock:main") == 0
    assert "matches no finding" in capsys.readouterr().err
    assert _gen(EXAMPLES / "tidy_up.dca", tmp_path / "o3", "--accept", "nonsense") == 2
    assert _gen(EXAMPLES / "tidy_up.dca", tmp_path / "o3", "--accept", "livelock:main") == 2


# ------------------------------------------------------------------ determinism, check-only
def test_output_is_byte_identical_and_check_only_detects_staleness(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    door = EXAMPLES / "door_opening.dca"
    acc = _accept_all(door)
    assert _gen(door, a, *acc) == 0
    assert dca_main(["gen", str(door), "-o", str(b), *acc]) == 0
    assert _tree(a) == _tree(b)
    assert _gen(door, a, "--check-only", *acc) == 0
    # user code beside the package survives regeneration; a touched generated file is stale
    (a / "my_controllers.py").write_text("X = 1\n")
    (a / "deployment.py").write_text((a / "deployment.py").read_text() + "# edited\n")
    assert _gen(door, a, "--check-only", *acc) == 1
    assert _gen(door, a, *acc) == 0
    assert (a / "my_controllers.py").read_text() == "X = 1\n"
    assert _gen(door, a, "--check-only", *acc) == 0
    # a changed spec makes the package stale
    spec2 = tmp_path / "door_opening.dca"
    spec2.write_text((EXAMPLES / "door_opening.dca").read_text() + "\n// changed\n")
    (tmp_path / "door").mkdir()  # what the door spec imports
    shutil.copy(EXAMPLES / "door" / "door_declarations.dca", tmp_path / "door")
    assert _gen(spec2, a, "--check-only", *acc) == 1
    assert _gen(door, tmp_path / "missing", "--check-only", *acc) == 1


def test_header_names_the_spec_and_its_hash(tmp_path: Path) -> None:
    import hashlib

    assert _gen_ok(EXAMPLES / "compliant_motion.dca", tmp_path / "p") == 0
    sha = hashlib.sha256((EXAMPLES / "compliant_motion.dca").read_bytes()).hexdigest()
    for f in (tmp_path / "p").rglob("*.py"):
        head = f.read_text().splitlines()[:2]
        assert "compliant_motion.dca" in head[0] and head[1] == f"# spec sha256: {sha}", f


# ------------------------------------------------------------------ safe strings
ALLOWED_CALLS = {
    "Deployment",
    "InstanceDecl",
    "GroupTypeDecl",
    "ControllerTypeDecl",
    "ConnectionSetDecl",
    "Leaf",
    "Node",
    "Input",
    "Output",
}


def test_strings_from_the_spec_never_become_code(tmp_path: Path) -> None:
    weird = tmp_path / 'we\'ird "name"\\.dca'
    weird.write_text(EVIL.read_text())
    out = tmp_path / "evil_pkg"
    assert _gen_ok(weird, out) == 0
    main_text = (out / "__main__.py").read_text()
    assert "pwned" not in main_text and "SystemExit" not in main_text  # the launcher holds no spec data
    for f in out.rglob("*.py"):
        if f.name == "__main__.py":
            continue
        tree = ast.parse(f.read_text(), str(f))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                assert isinstance(node.func, ast.Name) and node.func.id in ALLOWED_CALLS, ast.dump(node.func)
            assert not isinstance(node, ast.Raise | ast.Lambda | ast.Await)
        assert all(
            isinstance(n, ast.ImportFrom)
            and (n.module or "").startswith(("dcagen.runtime", "supervisors", "deployment", "__future__"))
            for n in ast.walk(tree)
            if isinstance(n, ast.Import | ast.ImportFrom)
        ), f
    pkg = _import(out, "evil_pkg")
    by_path = pkg.DEPLOYMENT.by_path
    assert by_path["main.arm"].args == ('"""\n# comment\nraise SystemExit(3)\n"""',)
    assert by_path["main.arm.grip"].args[1] == '""" + __import__("os").system("echo pwned") + """'
    assert by_path["main.arm.grip2"].args == ("h'); import os; os.system('echo pwned'); ('", "a\\b\nc\td")
    model = model_of(EVIL.read_text())
    assert pkg.DEPLOYMENT.instances == deployment_of(model).instances


# ------------------------------------------------------------------ ruff and mypy --strict
@pytest.mark.parametrize("example", ["door_opening", "tidy_up", "compliant_motion", "evil"])
def test_generated_code_passes_ruff_and_mypy_strict(tmp_path: Path, example: str) -> None:
    spec = EVIL if example == "evil" else EXAMPLES / f"{example}.dca"
    out = tmp_path / f"gen_{example}"
    assert _gen_ok(spec, out) == 0
    ruff = [str(VENV_BIN / "ruff"), "check", "--no-cache"]
    for args in (["--isolated"], ["--isolated", "--select", "E,F,W,I,B,UP,RUF", "--line-length", "110"]):
        r = subprocess.run([*ruff, *args, str(out)], capture_output=True, text=True, cwd=tmp_path)
        assert r.returncode == 0, r.stdout + r.stderr
    env = {**os.environ, "MYPYPATH": str(ROOT)}
    r = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "--config-file", os.devnull, out.name],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert r.returncode == 0, r.stdout + r.stderr


# ------------------------------------------------------------------ what the package holds
def test_generated_deployment_equals_the_model_and_skeletons_run(tmp_path: Path) -> None:
    spec = EXAMPLES / "door_opening.dca"
    out = tmp_path / "door_pkg"
    assert _gen_ok(spec, out) == 0
    pkg = _import(out, "door_pkg")
    skel = importlib.import_module("door_pkg.skeletons")
    model = _model_of_file(spec)
    info = SpecInfo.of(str(spec), spec.read_text())
    assert pkg.DEPLOYMENT == deployment_of(model, spec=info.name, sha256=info.sha256)
    assert set(skel.CONTROLLERS) == set(model.controller_types)
    assert all(issubclass(c, Controller) for c in skel.CONTROLLERS.values())
    res = Runtime(pkg.DEPLOYMENT, skel.CONTROLLERS, clock=SimClock()).run()
    assert res.status is RunStatus.STALLED  # skeletons never end: nothing happens after the starts
    assert {e.label for e in res.trace} >= {"start(main.dooropensyst.motionctrl.redundancy)"}
    files = render_package(model, info)
    sup = [f.path for f in files if f.path.startswith("supervisors/") and f.path != "supervisors/__init__.py"]
    assert len(sup) == len(model.group_types)


def test_library_generate_refuses_unaccepted_findings(tmp_path: Path) -> None:
    from dcagen.generate import GenerationRefused, generate
    from dcaverify.verify import run_checks

    text = (EXAMPLES / "tidy_up.dca").read_text()
    model = model_of(text)
    report = run_checks(model)
    spec = SpecInfo.of("tidy_up.dca", text)
    with pytest.raises(GenerationRefused) as info:
        generate(model, report, tmp_path / "x", spec=spec)
    assert len(info.value.findings) == 3 and not (tmp_path / "x").exists()
    written = generate(model, report, tmp_path / "x", spec=spec, accepted=info.value.findings)
    assert {p.name for p in written} >= {"manifest.json", "deployment.py", "skeletons.py", "main.py"}
    manifest = json.loads((tmp_path / "x" / "manifest.json").read_text())
    assert sum(v["accepted"] for v in manifest["verdicts"]) == 3
    assert manifest["roots"][0]["controllers"][0] == {
        "path": "main.timeout",
        "type": "Timeout",
        "host": "robot",
        "args": ["robot", "120"],
        "parent": "main",
    }


def test_the_generated_package_runs_without_the_compiler(tmp_path: Path) -> None:
    out = tmp_path / "tidy_pkg"
    assert _gen_ok(EXAMPLES / "tidy_up.dca", out) == 0
    trace = tmp_path / "t.jsonl"
    ctrls = ROOT / "tests" / "runtime" / "tidy_controllers.py"
    # Block the compiler's packages: the generated code and the runtime must not need them.
    blocker = tmp_path / "sitecustomize.py"
    blocker.write_text(
        "import sys\n"
        "class _Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('semantics', 'dcaverify', 'dcacli', 'lark'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, _Block())\n"
    )
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    r = subprocess.run(
        [sys.executable, "-m", "tidy_pkg", "--controllers", str(ctrls), "--trace", str(trace), "--quiet"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert r.returncode in (0, 1), r.stdout + r.stderr
    lines = trace.read_text().splitlines()
    assert json.loads(lines[0])["label"] == "start(main)"
    assert json.loads(lines[-1])["label"] == ("done(main)" if r.returncode == 0 else "fail(main)")
