"""``dca executer --host NAME --deploy FILE``: the per-host daemon of distributed runs.

It serves signed requests to start supervisors and controllers (:mod:`dcagen.dist.executer`)
from the directories this host's configuration allows (``--config``, ``--allow-specs``,
``--allow-controllers``; :mod:`dcagen.dist.policy`) until SIGTERM or SIGINT: exit 0, or
2 for bad input (a deployment file that cannot be read or does not name the host, a
missing or loosely protected key, a wrong host configuration).
"""

from __future__ import annotations

import argparse

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.registry import Subcommand
from dcagen.dist.policy import add_executer_arguments

__all__ = ["COMMAND"]


def configure(p: argparse.ArgumentParser) -> None:
    add_executer_arguments(p)


def run_executer(args: argparse.Namespace, outcome: Outcome) -> int:
    # Imported here: zenoh (the `dist` extra) is needed only by distributed runs.
    from dcagen.dist.executer import serve

    return outcome.settle(ExitCode(serve(args)))


COMMAND = Subcommand(
    "executer",
    "per-host daemon that starts supervisors and controllers on authenticated requests (Zenoh)",
    configure,
    run_executer,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
