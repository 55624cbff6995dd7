"""``dca check``'s exports: ``--aut``, ``--dot``, ``--json-lts`` and ``--promela``.

With several roots, each root's file gets the root's name before its suffix
(``door.aut`` -> ``door.main.aut``). A file that cannot be written is bad input
(:class:`ExportError`, exit 2), never a traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from dcaverify.formats import write_aut, write_dot, write_json_lts
from dcaverify.promela import to_promela
from dcaverify.verify import VerifyReport
from semantics.model import Model

__all__ = ["ExportError", "add_export_arguments", "export_path", "write_exports"]


class ExportError(OSError):
    """An export file cannot be written; the message names it and the fix."""


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    exports = parser.add_argument_group(
        "exports (with several roots, FILE gets the root's name before its suffix)"
    )
    exports.add_argument("--aut", metavar="FILE", help="write the LTS in Aldebaran .aut format")
    exports.add_argument("--dot", metavar="FILE", help="write the LTS as a Graphviz graph")
    exports.add_argument(
        "--json-lts", metavar="FILE", help="write the LTS as JSON (states, labels, positions)"
    )
    exports.add_argument("--promela", metavar="FILE", help="write a Promela model of the spec (for SPIN)")


def export_path(path: str, root: str, several: bool) -> Path:
    """Where root ``root``'s export goes (see the module docstring)."""
    p = Path(path)
    return p.with_name(f"{p.stem}.{root}{p.suffix}") if several else p


def write_exports(model: Model, report: VerifyReport, args: argparse.Namespace) -> None:
    """Write the files the export options ask for, for every root; :class:`ExportError`
    naming the file when one cannot be written."""
    writers: dict[str, Callable[[str], str]] = {
        "aut": lambda root: write_aut(report.ltss[root]),
        "dot": lambda root: write_dot(report.ltss[root], model),
        "json_lts": lambda root: write_json_lts(report.ltss[root], model),
        "promela": lambda root: to_promela(model, root),
    }
    several = len(model.roots) > 1
    for key, write in writers.items():
        target = getattr(args, key, None)
        if not target:
            continue
        for root in model.roots:
            if key != "promela" and root not in report.ltss:
                continue
            path = export_path(target, root, several)
            try:
                path.write_text(write(root), encoding="utf-8")
            except OSError as e:
                raise ExportError(f"cannot write {path}: {e.strerror or e}; choose a writable path") from None
