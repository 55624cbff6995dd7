"""Reading spec files as text, with located errors (E0001 unreadable, E0002 not UTF-8 text).

Public through :mod:`semantics.parse` (:func:`read_source`, :func:`parse_file`).
"""

from __future__ import annotations

import os

from semantics.diagnostics import Diagnostic, error
from semantics.span import Span


# ---------------------------------------------------------------- reading files
def pos_of(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``."""
    line = text.count("\n", 0, index) + 1
    col = index - (text.rfind("\n", 0, index) + 1) + 1
    return line, col


def read_source(path: str) -> tuple[str | None, list[Diagnostic]]:
    """Read a spec file as UTF-8 text.

    ``E0001``: missing, a directory, or unreadable. ``E0002``: not text (NUL bytes) or not
    valid UTF-8, located at the first bad byte. A leading byte-order mark is dropped.
    """
    here = Span.whole_file(path)  # no place in a file that cannot be read
    if os.path.isdir(path):
        return None, [error("E0001", f"`{path}` is a directory, not a DCA file", here,
                            "give the path of a `.dca` file")]
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return None, [error("E0001", f"no such file `{path}`", here,
                            "check the path (it is relative to the current directory)")]
    except PermissionError:
        return None, [error("E0001", f"`{path}` cannot be read: permission denied", here)]
    except OSError as e:
        return None, [error("E0001", f"`{path}` cannot be read: {e.strerror or e}", here)]
    except ValueError:  # a NUL byte or a lone surrogate in the path
        shown = path.encode("utf-8", "backslashreplace").decode("ascii", "backslashreplace")
        return None, [error("E0001", f"`{shown}` is not a valid file name", here)]
    nul = data.find(b"\x00")
    limit = nul if nul >= 0 else len(data)
    try:
        text = data[:limit].decode("utf-8")
    except UnicodeDecodeError as e:
        prefix = data[: e.start].decode("utf-8")
        line, col = pos_of(prefix, len(prefix))
        return None, [error("E0002", f"`{path}` is not valid UTF-8 text (byte 0x{data[e.start]:02x})",
                            Span(path, line, col, line, col + 1), "save the file as UTF-8")]
    if nul >= 0:
        line, col = pos_of(text, len(text))
        return None, [error("E0002", f"`{path}` is a binary file (it contains NUL bytes), not DCA text",
                            Span(path, line, col, line, col + 1))]
    if text.startswith("\ufeff"):
        text = text[1:]
    return text, []

