"""What ``dca gen`` and ``dca run`` share: only a verified spec is generated or run.

:func:`admit` loads the spec (:func:`dcacli.spec.load_spec`), runs every check, and
refuses, with the same messages and exit codes for both commands:

* a spec with errors — exit 2, with the diagnostics;
* a spec with failing checks — exit 1, with each failing verdict and its witness, unless
  every failing finding is accepted by name: ``--accept CHECK:SUBJECT``
  (``--accept non-termination:main``). An ``--accept`` that matches nothing is a
  warning (it may be stale);
* a spec whose exploration stopped at ``--max-states`` with no finding left unaccepted —
  exit 6: what was not explored was not verified.
"""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.options import add_max_states
from dcacli.spec import load_spec
from dcaverify.report import partial_summary, render_result
from dcaverify.verdict import CheckName, CheckResult
from dcaverify.verify import Engine, VerifyReport, run_checks
from semantics.diagnostics import render
from semantics.frontend import FrontendResult
from semantics.model import Model

__all__ = ["Admitted", "add_gate_arguments", "admit", "parse_accept"]


@dataclass(frozen=True)
class Admitted:
    """A spec that may be generated or run: its front-end result, model and verdicts, and
    which failing findings ``--accept`` let through."""

    result: FrontendResult
    model: Model
    report: VerifyReport
    accepted: frozenset[tuple[str, str]]

    def is_accepted(self, r: CheckResult) -> bool:
        return r.failed and (r.check.value, r.subject) in self.accepted


def add_gate_arguments(parser: argparse.ArgumentParser) -> None:
    """``--accept`` and ``--max-states``."""
    parser.add_argument(
        "--accept",
        action="append",
        default=[],
        metavar="CHECK:SUBJECT",
        help="accept one failing finding by its check and subject (repeatable)",
    )
    add_max_states(parser, 1_000_000, "state limit of the verification's exploration, per root")


def parse_accept(items: Sequence[str], err: TextIO) -> set[tuple[str, str]] | None:
    """``--accept`` values as ``(check, subject)``; ``None`` (after a message) when one is malformed."""
    out: set[tuple[str, str]] = set()
    for item in items:
        check, sep, subject = item.partition(":")
        if not sep or not subject.strip():
            err.write(f"--accept {item!r}: write it as CHECK:SUBJECT, e.g. --accept non-termination:main\n")
            return None
        try:
            CheckName.parse(check)
        except ValueError as e:
            err.write(f"--accept {item!r}: {e}\n")
            return None
        out.add((check.strip(), subject.strip()))
    return out


#: How every refusal ends: the same words for ``dca gen`` and ``dca run``.
REFUSED = "nothing generated or run"


def admit(
    spec: str, accept: Sequence[str], max_states: int, err: TextIO, engine: Engine = Engine.FLAT
) -> Admitted | ExitCode:
    """Load and verify ``spec`` (with ``engine``): the admitted spec, or the exit code after
    saying why not."""
    accepted = parse_accept(accept, err)
    if accepted is None:
        return ExitCode.SPEC_ERRORS
    res = load_spec(spec)
    for d in res.diagnostics:
        err.write(render(d, res.source) + "\n")
    if not res.ok or res.model is None:
        n = len(res.errors)
        err.write(f"{spec}: {n} error{'s' if n != 1 else ''}: {REFUSED}\n")
        return ExitCode.SPEC_ERRORS
    model = res.model
    report = run_checks(model, max_states=max_states, engine=engine)
    used: set[tuple[str, str]] = set()
    refused: list[CheckResult] = []
    for r in report.all_results:
        key = (r.check.value, r.subject)
        if r.failed and key in accepted:
            used.add(key)
        elif r.failed:
            refused.append(r)
    for check, subject in sorted(accepted - used):
        err.write(f"warning: --accept {check}:{subject} matches no finding (is it stale?)\n")
    if refused:
        for i, r in enumerate(refused, 1):
            err.write(render_result(r, model, i) + "\n")
        err.write(
            f"{spec}: {len(refused)} failing check{'s' if len(refused) != 1 else ''}: "
            f"{REFUSED}. Fix the spec, or accept a finding you mean to keep with\n"
            + "".join(f"  --accept {shlex.quote(r.check.value + ':' + r.subject)}\n" for r in refused)
        )
        return ExitCode.CHECK_FAILED
    if not report.complete or report.partial:
        err.write(f"{spec}: {partial_summary(report)}: {REFUSED}\n")
        return ExitCode.INCONCLUSIVE
    return Admitted(res, model, report, frozenset(accepted))
