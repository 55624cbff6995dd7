"""``dca check``'s exports: ``--aut``, ``--dot``, ``--json-lts``, ``--promela``, and the
pictures ``--svg``/``--png`` (with ``--project``, ``--collapse``), whose options
``dca equiv``, ``dca refines`` and ``dca minimise`` share (:func:`add_picture_arguments`).

With several roots, each root's file gets the root's name before its suffix
(``door.aut`` -> ``door.main.aut``). A file that cannot be written, or a picture that
cannot be drawn (Graphviz's ``dot`` missing), is bad input (:class:`ExportError`, exit 2),
never a traceback.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from dcaverify.abstraction import View, view
from dcaverify.draw import Drawing, Options, PictureError, to_dot, write_picture
from dcaverify.draw.render import Format
from dcaverify.formats import write_aut, write_dot, write_json_lts
from dcaverify.promela import to_promela
from dcaverify.verify import VerifyReport
from semantics.lts import Lts
from semantics.model import Model

__all__ = [
    "ExportError",
    "add_export_arguments",
    "add_picture_arguments",
    "export_path",
    "picture_targets",
    "projection",
    "write_exports",
]


class ExportError(OSError):
    """An export file cannot be written; the message names it and the fix."""


def add_picture_arguments(parser: argparse.ArgumentParser, collapse: bool = True) -> None:
    """``--svg FILE``, ``--png FILE``, ``--project NAMES`` and (``collapse``) ``--collapse``."""
    pics = parser.add_argument_group("pictures (drawn by Graphviz's dot)")
    pics.add_argument("--svg", metavar="FILE", help="draw the LTS as SVG")
    pics.add_argument("--png", metavar="FILE", help="draw the LTS as PNG")
    pics.add_argument(
        "--project",
        metavar="NAMES",
        help="show only these instances in the states' running sets (comma-separated, * matches any text)",
    )
    if collapse:
        pics.add_argument(
            "--collapse", action="store_true", help="draw each reaction chain as one step (stable states)"
        )


def projection(args: argparse.Namespace) -> tuple[str, ...] | None:
    """``--project`` as patterns (``None``: show every running instance)."""
    value = getattr(args, "project", None)
    if not value:
        return None
    return tuple(p.strip() for p in value.split(",") if p.strip())


def picture_targets(args: argparse.Namespace) -> list[tuple[str, Format]]:
    """``(path, "svg"|"png")`` for each picture asked for."""
    formats: tuple[Format, ...] = ("svg", "png")
    return [(getattr(args, fmt), fmt) for fmt in formats if getattr(args, fmt, None)]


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
    add_picture_arguments(parser)


def export_path(path: str, root: str, several: bool) -> Path:
    """Where root ``root``'s export goes (see the module docstring)."""
    p = Path(path)
    return p.with_name(f"{p.stem}.{root}{p.suffix}") if several else p


def _relative(root: str) -> Callable[[str], str]:
    def name(label: str) -> str:
        kind, paren, rest = label.partition("(")
        path = rest[:-1]
        if paren and path.startswith(root + "."):
            return f"{kind}({path[len(root) + 1 :]})"
        return label

    return name


def picture_dot(lts: Lts, args: argparse.Namespace) -> str:
    """The Graphviz text of ``dca check``'s picture of one root."""
    which = View.UNORDERED if getattr(args, "collapse", False) else View.EXACT
    v = view(lts, which, _relative(lts.root))
    return to_dot(Drawing.of(v), Options(project=projection(args), title=f"{args.spec}: {lts.root}"))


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
    for target, fmt in picture_targets(args):
        for root in model.roots:
            if root not in report.ltss:
                continue
            path = export_path(target, root, several)
            try:
                write_picture(picture_dot(report.ltss[root], args), str(path), fmt)
            except PictureError as e:
                raise ExportError(str(e).removeprefix("error: ")) from None
