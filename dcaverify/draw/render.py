"""Graphviz text to SVG or PNG, by running Graphviz's ``dot`` (a Debian package: ``make deps``
installs it).

:func:`render` raises :class:`PictureError` with a message ready to print when ``dot`` is
missing or fails, never a traceback.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Literal

__all__ = ["Format", "PictureError", "render", "write_picture"]

Format = Literal["svg", "png"]


class PictureError(RuntimeError):
    """The picture could not be made; the message names the cause and the fix."""


def render(dot_text: str, fmt: Format, timeout: float = 120.0) -> bytes:
    """``dot_text`` drawn by ``dot -T fmt``."""
    exe = shutil.which("dot")
    if exe is None:
        raise PictureError(
            "error: Graphviz's `dot` is not installed, so no picture can be drawn; "
            "install it (`make deps`, or `apt-get install graphviz`), or write the graph "
            "with --dot FILE and draw it elsewhere"
        )
    try:
        proc = subprocess.run(
            [exe, f"-T{fmt}"], input=dot_text.encode(), capture_output=True, timeout=timeout, check=False
        )
    except subprocess.TimeoutExpired:
        msg = f"error: `dot` took more than {timeout:.0f} s; the LTS is too big to draw"
        raise PictureError(msg) from None
    if proc.returncode != 0:
        msg = proc.stderr.decode(errors="replace").strip()
        raise PictureError(f"error: `dot` failed (exit {proc.returncode}): {msg}")
    return proc.stdout


def write_picture(dot_text: str, path: str, fmt: Format) -> None:
    """Draw ``dot_text`` into ``path``; :class:`PictureError` naming the file when it
    cannot be written."""
    data = render(dot_text, fmt)
    try:
        Path(path).write_bytes(data)
    except OSError as e:
        raise PictureError(f"{path}: error: cannot write the picture: {e.strerror or e}") from None
