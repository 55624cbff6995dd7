"""Command-line tools: ``dca-check`` and ``dca`` (``dca check``, ``dca fmt``, ...).

``dca`` dispatches through :data:`SUBCOMMANDS`, a registry of :class:`Subcommand`
entries (name, help, how to add its arguments, what to run). Another part of the
toolkit adds a command with :func:`register`::

    register(Subcommand("gen", "generate supervisors", add_gen_arguments, run_gen))

Exit codes (all commands): 0 clean (warnings allowed), 1 a check or a ``--check``
failed, 2 the spec has errors (or the command line is wrong), 3 an internal error
(a bug: the message asks for a report; no traceback is printed unless ``DCA_DEBUG`` is
set).

``dca-check SPEC`` prints the diagnostics like a compiler, a summary line, and a
short description of the model when it is clean. ``--json`` prints exactly one JSON
object (schema below). The verifier plugs its checks into :func:`run_checks`.

JSON schema (version 1)::

    {"version": 1, "spec": PATH, "ok": BOOL,
     "diagnostics": [{"severity", "code", "message", "file", "line", "column",
                      "end_line", "end_column", "hint"}],
     "checks": [...]}            # filled by the verifier (see run_checks)
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import re
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from semantics.diagnostics import Diagnostic, render, sort_key
from semantics.frontend import FrontendResult, load_file
from semantics.model import Kind, Model

__all__ = [
    "EXIT_CHECK_FAILED",
    "EXIT_INTERNAL",
    "EXIT_OK",
    "EXIT_SPEC_ERRORS",
    "SUBCOMMANDS",
    "Subcommand",
    "check_main",
    "dca_main",
    "register",
    "run_checks",
]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_SPEC_ERRORS = 2
EXIT_INTERNAL = 3

JSON_VERSION = 1

BUG_REPORT = (
    "this is a bug in the DCA toolkit, not in your spec; please report it with the spec "
    "and this message (set DCA_DEBUG=1 to see the traceback)"
)


# ====================================================================== the subcommand registry
@dataclass(frozen=True)
class Subcommand:
    """A ``dca`` subcommand: ``configure`` adds its arguments, ``run`` returns the exit code."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    #: A command with its own argument parser: ``dca NAME ARGS...`` calls ``passthrough(ARGS)``.
    passthrough: Callable[[list[str]], int] | None = None


#: name -> subcommand, in the order ``dca --help`` lists them.
SUBCOMMANDS: dict[str, Subcommand] = {}


def register(cmd: Subcommand) -> Subcommand:
    """Add (or replace) a ``dca`` subcommand."""
    SUBCOMMANDS[cmd.name] = cmd
    return cmd


#: Modules that register more subcommands when imported (``dca gen``, ``dca run``, ...).
#: A module that is not there (yet) is skipped.
PLUGIN_MODULES: tuple[str, ...] = ("dcaverify.commands", "dcagen.commands")


def _load_plugins() -> None:
    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as e:
            if e.name is None or not mod.startswith(e.name):
                raise


# ====================================================================== output helpers
def _use_color(stream: TextIO, choice: str) -> bool:
    if choice == "always":
        return True
    if choice == "never" or os.environ.get("NO_COLOR"):
        return False
    return bool(getattr(stream, "isatty", lambda: False)())


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def summary_line(diags: Sequence[Diagnostic]) -> str:
    """``"2 errors, 1 warning"`` (``"no errors"`` when there are none)."""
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
        lines.append(f"runs forever (intended): {', '.join(sorted(model.runs_forever))}")
    return lines


def print_diagnostics(result: FrontendResult, out: TextIO, color: bool) -> None:
    for d in result.diagnostics:
        out.write(render(d, result.source, color=color) + "\n\n")


