"""What a command is: a :class:`Subcommand` of ``dca``, and also a console script.

Each command module defines one ``Subcommand`` (its name, one line of help, the exit
codes it returns, how to add its arguments, what to run). :mod:`dcacli.main` lists them
in :data:`~dcacli.main.SUBCOMMANDS`; ``dca NAME ARGS`` and the console script of the same
command (``dca-check``, ``dca-gen``) parse the same arguments and run the same function
under the same guard.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome

__all__ = ["Subcommand"]


@dataclass(frozen=True)
class Subcommand:
    """A command: ``configure`` adds its arguments, ``run`` returns its exit code (settling
    it on the :class:`~dcacli.guard.Outcome` before writing a report)."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Outcome], int]
    #: The exit codes the command returns, listed in its ``--help``.
    codes: tuple[ExitCode, ...] = (
        ExitCode.OK,
        ExitCode.CHECK_FAILED,
        ExitCode.SPEC_ERRORS,
        ExitCode.INTERNAL,
        ExitCode.INTERRUPTED,
    )
