"""``dca check SPEC`` / ``dca-check SPEC``: diagnostics like a compiler, then the verifier's checks.

Text: the diagnostics, a summary line, a short description of the model when it has no
errors, then the verifier's report (:func:`dcaverify.report.render_report`). ``--json``
prints exactly one JSON object::

    {"version": 1, "spec": PATH, "ok": BOOL, "complete": BOOL,
     "diagnostics": [{"severity", "code", "message", "file", "line", "column",
                      "end_line", "end_column", "hint"}],
     "checks": [{"check", "status", "subject", "message", "trace", "spans", "intended",
                 "cycle_start", "partial", "root"[, "overlaps", "overlaps_listed",
                 "overlaps_total"][, "members": {"total", "listed", "subjects"}]}],
     "lts": {"states", "transitions"[, "roots"]},       # when the spec was explored
     "engines": {ROOT: {"decided_by": {CHECK: "flat"|"compositional"|"stubborn sets"}, "note"?,
                        "compositional"?: {"operands", "distinct", "states", "transitions"},
                        "flat"?: {"states", "transitions"},
                        "stubborn_sets"?: {"states"?, "transitions"?,
                                           "preemption_states"?, "preemption_transitions"?}}},
     "limits": {ROOT: MESSAGE},                          # an engine that gave up (memory)
     "stopped": {ROOT: MESSAGE}}                         # an exploration --max-states stopped

``ok`` is true exactly when the exit code is 0; ``complete`` is false when an exploration
stopped at ``--max-states`` (the verdicts marked ``partial`` could change beyond it).

Exit codes: 0 clean, 1 a check failed, 2 the spec has errors, 6 inconclusive, or an export
whose flat LTS is too large (:class:`dcacli.exports.ExportTooLarge`; a failed check's 1 wins;
see :class:`dcacli.exitcodes.ExitCode`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, TextIO

from dcacli.exitcodes import ExitCode
from dcacli.exports import ExportError, ExportTooLarge, add_export_arguments, write_exports
from dcacli.guard import Outcome
from dcacli.operand import (
    BehaviourError,
    add_behaviour_arguments,
    behaviours_of,
    is_term,
    load_operand,
    suffix_help,
)
from dcacli.options import (
    add_color,
    add_engine,
    add_max_memory,
    add_max_states,
    check_names,
    use_color,
    version,
)
from dcacli.registry import Subcommand
from dcacli.sarif import sarif_log, write_sarif
from dcacli.spec import load_spec
from dcaverify.report import render_report, report_json
from dcaverify.verdict import CheckName
from dcaverify.verify import Conclusion, Engine, VerifyReport, run_checks
from semantics.diagnostics import Diagnostic, error, render
from semantics.frontend import FrontendResult
from semantics.model import Kind, Model

__all__ = ["COMMAND", "JSON_VERSION", "Verifier", "model_summary", "run_check", "summary_line"]

JSON_VERSION = 1
#: How many names a line of the model's description lists before "and N more".
LISTED = 10

#: What runs the verifier on a model without errors: ``(model, args) -> VerifyReport``.
Verifier = Callable[[Model, argparse.Namespace], VerifyReport]


def verify(model: Model, args: argparse.Namespace) -> VerifyReport:
    """The verifier's checks with the options of ``dca check`` (``--only``, ``--max-states``,
    ``--progress``)."""
    only: set[CheckName] | None = None
    if args.only:
        only = {c for group in args.only for c in group}
    return run_checks(
        model,
        max_states=args.max_states,
        progress=args.progress,
        only=only,
        engine=Engine(getattr(args, "engine", "flat")),
        max_memory=getattr(args, "max_memory", None),
    )


def configure(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``dca check`` / ``dca-check``."""
    parser.add_argument(
        "spec",
        nargs="?",
        help="the .dca file to check, or an inline term such as 'a , b? ; c!' (see dca show --help)",
    )
    parser.add_argument("--term", metavar="TERM", help="check an inline term (the same as giving it as SPEC)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_color(parser, "colour the diagnostics and the report")
    add_max_states(parser, 1_000_000, "explore at most N states per root; beyond it the verdicts are partial")
    add_max_memory(parser)
    add_engine(parser)
    parser.add_argument(
        "--only",
        action="append",
        type=check_names,
        default=None,
        metavar="CHECK",
        help="run only these checks (repeatable, or comma-separated): "
        + ", ".join(c.value for c in CheckName),
    )
    parser.add_argument("--progress", action="store_true", help="show exploration progress on stderr")
    parser.add_argument(
        "--sarif",
        metavar="FILE",
        help="also write the diagnostics and findings to FILE as SARIF 2.1.0 (for code scanning)",
    )
    parser.add_argument(
        "--controllers",
        metavar="MODULE",
        default=None,
        help="also report the parameters the controller classes of MODULE declare (their "
        "PARAMETERS) that nothing provides, as errors (E0401) at the instances",
    )
    parser.add_argument(
        "--config-db",
        metavar="FILE",
        default=None,
        help="with --controllers: the configuration repository the parameters come from "
        "(default: $DCA_CONFIG_DB, else dca-config.sqlite if it exists, else only defaults)",
    )
    parser.add_argument(
        "--config-key",
        metavar="FILE",
        default=None,
        help="with --controllers: the key file its secrets are checked with, as `dca run` "
        "would decrypt them (default: $DCA_CONFIG_KEY or ~/.config/dca/config.key)",
    )
    add_export_arguments(parser)
    add_behaviour_arguments(parser)
    parser.epilog = f"{suffix_help()}\n\n{parser.epilog or ''}"


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def summary_line(diags: Sequence[Diagnostic]) -> str:
    """``"2 errors, 1 warning"`` (``"no errors, no warnings"`` when there are none)."""
    errors = sum(1 for d in diags if d.is_error)
    warnings = len(diags) - errors
    parts = []
    if errors:
        parts.append(_plural(errors, "error"))
    if warnings:
        parts.append(_plural(warnings, "warning"))
    return ", ".join(parts) if parts else "no errors, no warnings"


def model_summary(model: Model) -> list[str]:
    """A few lines describing an elaborated model: roots, instances, hosts."""
    n_ctrl = sum(1 for i in model.instances.values() if i.kind is Kind.CONTROLLER)
    n_group = len(model.instances) - n_ctrl
    hosts = sorted({i.host for i in model.instances.values()})
    undeclared = sorted(t.name for t in model.controller_types.values() if not t.declared)
    lines = [
        f"roots: {', '.join(model.roots)}",
        f"instances: {len(model.instances)} ({_plural(n_ctrl, 'controller')}, {_plural(n_group, 'group')})",
        f"controller types: {len(model.controller_types)}"
        + (f" ({len(undeclared)} undeclared)" if undeclared else ""),
        f"connection sets: {len(model.connection_sets)}",
        f"hosts: {', '.join(hosts)}",
    ]
    if model.runs_forever:
        names = sorted(model.runs_forever)
        more = f" and {len(names) - LISTED:,} more" if len(names) > LISTED else ""
        lines.append(f"runs forever (intended): {', '.join(names[:LISTED])}{more}")
    return lines


def parameter_diagnostics(
    model: Model, controllers: str, config_db: str | None, config_key: str | None = None
) -> list[Diagnostic]:
    """``--controllers``: an error (E0401) at each controller instance for every declared
    parameter the repository (or the parameter's default) does not provide or gives the wrong
    type, exactly as ``dca run`` resolves them before the start (the same code: a secret is
    decrypted with ``config_key`` to check it, and never shown). Raises
    :class:`~dcagen.config.ConfigError` (a missing or damaged database, a module or class
    that cannot be found)."""
    from dcacli.config import parameter_problems_of
    from dcagen.config.locate import open_for_run

    store = open_for_run(config_db, config_key)
    try:
        problems = parameter_problems_of(model, controllers, store)
    finally:
        if store is not None:
            store.close()
    where = f"in {store.path}" if store is not None else "with no configuration database"
    out = []
    for p in problems:
        inst = model.instances.get(p.instance)
        span = inst.span if inst is not None else model.instances[model.roots[0]].span
        out.append(
            error(
                "E0401",
                f"{p} ({where})",
                span,
                f"set it with `dca config set {p.parameter.key} VALUE`, or give it a default",
            )
        )
    return out


_CODES = {
    Conclusion.CLEAN: ExitCode.OK,
    Conclusion.FAILED: ExitCode.CHECK_FAILED,
    Conclusion.INCONCLUSIVE: ExitCode.INCONCLUSIVE,
}
assert set(_CODES) == set(Conclusion)


def exit_code(result: FrontendResult, report: VerifyReport | None) -> ExitCode:
    """The exit code of ``dca check`` for what the front end and the verifier found."""
    if not result.ok:
        return ExitCode.SPEC_ERRORS
    return ExitCode.OK if report is None else _CODES[report.conclusion]


def run_check(
    args: argparse.Namespace, outcome: Outcome, out: TextIO | None = None, verifier: Verifier | None = None
) -> int:
    """``dca check SPEC``: front end, then checks (``verifier``, default :func:`verify`), then
    the report; the exit code."""
    out = out or sys.stdout
    if getattr(args, "term", None):
        if args.spec:
            sys.stderr.write("error: give either a SPEC or --term, not both\n")
            return outcome.settle(ExitCode.SPEC_ERRORS)
        args.spec = args.term
    if not args.spec:
        # A usage error, as argparse reports a missing argument (SystemExit passes the guard).
        sys.stderr.write("error: the following arguments are required: spec (a .dca file, or --term TERM)\n")
        raise SystemExit(int(ExitCode.SPEC_ERRORS))
    try:
        behaviours = behaviours_of(args)
        result = load_operand(args.spec, behaviours) if is_term(args.spec) else load_spec(args.spec)
    except BehaviourError as e:
        sys.stderr.write(f"{e}\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if getattr(args, "controllers", None) and result.model is not None:
        from dcagen.config import ConfigError

        try:
            extra = parameter_diagnostics(
                result.model,
                args.controllers,
                getattr(args, "config_db", None),
                getattr(args, "config_key", None),
            )
        except ConfigError as e:
            sys.stderr.write(f"error: {e}\n")
            return outcome.settle(ExitCode.SPEC_ERRORS)
        result = replace(result, diagnostics=(*result.diagnostics, *extra))
    report: VerifyReport | None = None
    too_large: ExportTooLarge | None = None
    if result.model is not None:
        report = (verifier or verify)(result.model, args)
        try:
            write_exports(result.model, report, args)
        except ExportError as e:
            sys.stderr.write(f"error: {e}\n")
            return outcome.settle(ExitCode.SPEC_ERRORS)
        except ExportTooLarge as e:
            # The verdicts are still reported; the exit code says what was not exported.
            too_large = e
    if getattr(args, "sarif", None):
        try:
            write_sarif(args.sarif, sarif_log(args.spec, result, report, version()))
        except OSError as e:
            sys.stderr.write(f"error: cannot write the SARIF file `{args.sarif}`: {e.strerror or e}\n")
            return outcome.settle(ExitCode.SPEC_ERRORS)
    code = exit_code(result, report)
    if too_large is not None:
        for line in too_large.lines:
            sys.stderr.write(f"error: {line}\n")
        if code is ExitCode.OK:
            code = ExitCode.INCONCLUSIVE
    code = outcome.settle(code)
    if args.json:
        obj: dict[str, Any] = {
            "version": JSON_VERSION,
            "spec": args.spec,
            "ok": code is ExitCode.OK,
            "complete": True,
            "diagnostics": [d.to_json() for d in result.diagnostics],
            "checks": [],
        }
        if report is not None:
            obj.update(report_json(report))
        out.write(json.dumps(obj, indent=2) + "\n")
        return code
    color = use_color(out, args.color)
    for d in result.diagnostics:
        out.write(render(d, result.source, color=color) + "\n\n")
    out.write(f"{args.spec}: {summary_line(result.diagnostics)}\n")
    if result.model is not None:
        for line in model_summary(result.model):
            out.write(f"  {line}\n")
        if report is not None and report.results and any(report.results.values()):
            out.write(render_report(report, result.model, color=color) + "\n")
    return code


COMMAND = Subcommand(
    "check",
    "check a spec: diagnostics, then the verifier's checks",
    configure,
    run_check,
    (
        ExitCode.OK,
        ExitCode.CHECK_FAILED,
        ExitCode.SPEC_ERRORS,
        ExitCode.INTERNAL,
        ExitCode.INCONCLUSIVE,
        ExitCode.INTERRUPTED,
    ),
)
