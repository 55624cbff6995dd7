"""The entry points: ``dca`` (every subcommand), ``dca-check`` and ``dca-gen``.

:data:`SUBCOMMANDS` is the registry ``dca`` dispatches through, in the order
``dca --help`` lists them. ``dca-check`` and ``dca-gen`` are ``dca check`` and ``dca
gen`` under their own names: the same arguments, the same function, the same guard
(:func:`dcacli.guard.guarded`). Every parser ends its ``--help`` with the exit codes;
usage errors exit 2 (argparse's ``SystemExit``, which the guard lets through).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence

from dcacli import check, config, equiv, executer, fmt, gen, keys, prove, run, show, sim
from dcacli.guard import guarded
from dcacli.lsp import command as lsp_command
from dcacli.options import new_parser
from dcacli.registry import Subcommand
from dcacli.studio import command as studio_command

__all__ = ["SUBCOMMANDS", "build_dca_parser", "check_main", "dca_main", "gen_main", "main", "script_main"]

#: name -> command, in the order ``dca --help`` lists them.
SUBCOMMANDS: Mapping[str, Subcommand] = {
    cmd.name: cmd
    for cmd in (
        check.COMMAND,
        fmt.COMMAND,
        gen.COMMAND,
        run.COMMAND,
        equiv.EQUIV,
        equiv.REFINES,
        equiv.MINIMISE,
        show.COMMAND,
        sim.COMMAND,
        prove.COMMAND,
        studio_command.COMMAND,
        executer.COMMAND,
        keys.COMMAND,
        config.COMMAND,
        lsp_command.COMMAND,
    )
}


def build_dca_parser(commands: Mapping[str, Subcommand] = SUBCOMMANDS) -> argparse.ArgumentParser:
    """The parser of ``dca``: one subparser per command."""
    parser = new_parser(
        "dca",
        "The DCA toolkit: check, format, generate and run DCA specs.",
        sorted({c for cmd in commands.values() for c in cmd.codes}),
        with_version=True,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for cmd in commands.values():
        p = sub.add_parser(cmd.name, help=cmd.help)
        new_parser(f"dca {cmd.name}", cmd.help, cmd.codes, parser=p)
        cmd.configure(p)
        p.set_defaults(_command=cmd)
    return parser


def dca_main(argv: Sequence[str] | None = None, commands: Mapping[str, Subcommand] = SUBCOMMANDS) -> int:
    """``dca COMMAND ARGS...``; returns the exit code (usage errors raise ``SystemExit(2)``)."""
    args = build_dca_parser(commands).parse_args(argv)
    cmd: Subcommand = args._command
    return guarded(lambda outcome: cmd.run(args, outcome))


def script_main(name: str, prog: str, argv: Sequence[str] | None = None) -> int:
    """The console script ``prog``: ``dca NAME`` under its own name, with ``--version``."""
    cmd = SUBCOMMANDS[name]
    parser = new_parser(prog, cmd.help, cmd.codes, with_version=True)
    cmd.configure(parser)
    args = parser.parse_args(argv)
    return guarded(lambda outcome: cmd.run(args, outcome))


def check_main(argv: Sequence[str] | None = None) -> int:
    """``dca-check`` (the same as ``dca check``)."""
    return script_main("check", "dca-check", argv)


def gen_main(argv: Sequence[str] | None = None) -> int:
    """``dca-gen`` (the same as ``dca gen``)."""
    return script_main("gen", "dca-gen", argv)


def main() -> None:
    """``python -m dcacli``: the ``dca`` command."""
    sys.exit(dca_main())
