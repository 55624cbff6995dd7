"""Registers ``dca gen`` and ``dca run`` with the ``dca`` command (see :mod:`dcaverify.cli`)."""

from __future__ import annotations

from dcagen.cli import add_gen_arguments, add_run_arguments, run_gen, run_run
from dcaverify.cli import Subcommand, register

register(
    Subcommand("gen", "generate supervisors from a verified spec (as dca-gen)", add_gen_arguments, run_gen)
)
register(
    Subcommand("run", "run a spec on the embedded runtime with your controllers", add_run_arguments, run_run)
)
