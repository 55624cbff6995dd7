"""Registers ``dca gen`` and ``dca run`` with the ``dca`` command (see :mod:`dcaverify.cli`)."""

from __future__ import annotations

import argparse

from dcagen.cli import add_gen_arguments, add_run_arguments, run_gen, run_run
from dcaverify.cli import Subcommand, register

register(
    Subcommand("gen", "generate supervisors from a verified spec (as dca-gen)", add_gen_arguments, run_gen)
)
register(
    Subcommand("run", "run a spec on the embedded runtime with your controllers", add_run_arguments, run_run)
)


def _configure_executer(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="see `dca executer --help`")


def _executer(argv: list[str]) -> int:
    from dcagen.dist.executer import executer_main

    return executer_main(argv)


def _run_executer(args: argparse.Namespace) -> int:
    return _executer(list(args.argv))


register(
    Subcommand(
        "executer",
        "per-host daemon that starts supervisors and controllers on authenticated requests (Zenoh)",
        _configure_executer,
        _run_executer,
        passthrough=_executer,
    )
)
