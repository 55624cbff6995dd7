"""``dca fmt FILE...``: print, check (``--check``) or rewrite (``-i``) specs in canonical form.

The canonical form (:func:`semantics.printer.format_spec`) keeps no comments, so ``-i``
refuses to rewrite a file that has some unless ``--drop-comments`` is given. Exit codes:
0 done (or every file canonical), 1 a file is not canonical or was not rewritten, 2 a
file does not parse.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.options import add_color, use_color
from dcacli.registry import Subcommand
from semantics import printer
from semantics.diagnostics import render
from semantics.parse import parse_file

__all__ = ["COMMAND", "has_comments", "run_fmt"]


def configure(parser: argparse.ArgumentParser) -> None:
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
    add_color(parser, "colour the diagnostics")


_TOKENS_WITH_SLASHES = re.compile(r'"(?:[^"\\\n]|\\.)*"|//|/\*')


def has_comments(text: str) -> bool:
    """Does ``text`` contain a ``//`` or ``/* */`` comment (outside string literals)?"""
    return any(m.group(0) in ("//", "/*") for m in _TOKENS_WITH_SLASHES.finditer(text))


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def run_fmt(args: argparse.Namespace, outcome: Outcome, out: TextIO | None = None) -> int:
    """``dca fmt FILE...``: print (or check, or rewrite) the canonical form of each file."""
    out = out or sys.stdout
    not_canonical: list[str] = []
    for path in args.files:
        spec, diags, text = parse_file(path)
        if spec is None or text is None:
            color = use_color(sys.stderr, args.color)
            for d in diags:
                sys.stderr.write(render(d, {path: text or ""}.get, color=color) + "\n\n")
            outcome.settle(max(outcome.code, ExitCode.SPEC_ERRORS))
            continue
        canonical = printer.format_spec(spec)
        if args.check:
            if canonical != text:
                not_canonical.append(path)
                outcome.settle(max(outcome.code, ExitCode.CHECK_FAILED))
        elif args.in_place:
            if canonical != text and has_comments(text) and not args.drop_comments:
                sys.stderr.write(
                    f"{path}: not rewritten: it has comments, and the canonical form keeps none "
                    "(pass --drop-comments to rewrite it anyway)\n"
                )
                outcome.settle(max(outcome.code, ExitCode.CHECK_FAILED))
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
    return outcome.code


COMMAND = Subcommand(
    "fmt", "print specs in canonical form (--check for CI, -i to rewrite)", configure, run_fmt
)
