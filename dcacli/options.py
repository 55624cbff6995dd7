"""Options shared by several commands, validated in one place, and the parser they share.

:func:`new_parser` is every command's :class:`argparse.ArgumentParser`: its ``--help``
ends with the exit codes (:func:`dcacli.exitcodes.epilog`) and, for the top-level
commands, it has ``--version``. Bad values are usage errors (argparse's exit code 2,
:attr:`~dcacli.exitcodes.ExitCode.SPEC_ERRORS`) with a message that names the fix.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable
from importlib import metadata
from typing import TextIO

from dcacli.exitcodes import ExitCode, epilog
from dcaverify.verdict import CheckName

__all__ = [
    "DISTRIBUTION",
    "add_color",
    "add_engine",
    "add_max_memory",
    "add_max_states",
    "check_names",
    "new_parser",
    "positive_int",
    "use_color",
    "version",
]

#: The distribution whose version ``--version`` prints.
DISTRIBUTION = "dca-toolkit"


def version() -> str:
    """The toolkit's version: the installed distribution's, else the package's ``__version__``."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        from dcacli import __version__

        return __version__


def new_parser(
    prog: str,
    description: str,
    codes: Iterable[ExitCode] | None = None,
    *,
    with_version: bool = False,
    parser: argparse.ArgumentParser | None = None,
) -> argparse.ArgumentParser:
    """A command's parser (or ``parser``, a subparser, set up the same way)."""
    p = parser if parser is not None else argparse.ArgumentParser(prog=prog)
    p.description = description
    p.epilog = epilog(codes)
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    if with_version:
        p.add_argument("--version", action="version", version=f"{prog} {version()}")
    return p


def positive_int(text: str) -> int:
    """An ``int`` >= 1 (``100_000`` and ``100,000`` accepted); else a usage error."""
    try:
        value = int(text.replace("_", "").replace(",", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of states: {text!r} (write e.g. 100000)") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"the state limit must be at least 1, not {value}")
    return value


def add_max_states(parser: argparse.ArgumentParser, default: int, what: str) -> None:
    """``--max-states N``: the state limit of each exploration (``what`` says which)."""
    parser.add_argument(
        "--max-states",
        type=positive_int,
        default=default,
        metavar="N",
        help=f"{what} (default: {default:,})",
    )


def check_names(text: str) -> frozenset[CheckName]:
    """``"deadlock,dead-code"`` -> the checks it names; an unknown name is a usage error."""
    out: set[CheckName] = set()
    for part in text.split(","):
        if part.strip():
            try:
                out.add(CheckName.parse(part))
            except ValueError as e:
                raise argparse.ArgumentTypeError(str(e)) from None
    return frozenset(out)


def add_color(parser: argparse.ArgumentParser, what: str = "colour the output") -> None:
    """``--color auto|always|never``."""
    parser.add_argument(
        "--color",
        choices=("auto", "always", "never"),
        default="auto",
        help=f"{what} (default: only on a terminal)",
    )


def use_color(stream: TextIO, choice: str) -> bool:
    """Whether ``--color choice`` colours ``stream`` (``NO_COLOR`` turns ``auto`` off)."""
    if choice == "always":
        return True
    if choice == "never" or os.environ.get("NO_COLOR"):
        return False
    return bool(getattr(stream, "isatty", lambda: False)())


def mebibytes(text: str) -> int:
    """``--max-memory``: ``2048`` (MiB), ``512M``, ``2G`` -> bytes; else a usage error."""
    t = text.strip().upper().removesuffix("IB").removesuffix("B")
    scale = 1 << 20
    if t.endswith("G"):
        t, scale = t[:-1], 1 << 30
    elif t.endswith("M"):
        t = t[:-1]
    try:
        value = float(t.replace("_", "").replace(",", ""))
    except ValueError:
        msg = f"not an amount of memory: {text!r} (write e.g. 2048 or 2G)"
        raise argparse.ArgumentTypeError(msg) from None
    if value < 16:
        raise argparse.ArgumentTypeError(f"the memory limit must be at least 16 MiB, not {text!r}")
    return int(value * scale)


def add_max_memory(parser: argparse.ArgumentParser) -> None:
    """``--max-memory SIZE``: stop an exploration whose process passes SIZE resident."""
    parser.add_argument(
        "--max-memory",
        type=mebibytes,
        default=None,
        metavar="SIZE",
        help="stop exploring once the process holds SIZE of memory (MiB, or e.g. 2G); "
        "the verdicts not yet decided are then partial (default: no limit)",
    )


def add_engine(parser: argparse.ArgumentParser) -> None:
    """``--engine auto|flat|compositional``."""
    parser.add_argument(
        "--engine",
        choices=("auto", "flat", "compositional"),
        default="auto",
        help="who decides the checks: the flat LTS, the compositional engine (independent "
        "operands of `,` without their product; the rest flat), or auto: compositional "
        "where the product is large (default: auto)",
    )
