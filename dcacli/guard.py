"""The one guard around every command: how exceptions become exit codes.

:func:`guarded` runs a command's body with an :class:`Outcome`, the exit code the command
has settled on so far (a command settles it *before* it writes its report, so that a
reader that goes away cannot change it):

* ``KeyboardInterrupt`` -> :attr:`~dcacli.exitcodes.ExitCode.INTERRUPTED` (130);
* ``BrokenPipeError`` (``dca-check spec.dca | head -1``) -> the settled exit code, with
  stdout pointed at ``os.devnull`` so that the flush at exit raises nothing more (as the
  Python documentation of ``SIGPIPE`` advises);
* ``SystemExit`` (argparse's usage errors and ``--help``) passes through;
* any other exception -> :attr:`~dcacli.exitcodes.ExitCode.INTERNAL` (3) with a message
  that says it is a bug; the traceback only with ``DCA_DEBUG`` set.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable

from dcacli.exitcodes import ExitCode

__all__ = ["BUG_REPORT", "Outcome", "guarded"]

BUG_REPORT = (
    "this is a bug in the DCA toolkit, not in your spec; please report it with the spec "
    "and this message (set DCA_DEBUG=1 to see the traceback)"
)


class Outcome:
    """The exit code a running command has settled on (explicit, per-call state)."""

    def __init__(self) -> None:
        self.code = ExitCode.OK

    def settle(self, code: ExitCode) -> ExitCode:
        """Record ``code`` as the command's result and return it."""
        self.code = code
        return code


def _silence_stdout() -> None:
    """Point stdout at ``os.devnull``: the reader has gone, and Python flushes it at exit."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        fd = -1
    try:
        if fd >= 0:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, fd)
            os.close(devnull)
        else:  # a stream without a descriptor (tests capture stdout this way)
            sys.stdout = open(os.devnull, "w")  # lives until exit
    except OSError:
        pass


def guarded(body: Callable[[Outcome], int]) -> int:
    """Run ``body``; its exit code, or the code for what it raised (see the module docstring)."""
    outcome = Outcome()
    try:
        return int(body(outcome))
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return ExitCode.INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return outcome.code
    except SystemExit:
        raise
    except Exception as e:  # the catch-all is the point: no traceback for users
        if os.environ.get("DCA_DEBUG"):
            traceback.print_exc()
        sys.stderr.write(f"internal error: {type(e).__name__}: {e}\n{BUG_REPORT}\n")
        return ExitCode.INTERNAL
