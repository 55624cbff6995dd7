"""Golden corpus of the elaboration phase: ``tests/corpus/elaborate/{should_pass,should_fail}``.

Each ``NAME.dca`` has ``NAME.dca.expected`` beside it:

* one line ``LINE:COL: severity[CODE]`` per diagnostic, in order (a diagnostic in
  another file is prefixed with that file's path relative to the case's directory);
* for a ``should_pass`` case, the model after that: its instances (path, kind, host,
  arguments) and its connection sets (owner, label, connections).

Some cases also have ``NAME.dca.rendered``: the full output of ``dca-check`` for it
(source excerpts, carets, hints), with the case's directory removed from paths.

Files in sub-directories (``inc/``) are imported by the cases, not cases themselves.
Run with ``DCA_UPDATE_GOLDEN=1`` to rewrite the expected files from the current output
(then review the diff).
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import pytest

from dcacli.check import run_check
from dcacli.guard import Outcome
from dcacli.main import build_dca_parser
from dcaverify.verify import VerifyReport
from semantics.frontend import load_file
from semantics.model import Model

CORPUS = Path(__file__).resolve().parents[1] / "corpus" / "elaborate"
UPDATE = os.environ.get("DCA_UPDATE_GOLDEN") == "1"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _cases(kind: str) -> list[Path]:
    return sorted((CORPUS / kind).glob("*.dca"))


def _rel(file: str, base: Path) -> str:
    try:
        return os.path.relpath(file, base)
    except ValueError:
        return file


def model_lines(model: Model) -> list[str]:
    lines = ["# instances"]
    for path, inst in model.instances.items():
        args = ", ".join(inst.args)
        lines.append(f"{path} {inst.kind.value} @{inst.host} ({args})")
    lines.append("# connection sets")
    for cs in model.connection_sets:
        conns = "; ".join(f"{c.src} -> {c.dst}" for c in cs.connections)
        lines.append(f"{cs.owner}[{cs.label}]: {conns}")
    if model.runs_forever:
        lines.append("# runs forever")
        lines.extend(sorted(model.runs_forever))
    if model.properties:
        lines.append("# properties")
        lines.extend(f"{p.group}: {p.decl.prop.__class__.__name__}" for p in model.properties)
    return lines


def golden_text(case: Path) -> str:
    result = load_file(str(case))
    lines = []
    for d in result.diagnostics:
        where = "" if Path(d.span.file).resolve() == case else _rel(d.span.file, case.parent) + ":"
        lines.append(f"{where}{d.span.line}:{d.span.column}: {d.severity.value}[{d.code}]")
    if result.model is not None:
        lines.extend(model_lines(result.model))
    return "\n".join(lines) + "\n"


def rendered_text(case: Path) -> str:
    """What ``dca check`` prints for the case, front end only (the verifier's checks have
    their own golden corpus): the command runs with a verifier that finds nothing."""
    args = build_dca_parser().parse_args(["check", "--color", "never", str(case)])
    out = io.StringIO()
    run_check(args, Outcome(), out, verifier=lambda _model, _args: VerifyReport(results={}, lts_sizes={}))
    return out.getvalue().replace(str(case.parent) + os.sep, "")


def _compare(path: Path, actual: str) -> None:
    if UPDATE:
        path.write_text(actual, encoding="utf-8")
        return
    assert path.exists(), f"{path.name} is missing: run with DCA_UPDATE_GOLDEN=1 to create it"
    assert actual == path.read_text(encoding="utf-8")


@pytest.mark.parametrize("case", _cases("should_pass"), ids=lambda p: p.name)
def test_should_pass(case: Path) -> None:
    result = load_file(str(case))
    assert result.ok, [f"{d.span}: {d.code} {d.message}" for d in result.errors]
    assert result.model is not None
    _compare(case.with_name(case.name + ".expected"), golden_text(case))


@pytest.mark.parametrize("case", _cases("should_fail"), ids=lambda p: p.name)
def test_should_fail(case: Path) -> None:
    result = load_file(str(case))
    assert not result.ok
    assert result.model is None
    _compare(case.with_name(case.name + ".expected"), golden_text(case))


@pytest.mark.parametrize(
    "case",
    [
        p
        for kind in ("should_pass", "should_fail")
        for p in _cases(kind)
        if p.with_name(p.name + ".rendered").exists()
    ],
    ids=lambda p: p.name,
)
def test_rendered(case: Path) -> None:
    _compare(case.with_name(case.name + ".rendered"), rendered_text(case))


def test_corpus_is_not_empty() -> None:
    assert len(_cases("should_pass")) >= 5
    assert len(_cases("should_fail")) >= 30


def test_every_should_fail_case_is_named_after_a_code_it_reports() -> None:
    """``e0303_label.dca`` must report E0303: the corpus documents one code per case."""
    for case in _cases("should_fail"):
        code = case.name.split("_", 1)[0].upper()
        if code[:1] not in ("E", "W") or not code[1:].isdigit():
            continue
        expected = case.with_name(case.name + ".expected").read_text(encoding="utf-8")
        assert f"[{code}]" in expected, case.name


def test_the_as_printed_door_system_is_the_example() -> None:
    """The corpus holds a copy of the example so that its diagnostics are golden too."""
    copy = CORPUS / "should_fail" / "door_opening_as_printed.dca"
    assert copy.read_bytes() == (EXAMPLES / "door_opening_as_printed.dca").read_bytes()
