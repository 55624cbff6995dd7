"""``dca check``'s exports: ``--aut``, ``--dot``, ``--json-lts``, ``--promela``, and the
pictures ``--svg``/``--png`` (with ``--project``, ``--collapse``), whose options
``dca equiv``, ``dca refines`` and ``dca minimise`` share (:func:`add_picture_arguments`).

With several roots, each root's file gets the root's name before its suffix
(``door.aut`` -> ``door.main.aut``). A file that cannot be written, or a picture that
cannot be drawn (Graphviz's ``dot`` missing), is bad input (:class:`ExportError`, exit 2),
never a traceback. Each file is written whole or not at all (a temporary file renamed).

The LTS exports (all but ``--promela``, a model of the spec that SPIN explores itself) are
the flat LTS. A root whose flat LTS the verifier did not build (the compositional engine
decided it) is explored for them, within ``--max-states`` and ``--max-memory``, unless the
product of its operands' LTSs already passes ``--max-states``. When the flat LTS is too large
— that product, an exploration stopped at ``--max-states``, or one that ``--max-memory``
ended — nothing is written for that root and :class:`ExportTooLarge` names the export, the
limit and what to do (exit 6, as an exploration stopped at the limit; 1 if a check failed).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from pathlib import Path

from dcaverify.abstraction import View, view
from dcaverify.draw import Drawing, Options, PictureError, to_dot, write_picture
from dcaverify.draw.render import Format
from dcaverify.formats import write_aut, write_dot, write_json_lts
from dcaverify.limits import MemoryLimit, held_states, memory_guard
from dcaverify.promela import to_promela
from dcaverify.verify import VerifyReport
from semantics.explore import explore
from semantics.lts import Lts
from semantics.model import Model

__all__ = [
    "ExportError",
    "ExportTooLarge",
    "add_export_arguments",
    "add_picture_arguments",
    "export_path",
    "picture_targets",
    "projection",
    "write_exports",
]


class ExportError(OSError):
    """An export file cannot be written; the message names it and the fix."""


class ExportTooLarge(Exception):
    """The flat LTS of some root is too large for the exports asked for; one line per root,
    naming the exports, the limit and what to do. The other exports were written."""

    def __init__(self, lines: list[str]) -> None:
        super().__init__("\n".join(lines))
        self.lines = lines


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


def _write_whole(path: Path, text: str) -> None:
    """``text`` into ``path``, whole or not at all."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise ExportError(f"cannot write {path}: {e.strerror or e}; choose a writable path") from None


def flat_lts(
    model: Model, report: VerifyReport, root: str, max_states: int, max_memory: int | None
) -> Lts | str:
    """The whole flat LTS of ``root`` (the verifier's, or explored now), or why it is too large."""
    raise_it = "raise --max-states"
    lts = report.ltss.get(root)
    if lts is None:
        if root in report.limits:
            return f"the verifier's exploration of `{root}` passed --max-memory (raise --max-memory)"
        info = report.engines.get(root)
        if info is not None and info.product > max_states:
            estimate = f"{info.product:,}" if info.product < 10**18 else "more than 10**18"
            return (
                f"the compositional engine decided `{root}` without its flat LTS, estimated at {estimate} "
                f"states (the product of its operands' LTSs), above --max-states {max_states:,} ({raise_it}, "
                "or export one operand's spec)"
            )
        try:
            with memory_guard(max_memory):
                lts = explore(model, root, max_states=max_states)
        except MemoryLimit as e:
            held = held_states(e)
            after = f" after {held:,} states" if held is not None else ""
            return f"exploring `{root}` for the export{after}: {e} (raise --max-memory)"
    if not lts.complete:
        return (
            f"the exploration of `{root}` stopped at --max-states {max_states:,} ({lts.n_states:,} states, "
            f"{len(lts.transitions):,} transitions): a partial LTS is not exported ({raise_it})"
        )
    return lts


def write_exports(model: Model, report: VerifyReport, args: argparse.Namespace) -> None:
    """Write the files the export options ask for, for every root; :class:`ExportError`
    naming the file when one cannot be written, :class:`ExportTooLarge` (after writing the
    rest) when a root's flat LTS is too large for them."""
    writers: dict[str, Callable[[Lts], str]] = {
        "aut": write_aut,
        "dot": lambda lts: write_dot(lts, model),
        "json_lts": lambda lts: write_json_lts(lts, model),
    }
    several = len(model.roots) > 1
    promela = getattr(args, "promela", None)
    if promela:
        for root in model.roots:
            _write_whole(export_path(promela, root, several), to_promela(model, root))
    wanted = [(f"--{key.replace('_', '-')}", key) for key in writers if getattr(args, key, None)]
    pictures = picture_targets(args)
    wanted += [(f"--{fmt}", fmt) for _, fmt in pictures]
    if not wanted:
        return
    max_states = getattr(args, "max_states", 1_000_000)
    max_memory = getattr(args, "max_memory", None)
    refused: list[str] = []
    for root in model.roots:
        lts = flat_lts(model, report, root, max_states, max_memory)
        if isinstance(lts, str):
            names = ", ".join(flag for flag, _ in wanted)
            refused.append(
                f"{names}: the flat LTS of `{root}` is too large to export, nothing written: {lts}"
            )
            continue
        for key, write in writers.items():
            target = getattr(args, key, None)
            if target:
                _write_whole(export_path(target, root, several), write(lts))
        for target, fmt in pictures:
            path = export_path(target, root, several)
            try:
                write_picture(picture_dot(lts, args), str(path), fmt)
            except PictureError as e:
                raise ExportError(str(e).removeprefix("error: ")) from None
    if refused:
        raise ExportTooLarge(refused)
