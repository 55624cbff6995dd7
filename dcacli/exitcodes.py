"""The exit codes of every DCA command: one enum, listed in each command's ``--help``.

Every command (``dca``, ``dca-check``, ``dca-gen``, each ``dca`` subcommand) returns one
of :class:`ExitCode`; :func:`epilog` is the block that ends each ``--help``. Parts of
the toolkit that cannot import this layer (the embedded runtime's launcher, the
verifier's report) return values a test ties to these members.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable

__all__ = ["ExitCode", "epilog"]


class ExitCode(enum.IntEnum):
    """How a command ended."""

    OK = 0
    """Success: the spec is clean (warnings allowed), the package was written or is up to
    date, the run ended ``done``, the behaviours are equivalent."""
    CHECK_FAILED = 1
    """A check failed (a verdict with its witness), the run's root ended in ``fail``, a file is
    not in canonical form (``fmt --check``), a package is stale (``--check-only``), the
    behaviours are not equivalent."""
    SPEC_ERRORS = 2
    """Bad input: the spec has errors, or the command line, a file, a controllers module or a
    controller class is wrong; nothing was checked, generated or run."""
    INTERNAL = 3
    """Internal error: a bug in the DCA toolkit (the message asks for a report)."""
    MONITOR_STOPPED = 4
    """``dca run --monitor``: the monitor stopped the run at an event the verified LTS does not allow."""
    NOT_ENDED = 5
    """``dca run``: the run did not end (the time limit, nothing left to happen, a halt)."""
    INCONCLUSIVE = 6
    """The exploration stopped at ``--max-states`` and no check found a defect: the verdicts
    are partial (raise ``--max-states``)."""
    INTERRUPTED = 130
    """Interrupted (Ctrl-C): 128 + SIGINT, as shells report it."""


# The members' docstrings in one line each, for ``--help`` (attribute docstrings are not
# kept at run time).
_DOCS: dict[ExitCode, str] = {
    ExitCode.OK: "success (warnings allowed; a run ended done; equivalent)",
    ExitCode.CHECK_FAILED: "a check failed, the root ended in fail, not canonical, stale, or not equivalent",
    ExitCode.SPEC_ERRORS: "bad input: spec errors, a wrong command line, file or controller class",
    ExitCode.INTERNAL: "internal error: a bug in the DCA toolkit, please report it",
    ExitCode.MONITOR_STOPPED: "the monitor stopped the run at an event the verified LTS does not allow",
    ExitCode.NOT_ENDED: "the run did not end (time limit, nothing left to happen, halted)",
    ExitCode.INCONCLUSIVE: "inconclusive: the state limit (--max-states) stopped the exploration",
    ExitCode.INTERRUPTED: "interrupted (Ctrl-C)",
}
assert set(_DOCS) == set(ExitCode), "every exit code needs its one-line description"


def epilog(codes: Iterable[ExitCode] | None = None) -> str:
    """The ``exit codes:`` block of a ``--help`` (every code, or the ``codes`` a command returns)."""
    chosen = sorted(set(ExitCode if codes is None else codes))
    rows = [f"  {int(c):>3}  {_DOCS[c]}" for c in chosen]
    return "exit codes:\n" + "\n".join(rows)