# ====================================================================== checks (extension point)
def add_check_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``dca-check`` / ``dca check``.

    EXTENSION POINT: the verifier adds its own options (``--aut``, ``--dot``, ...) by
    defining ``add_arguments(parser)`` in :data:`CHECKS_MODULE`.
    """
    parser.add_argument("spec", help="the .dca file to check")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    parser.add_argument(
        "--color",
        choices=("auto", "always", "never"),
        default="auto",
        help="colour the diagnostics (default: only on a terminal)",
    )
    mod = _checks_module()
    if mod is not None and hasattr(mod, "add_arguments"):
        mod.add_arguments(parser)


#: The module that provides the verifier's checks, if it exists:
#: ``run_checks(model, args) -> list[dict]`` and optionally ``add_arguments(parser)``
#: and ``render_checks(checks, model, args) -> str`` (the human-readable report).
CHECKS_MODULE = "dcaverify.checks"


def _checks_module() -> Any:
    try:
        return importlib.import_module(CHECKS_MODULE)
    except ModuleNotFoundError as e:
        if e.name is not None and CHECKS_MODULE.startswith(e.name):
            return None
        raise


def run_checks(model: Model, args: argparse.Namespace) -> list[dict[str, Any]]:
    """Run the verifier's checks on a model without errors.

    EXTENSION POINT: returns ``[]`` until :data:`CHECKS_MODULE` exists; then its
    ``run_checks(model, args)`` gives the ``"checks"`` entries of the JSON report,
    each ``{"check", "status": "pass"|"fail"|"warn", "subject", "message", "trace", "spans"}``.
    A check with status ``"fail"`` makes the exit code 1.
    """
    mod = _checks_module()
    if mod is None or not hasattr(mod, "run_checks"):
        return []
    checks: list[dict[str, Any]] = mod.run_checks(model, args)
    return checks


def _render_checks(checks: list[dict[str, Any]], model: Model, args: argparse.Namespace) -> str:
    mod = _checks_module()
    if mod is not None and hasattr(mod, "render_checks"):
        return str(mod.render_checks(checks, model, args))
    lines = []
    for c in checks:
        status, check = c.get("status", "?"), c.get("check", "?")
        lines.append(f"{status:5} {check}: {c.get('subject', '')} {c.get('message', '')}")
    return "\n".join(lines)


def run_check(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``dca-check SPEC``: front end, then checks; the exit code."""
    out = out or sys.stdout
    result = load_file(args.spec)
    checks: list[dict[str, Any]] = []
    extra: dict[str, Any] = {}
    mod = _checks_module()
    if result.model is not None and mod is not None and hasattr(mod, "model_diagnostics"):
        more = mod.model_diagnostics(result.model)
        if more:
            diags = tuple(sorted((*result.diagnostics, *more), key=sort_key))
            model = None if any(d.is_error for d in more) else result.model
            result = FrontendResult(model=model, diagnostics=diags, sources=result.sources)
    if result.model is not None:
        checks = run_checks(result.model, args)
        if mod is not None and hasattr(mod, "json_extra"):
            extra = mod.json_extra(result.model)
    failed = any(c.get("status") == "fail" for c in checks)
    if args.json:
        obj: dict[str, Any] = {
            "version": JSON_VERSION,
            "spec": args.spec,
            "ok": result.ok and not failed,
            "diagnostics": [d.to_json() for d in result.diagnostics],
            "checks": checks,
            **extra,
        }
        out.write(json.dumps(obj, indent=2) + "\n")
    else:
        print_diagnostics(result, out, _use_color(out, args.color))
        out.write(f"{args.spec}: {summary_line(result.diagnostics)}\n")
        if result.model is not None:
            for line in model_summary(result.model):
                out.write(f"  {line}\n")
            if checks:
                out.write(_render_checks(checks, result.model, args) + "\n")
    if not result.ok:
        return EXIT_SPEC_ERRORS
    return EXIT_CHECK_FAILED if failed else EXIT_OK


# ====================================================================== dca fmt
def _configure_fmt(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help=".dca files to format")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--check", action="store_true", help="do not write; exit 1 and name the files that are not canonical"
    )
    mode.add_argument("-i", "--in-place", action="store_true", help="rewrite the files in canonical form")
    parser.add_argument(
        "--drop-comments",
        action="store_true",
        help="let -i rewrite files that have comments (the canonical form has none: they are lost)",
    )
    parser.add_argument("--color", choices=("auto", "always", "never"), default="auto")


_TOKENS_WITH_SLASHES = re.compile(r'"(?:[^"\\\n]|\\.)*"|//|/\*')


