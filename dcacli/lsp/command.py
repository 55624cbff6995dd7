"""``dca lsp``: the language server on stdin and stdout (see :mod:`dcacli.lsp.server`).

The server needs pygls (``pip install 'dca-toolkit[lsp]'``); without it the command says so
and exits 2. It returns 0 when the client ends the session (``shutdown``, then ``exit``).
"""

from __future__ import annotations

import argparse
import sys

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.options import add_max_states
from dcacli.registry import Subcommand

__all__ = ["COMMAND", "run_lsp"]


def configure(parser: argparse.ArgumentParser) -> None:
    add_max_states(parser, 1_000_000, "explore at most N states per root when the checks run on save")


def run_lsp(args: argparse.Namespace, outcome: Outcome) -> int:
    """Serve until the client exits; 2 when pygls is not installed."""
    try:
        from dcacli.lsp.server import serve
    except ImportError as e:
        sys.stderr.write(
            f"error: the language server needs pygls ({e}); install it with "
            "`pip install 'dca-toolkit[lsp]'`\n"
        )
        return outcome.settle(ExitCode.SPEC_ERRORS)
    serve(args.max_states)
    return outcome.settle(ExitCode.OK)


COMMAND = Subcommand(
    "lsp",
    "run the language server on stdin/stdout (for editors)",
    configure,
    run_lsp,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
