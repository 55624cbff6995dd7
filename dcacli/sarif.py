"""SARIF 2.1.0 for CI: what ``dca-check --sarif FILE`` writes.

One run of one tool (``dca-check``). Its rules are every check of
:class:`~dcaverify.verdict.CheckName` (with the help text of ``docs/language.md`` §4.6) and
every diagnostic code of :data:`semantics.diagnostics.CODES`. Its results are

* one per front-end diagnostic (an error or a warning of the spec, at its span), and
* one per failing or warning finding of the checks (:func:`dcacli.lsp.findings.findings`), at
  its span, with the witness as a code flow: one thread flow whose locations are the witness
  steps in order, each with its label as message and its place in the source when it has one.

File names are written as the spec's diagnostics name them: a relative path is a URI relative
to ``%SRCROOT%`` (the current directory, which is where CI runs ``dca-check``, so that GitHub
code scanning finds the files of the repository), an absolute one a ``file://`` URI. Columns
count code points (``columnKind: unicodeCodePoints``), as every span of the toolkit does.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import quote

from dcacli.lsp.findings import Finding, findings
from dcaverify.verdict import CheckName, Status
from dcaverify.verify import VerifyReport
from semantics.diagnostics import CODES, Diagnostic, Severity
from semantics.frontend import FrontendResult
from semantics.span import Span

__all__ = ["SARIF_SCHEMA", "SARIF_VERSION", "sarif_log", "write_sarif"]

SARIF_VERSION = "2.1.0"
SARIF_SCHEMA = "https://docs.oasis-open.org/sarif/sarif/v2.1.0/errata01/os/schemas/sarif-schema-2.1.0.json"
SRCROOT = "%SRCROOT%"

#: check -> (short description, what to do about a finding)
_CHECK_HELP: dict[CheckName, tuple[str, str]] = {
    CheckName.DEADLOCK: (
        "A reachable configuration where the root still runs, nothing can happen, and a controller "
        "waits on an input it needs that no active connection feeds.",
        "Follow the witness to the configuration; feed the input the finding names (activate the "
        "connection set that carries it) or drop the `needs` clause.",
    ),
    CheckName.NON_TERMINATION: (
        "The root can never end from some reachable configuration, or a weakly fair run never ends it.",
        "Make the activity that keeps running end or be preempted (`#`); if running for ever is the "
        "design, declare it with `properties { runs forever; }` in the group.",
    ),
    CheckName.PREEMPTION: (
        "For a composite `P # Q`: a side that could end never wins, or neither side ever wins.",
        "Check which side should win and why it cannot; reorder the term or change the declarations "
        "of the controllers on the side that never wins.",
    ),
    CheckName.CONCURRENT_USE: (
        "An instance is started while it is already running.",
        "Use two instances of the type, or sequence the two uses with `;`.",
    ),
    CheckName.RESOURCE_CONFLICT: (
        "Two controllers that `use` the same resource run at the same time.",
        "Sequence the two controllers (`;`) or let one preempt the other (`#`).",
    ),
    CheckName.DEAD_CODE: (
        "An instantiated process is never started on any run.",
        "Start it in the event actions of its group, or remove the instance.",
    ),
    CheckName.PROPERTY: (
        "A property stated in a `properties` section does not hold.",
        "The witness is a run that breaks the property: fix the spec, or the property if it is wrong.",
    ),
}
assert set(_CHECK_HELP) == set(CheckName), "every check needs its SARIF help text"

_LEVEL = {Severity.ERROR: "error", Severity.WARNING: "warning", Severity.NOTE: "note"}
assert set(_LEVEL) == set(Severity)


def _rules() -> list[dict[str, Any]]:
    rules: list[dict[str, Any]] = []
    for check in CheckName:
        short, todo = _CHECK_HELP[check]
        rules.append(
            {
                "id": check.value,
                "name": "".join(w.capitalize() for w in check.value.split("-")),
                "shortDescription": {"text": short},
                "fullDescription": {"text": short},
                "help": {"text": f"{short} {todo}", "markdown": f"{short}\n\n**What to do:** {todo}"},
                "defaultConfiguration": {"level": "error"},
                "properties": {"tags": ["dca", "check"]},
            }
        )
    for code, text in CODES.items():
        rules.append(
            {
                "id": code,
                "name": f"Diagnostic{code}",
                "shortDescription": {"text": text},
                "help": {"text": f"{code}: {text} (the diagnostic's hint names the fix)"},
                "defaultConfiguration": {"level": "error" if code.startswith("E") else "warning"},
                "properties": {"tags": ["dca", "diagnostic"]},
            }
        )
    return rules


def _artifact(file: str) -> dict[str, Any]:
    if os.path.isabs(file):
        cwd = Path.cwd()
        try:
            rel = Path(file).relative_to(cwd)
        except ValueError:
            return {"uri": Path(file).as_uri()}
        return {"uri": quote(rel.as_posix()), "uriBaseId": SRCROOT}
    return {"uri": quote(PurePosixPath(Path(file).as_posix()).as_posix()), "uriBaseId": SRCROOT}


def _location(span: Span, message: str | None = None) -> dict[str, Any]:
    loc: dict[str, Any] = {
        "physicalLocation": {
            "artifactLocation": _artifact(span.file),
            "region": {
                "startLine": max(span.line, 1),
                "startColumn": max(span.column, 1),
                "endLine": max(span.end_line, span.line, 1),
                "endColumn": max(span.end_column, 1),
            },
        }
    }
    if message:
        loc["message"] = {"text": message}
    return loc


def _diagnostic_result(d: Diagnostic, index: dict[str, int]) -> dict[str, Any]:
    text = d.message if not d.hint else f"{d.message} (hint: {d.hint})"
    result: dict[str, Any] = {
        "ruleId": d.code,
        "ruleIndex": index[d.code],
        "level": _LEVEL[d.severity],
        "message": {"text": text},
    }
    if d.span.file not in ("", "<unknown>"):
        result["locations"] = [_location(d.span)]
    return result


def _finding_result(f: Finding, spec: str, index: dict[str, int]) -> dict[str, Any]:
    r = f.result
    level = "error" if r.status is Status.FAIL else "warning"
    if r.intended:
        level = "note"
    place = f.span or Span(spec, 1, 1, 1, 1)
    digest = hashlib.sha256(f"{r.check.value}\0{f.root}\0{r.subject}".encode()).hexdigest()[:32]
    result: dict[str, Any] = {
        "ruleId": r.check.value,
        "ruleIndex": index[r.check.value],
        "level": level,
        "message": {"text": f.message},
        "locations": [_location(place)],
        "partialFingerprints": {"dcaFinding/v1": digest},
        "properties": {"root": f.root, "subject": r.subject, "partial": r.partial, "intended": r.intended},
    }
    if f.also:
        result["relatedLocations"] = [
            {"id": k + 1, **_location(s, "also here")} for k, s in enumerate(f.also)
        ]
    if f.steps:
        flow = []
        for step in f.steps:
            where = {"message": {"text": step.text}}
            if step.span is not None:
                where = _location(step.span, step.text)
            flow.append({"location": where, "executionOrder": step.number})
        result["codeFlows"] = [
            {"message": {"text": f"witness ({'lasso' if r.cycle_start is not None else 'trace'}, "
                                 f"{len(f.steps)} steps)"},
             "threadFlows": [{"locations": flow}]}
        ]
    return result


def sarif_log(
    spec: str, result: FrontendResult, report: VerifyReport | None, tool_version: str
) -> dict[str, Any]:
    """The SARIF log of ``dca-check spec``: its diagnostics and, when it was checked, its findings."""
    rules = _rules()
    index = {rule["id"]: k for k, rule in enumerate(rules)}
    results = [_diagnostic_result(d, index) for d in result.diagnostics]
    if report is not None and result.model is not None:
        results += [_finding_result(f, spec, index) for f in findings(result.model, report)]
    return {
        "$schema": SARIF_SCHEMA,
        "version": SARIF_VERSION,
        "runs": [
            {
                "tool": {
                    "driver": {
                        "name": "dca-check",
                        "fullName": "dca-check (the DCA toolkit's verifier)",
                        "version": tool_version,
                        "rules": rules,
                    }
                },
                "originalUriBaseIds": {SRCROOT: {"uri": Path.cwd().as_uri().rstrip("/") + "/"}},
                "columnKind": "unicodeCodePoints",
                "invocations": [{"executionSuccessful": True}],
                "results": results,
            }
        ],
    }


def write_sarif(path: str, log: dict[str, Any]) -> None:
    """Write ``log`` to ``path`` (raises ``OSError`` when it cannot be written)."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(log, f, indent=2)
        f.write("\n")
