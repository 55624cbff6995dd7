"""The checks of ``shared/dca-language.md`` §4.6, one module each, and user properties.

Every check is ``check_X(model, lts) -> list[CheckResult]``; a check that finds nothing
returns one ``pass`` result (``warn`` on a partial LTS), so every check that ran appears
in the report. :mod:`dcaverify.verify` runs them.

This package is also the verifier's plug-in for ``dca-check`` (:data:`dcaverify.cli.CHECKS_MODULE`):
:func:`add_arguments` adds ``--max-states``, ``--only`` and ``--progress``; :func:`run_checks`
returns the ``"checks"`` entries of the JSON report; :func:`render_checks` prints the human
report of the same run (:func:`dcaverify.report.render_report`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from semantics.model import Model

__all__ = ["add_arguments", "json_extra", "last_report", "model_diagnostics", "render_checks", "run_checks"]

# The report of the latest run per model, so that `render_checks` prints the witnesses with
# their source lines (the JSON entries do not carry the steps). Explicit mutable state.
_LAST: dict[int, Any] = {}


def _positive(text: str) -> int:
    try:
        value = int(text.replace("_", "").replace(",", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of states: {text!r} (write e.g. 100000)") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"the state limit must be at least 1, not {value}")
    return value


def _check_names(text: str) -> str:
    from dcaverify.verdict import CheckName

    for part in text.split(","):
        if part.strip():
            try:
                CheckName.parse(part)
            except ValueError as e:
                raise argparse.ArgumentTypeError(str(e)) from None
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The verifier's options of ``dca-check``; bad values are usage errors (exit 2)."""
    parser.add_argument(
        "--max-states",
        type=_positive,
        default=1_000_000,
        metavar="N",
        help="explore at most N states per root (default: 1,000,000); beyond it results are partial",
    )
    parser.add_argument(
        "--only",
        action="append",
        type=_check_names,
        default=None,
        metavar="CHECK",
        help="run only these checks (repeatable, or comma-separated): deadlock, non-termination, "
        "preemption, concurrent-use, resource-conflict, dead-code, property",
    )
    parser.add_argument("--progress", action="store_true", help="show exploration progress on stderr")
    exports = parser.add_argument_group(
        "exports (with several roots, FILE gets the root's name before its suffix)"
    )
    exports.add_argument("--aut", metavar="FILE", help="write the LTS in Aldebaran .aut format")
    exports.add_argument("--dot", metavar="FILE", help="write the LTS as a Graphviz graph")
    exports.add_argument(
        "--json-lts", metavar="FILE", help="write the LTS as JSON (states, labels, positions)"
    )
    exports.add_argument("--promela", metavar="FILE", help="write a Promela model of the spec (for SPIN)")


def _only(args: argparse.Namespace) -> set[Any] | None:
    from dcaverify.verdict import CheckName

    raw = getattr(args, "only", None)
    if not raw:
        return None
    return {CheckName.parse(part) for item in raw for part in item.split(",") if part.strip()}


def run_checks(model: Model, args: argparse.Namespace) -> list[dict[str, Any]]:
    """Explore and check ``model``; the ``"checks"`` entries of ``dca-check --json``.
    Raises ``ValueError`` for a bad ``--only`` or ``--max-states`` (the message names the fix)."""
    from dcaverify.report import report_json
    from dcaverify.verify import run_checks as verify

    max_states = int(getattr(args, "max_states", 1_000_000) or 1_000_000)
    if max_states < 1:
        raise ValueError(f"--max-states must be at least 1, not {max_states}")
    report = verify(
        model,
        max_states=max_states,
        progress=bool(getattr(args, "progress", False)),
        only=_only(args),
    )
    _LAST.clear()
    _LAST[id(model)] = report
    _write_exports(model, report, args)
    checks: list[dict[str, Any]] = report_json(report)["checks"]  # type: ignore[assignment]
    return checks


def _export_path(path: str, root: str, several: bool) -> Path:
    p = Path(path)
    return p.with_name(f"{p.stem}.{root}{p.suffix}") if several else p


def _write_exports(model: Model, report: Any, args: argparse.Namespace) -> None:
    """Write the ``--aut/--dot/--json-lts/--promela`` files of every root.
    Raises ``ValueError`` naming the file when one cannot be written."""
    from dcaverify.formats import write_aut, write_dot, write_json_lts
    from dcaverify.promela import to_promela

    writers: dict[str, Callable[[str], str]] = {
        "aut": lambda root: write_aut(report.ltss[root]),
        "dot": lambda root: write_dot(report.ltss[root], model),
        "json_lts": lambda root: write_json_lts(report.ltss[root], model),
        "promela": lambda root: to_promela(model, root),
    }
    several = len(model.roots) > 1
    for key, write in writers.items():
        target = getattr(args, key, None)
        if not target:
            continue
        for root in model.roots:
            if key != "promela" and root not in report.ltss:
                continue
            path = _export_path(target, root, several)
            try:
                path.write_text(write(root), encoding="utf-8")
            except OSError as e:
                raise ValueError(f"cannot write {path}: {e.strerror or e}; choose a writable path") from None


def json_extra(model: Model) -> dict[str, Any]:
    """Top-level keys that ``dca-check --json`` adds beside ``"checks"`` (``"lts"``)."""
    from dcaverify.report import report_json

    report = last_report(model)
    if report is None:
        return {}
    return {"lts": report_json(report)["lts"]}


def model_diagnostics(model: Model) -> list[Any]:
    """Diagnostics the verifier finds in an elaborated model before exploring it
    (property formulas that do not parse, or name no instance)."""
    from dcaverify.checks.properties import formula_diagnostics

    return list(formula_diagnostics(model))


def last_report(model: Model) -> Any:
    """The :class:`~dcaverify.verify.VerifyReport` of the latest :func:`run_checks` on ``model``."""
    return _LAST.get(id(model))


def render_checks(checks: list[dict[str, Any]], model: Model, args: argparse.Namespace) -> str:
    """The human report of the latest :func:`run_checks` on ``model``."""
    from dcaverify.report import render_report

    report = last_report(model)
    if report is None:
        return "\n".join(f"{c['status']} {c['check']}: {c['subject']}: {c['message']}" for c in checks)
    choice = getattr(args, "color", "never")
    color = choice == "always" or (choice == "auto" and sys.stdout.isatty())
    return render_report(report, model, color=color)
