"""Registers the verifier's own ``dca`` subcommands beyond ``check`` and ``fmt``: ``dca equiv``."""

from __future__ import annotations

import argparse

from dcaverify.cli import Subcommand, register


def _configure_equiv(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="see `dca equiv --help`")


def _equiv(argv: list[str]) -> int:
    from dcaverify.equiv import equiv_main

    return equiv_main(argv)


def _run_equiv(args: argparse.Namespace) -> int:
    return _equiv(list(args.argv))


register(
    Subcommand(
        "equiv",
        "compare two LTSs (.aut files) or two inline terms modulo strong/branching bisimulation",
        _configure_equiv,
        _run_equiv,
        passthrough=_equiv,
    )
)


def _minimise(argv: list[str]) -> int:
    from dcaverify.equiv import minimise_main

    return minimise_main(argv)


def _run_minimise(args: argparse.Namespace) -> int:
    return _minimise(list(args.argv))


register(
    Subcommand(
        "minimise",
        "minimise an LTS (.aut or .dca) modulo strong/branching/divergence-preserving bisimulation",
        _configure_equiv,
        _run_minimise,
        passthrough=_minimise,
    )
)
