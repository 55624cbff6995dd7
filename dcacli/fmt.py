"""``dca fmt FILE...``: print, check (``--check``) or rewrite (``-i``) specs in canonical form.

The canonical form is :func:`semantics.formatting.format_source`: the printer's layout with
every comment of the file kept next to the code it belongs to. Exit codes: 0 done (or every
file canonical), 1 a file is not canonical, 2 a file cannot be read or does not parse.
"""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.options import add_color, use_color
from dcacli.registry import Subcommand
from semantics.diagnostics import render
from semantics.formatting import format_source
from semantics.parse import read_source

__all__ = ["COMMAND", "run_fmt"]


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help=".dca files to format")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--check", action="store_true", help="do not write; exit 1 and name the files that are not canonical"
    )
    mode.add_argument("-i", "--in-place", action="store_true", help="rewrite the files in canonical form")
    add_color(parser, "colour the diagnostics")


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def run_fmt(args: argparse.Namespace, outcome: Outcome, out: TextIO | None = None) -> int:
    """``dca fmt FILE...``: print (or check, or rewrite) the canonical form of each file."""
    out = out or sys.stdout
    not_canonical: list[str] = []
    for path in args.files:
        text, diags = read_source(path)
        canonical = None
        if text is not None:
            canonical, diags = format_source(text, path)
        if text is None or canonical is None:
            color = use_color(sys.stderr, args.color)
            for d in diags:
                sys.stderr.write(render(d, {path: text or ""}.get, color=color) + "\n\n")
            outcome.settle(max(outcome.code, ExitCode.SPEC_ERRORS))
            continue
        if args.check:
            if canonical != text:
                not_canonical.append(path)
                outcome.settle(max(outcome.code, ExitCode.CHECK_FAILED))
        elif args.in_place:
            if canonical != text:
                with open(path, "w", encoding="utf-8") as f:
                    f.write(canonical)
                out.write(f"reformatted {path}\n")
        else:
            out.write(canonical)
    if not_canonical:
        for path in not_canonical:
            out.write(f"would reformat {path}\n")
        out.write(f"{_plural(len(not_canonical), 'file')} not in canonical form (run `dca fmt -i`)\n")
    return outcome.code


COMMAND = Subcommand(
    "fmt", "print specs in canonical form (--check for CI, -i to rewrite)", configure, run_fmt
)
