"""``dca show TERM|SPEC``: how a term is read — its parse tree and its fully bracketed form.

For an inline term (``dca show 'a , b ; c # d'``) it prints the term as written, the
fully bracketed form (every operator's operands in parentheses, so the grouping is
plain: ``a , (b ; (c # d))``), and the parse tree, one node a line, each operator with
its name from :data:`semantics.operators.OPERATORS` and each name with the behaviour its
suffix gives. For a spec file it does the same for the event actions of every process
(the spec is only parsed, so a spec that does not elaborate can still be shown).
``--precedence`` prints the precedence table, read from the same operator table.

Exit codes: 0 shown, 2 bad input (a syntax error, located).
"""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.operand import is_term, suffix_help
from dcacli.registry import Subcommand
from semantics.diagnostics import render
from semantics.inline import Controller, parse_inline
from semantics.oneline import format_term, leaf_text, walk
from semantics.operators import OPERATORS, Assoc, Op
from semantics.parse import parse_file, parse_term
from semantics.syntax import BinOp, EventActionsSection, ProcessDecl, Ref, Term, Termination

__all__ = ["COMMAND", "bracketed", "precedence_table", "tree_lines"]


def bracketed(term: Term) -> str:
    """``term`` on one line with every operand that is itself an operation in parentheses."""

    def pieces(t: Term) -> list[object]:
        if isinstance(t, Ref):
            return [leaf_text(t)]
        out: list[object] = []
        for side in (t.left, t.right):
            if out:
                out.append(f" {t.op.symbol} ")
            out += ["(", side, ")"] if isinstance(side, BinOp) else [side]
        return out

    return walk(term, pieces)  # type: ignore[arg-type]


def _behaviour(c: Controller) -> str:
    words = {
        Termination.TERMINATES: "terminates",
        Termination.MAY_TERMINATE: "may terminate",
        Termination.RUNS_FOREVER: "runs forever",
    }
    parts = [words[c.termination]]
    if c.may_fail:
        parts.append("may fail")
    parts += [f"needs {p}" for p in c.needs]
    parts += [f"feeds {p}" for p in c.feeds]
    return ", ".join(parts)


def tree_lines(term: Term, controllers: dict[str, Controller] | None = None) -> list[str]:
    """The parse tree, one node a line, drawn with box characters (iterative: terms may be
    deep). Operators show their symbol, name and grouping; names their behaviour if known."""
    lines: list[str] = []
    stack: list[tuple[Term, str, str]] = [(term, "", "")]
    while stack:
        t, lead, rest = stack.pop()
        if isinstance(t, Ref):
            what = ""
            if controllers is not None and t.name.name in controllers:
                what = f"   ({_behaviour(controllers[t.name.name])})"
            lines.append(f"{lead}{leaf_text(t)}{what}")
            continue
        row = OPERATORS[t.op]
        lines.append(f"{lead}{row.symbol}   {row.name}   ({t.span.line}:{t.span.column})")
        stack.append((t.right, rest + "└── ", rest + "    "))
        stack.append((t.left, rest + "├── ", rest + "│   "))
    return lines


def precedence_table() -> list[str]:
    """The precedence table, loosest first, from :data:`semantics.operators.OPERATORS`."""
    top = max(r.precedence for r in OPERATORS.values())
    rows: list[tuple[str, str, str, str]] = []
    for op in Op:
        r = OPERATORS[op]
        s = r.symbol
        grouped = f"(a {s} b) {s} c" if r.assoc is Assoc.LEFT else f"a {s} (b {s} c)"
        note = " (loosest)" if r.precedence == 0 else " (tightest)" if r.precedence == top else ""
        rows.append((str(r.precedence), s, r.name + note, f"{r.assoc.value}: a {s} b {s} c is {grouped}"))
    head = ("level", "operator", "name", "grouping of a chain")
    widths = [max(len(x[i]) for x in (head, *rows)) for i in range(3)]
    lines = [
        f"{a:>{widths[0]}}  {b:<{widths[1]}}  {c:<{widths[2]}}  {d}".rstrip() for a, b, c, d in (head, *rows)
    ]
    # One operator of each level, loosest first, read by the parser itself.
    levels = sorted({r.precedence: r.symbol for r in reversed(OPERATORS.values())}.items())
    names = "abcdefgh"
    chain = " ".join(f"{names[i]} {sym}" for i, (_lvl, sym) in enumerate(levels)) + f" {names[len(levels)]}"
    parsed, _ = parse_term(chain)
    if parsed is not None:
        lines.append(f"higher levels bind tighter: {chain}  is  {bracketed(parsed)}")
    return lines


def _show(term: Term, written: str | None, controllers: dict[str, Controller] | None, out: TextIO) -> None:
    if written is not None:
        print(f"term:            {written}", file=out)
    print(f"canonical:       {format_term(term)}", file=out)
    print(f"fully bracketed: {bracketed(term)}", file=out)
    print("parse tree:", file=out)
    for line in tree_lines(term, controllers):
        print(f"  {line}", file=out)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "operand", metavar="TERM|SPEC", nargs="?", help="an inline term (e.g. 'a , b ; c') or a .dca file"
    )
    p.add_argument("--precedence", action="store_true", help="print the operators' precedence table")
    p.epilog = (
        "examples: dca show 'a , b ; c # d'\n          dca show --precedence\n\n"
        + suffix_help()
        + "\n\n"
        + (p.epilog or "")
    )


def run(args: argparse.Namespace, outcome: Outcome) -> int:
    out = sys.stdout
    if args.precedence:
        for line in precedence_table():
            print(line, file=out)
        if args.operand is None:
            return outcome.settle(ExitCode.OK)
        print(file=out)
    if args.operand is None:
        print("error: give a term or a spec to show, or --precedence", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if is_term(args.operand):
        inline, diags = parse_inline(args.operand)
        if inline is None:
            for d in diags:
                print(render(d, lambda _f: args.operand), file=sys.stderr)
            return outcome.settle(ExitCode.SPEC_ERRORS)
        _show(inline.term, args.operand, {c.name: c for c in inline.controllers}, out)
        return outcome.settle(ExitCode.OK)
    spec, diags, text = parse_file(args.operand)
    if spec is None:
        for d in diags:
            print(render(d, lambda _f: text), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    shown = 0
    for item in spec.items:
        if not isinstance(item, ProcessDecl):
            continue
        for section in item.sections:
            if isinstance(section, EventActionsSection) and section.term is not None:
                if shown:
                    print(file=out)
                print(f"process {item.name.name} ({args.operand}:{section.term.span.line}):", file=out)
                _show(section.term, None, None, out)
                shown += 1
    if not shown:
        print(f"{args.operand}: no process has event actions", file=out)
    return outcome.settle(ExitCode.OK)


COMMAND = Subcommand(
    "show",
    "show how a term is read: its parse tree, its fully bracketed form, the precedence table",
    configure,
    run,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
