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
from typing import Any

from semantics.model import Model

__all__ = ["add_arguments", "last_report", "render_checks", "run_checks"]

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
    checks: list[dict[str, Any]] = report_json(report)["checks"]  # type: ignore[assignment]
    return checks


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