def has_comments(text: str) -> bool:
    """Does ``text`` contain a ``//`` or ``/* */`` comment (outside string literals)?"""
    return any(m.group(0) in ("//", "/*") for m in _TOKENS_WITH_SLASHES.finditer(text))


def run_fmt(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``dca fmt FILE...``: print (or check, or rewrite) the canonical form of each file."""
    from semantics import parse as _parse
    from semantics import printer

    out = out or sys.stdout
    status = EXIT_OK
    not_canonical: list[str] = []
    for path in args.files:
        spec, diags, text = _parse.parse_file(path)
        if spec is None or text is None:
            color = _use_color(sys.stderr, args.color)
            for d in diags:
                sys.stderr.write(render(d, {path: text or ""}.get, color=color) + "\n\n")
            status = max(status, EXIT_SPEC_ERRORS)
            continue
        canonical = printer.format_spec(spec)
        if args.check:
            if canonical != text:
                not_canonical.append(path)
        elif args.in_place:
            if canonical != text and has_comments(text) and not args.drop_comments:
                sys.stderr.write(
                    f"{path}: not rewritten: it has comments, and the canonical form keeps none "
                    "(pass --drop-comments to rewrite it anyway)\n"
                )
                status = max(status, EXIT_CHECK_FAILED)
            elif canonical != text:
                with open(path, "w", encoding="utf-8") as f:
                    f.write(canonical)
                out.write(f"reformatted {path}\n")
        else:
            out.write(canonical)
    if not_canonical:
        for path in not_canonical:
            out.write(f"would reformat {path}\n")
        out.write(f"{_plural(len(not_canonical), 'file')} not in canonical form (run `dca fmt -i`)\n")
        status = max(status, EXIT_CHECK_FAILED)
    return status


register(
    Subcommand(
        "check", "check a spec: diagnostics, then the verifier's checks", add_check_arguments, run_check
    )
)
register(
    Subcommand(
        "fmt", "print specs in canonical form (--check for CI, -i to rewrite)", _configure_fmt, run_fmt
    )
)


# ====================================================================== entry points
def _guarded(body: Callable[[], int]) -> int:
    """Run ``body``; turn any unexpected exception into exit code 3 with a bug-report message."""
    try:
        return body()
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except BrokenPipeError:
        # The reader went away (`dca-check x | head`): not an error of ours.
        try:
            sys.stdout = open(os.devnull, "w")  # silence the flush at exit
        except OSError:
            pass
        return EXIT_OK
    except SystemExit:
        raise
    except BaseException as e:  # the catch-all is the point
        if os.environ.get("DCA_DEBUG"):
            traceback.print_exc()
        sys.stderr.write(f"internal error: {type(e).__name__}: {e}\n{BUG_REPORT}\n")
        return EXIT_INTERNAL


class _Parser(argparse.ArgumentParser):
    """argparse with exit code 2 for usage errors (its default too) and no traceback ever."""


def build_dca_parser() -> argparse.ArgumentParser:
    _load_plugins()
    parser = _Parser(prog="dca", description="The DCA toolkit: check, format, generate and run DCA specs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for cmd in SUBCOMMANDS.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        cmd.configure(p)
        p.set_defaults(_run=cmd.run)
    return parser


def dca_main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``dca``."""

    def body() -> int:
        args_list = list(sys.argv[1:] if argv is None else argv)
        if args_list:
            _load_plugins()
            cmd = SUBCOMMANDS.get(args_list[0])
            if cmd is not None and cmd.passthrough is not None:
                return cmd.passthrough(args_list[1:])
        args = build_dca_parser().parse_args(args_list)
        code: int = args._run(args)
        return code

    return _guarded(body)


def check_main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``dca-check`` (the same as ``dca check``)."""

    def body() -> int:
        parser = _Parser(prog="dca-check", description=SUBCOMMANDS["check"].help)
        add_check_arguments(parser)
        return run_check(parser.parse_args(argv))

    return _guarded(body)


def main() -> None:
    """``python -m dcaverify``: the ``dca`` command."""
    sys.exit(dca_main())
