"""``dca executer --host NAME --deploy FILE``: the per-host daemon of distributed runs.

It serves signed requests to start supervisors and controllers (:mod:`dcagen.dist.executer`)
until SIGTERM or SIGINT: exit 0, or 2 for bad input (a deployment file that cannot be
read, has no key, or does not name the host).
"""

from __future__ import annotations

import argparse

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.registry import Subcommand

__all__ = ["COMMAND"]


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", required=True, help="this host's name in the deployment file")
    p.add_argument("--deploy", required=True, help="the deployment file (deploy.toml)")
    p.add_argument("--log-dir", default=None, help="where node logs go (default: a temp directory)")
    p.add_argument("-v", "--verbose", action="store_true", help="log every request")


def run_executer(args: argparse.Namespace, outcome: Outcome) -> int:
    # Imported here: zenoh (the `dist` extra) is needed only by distributed runs.
    from dcagen.dist.executer import serve

    return outcome.settle(ExitCode(serve(args.deploy, args.host, log_dir=args.log_dir, verbose=args.verbose)))


COMMAND = Subcommand(
    "executer",
    "per-host daemon that starts supervisors and controllers on authenticated requests (Zenoh)",
    configure,
    run_executer,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
