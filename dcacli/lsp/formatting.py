"""Formatting a document for the language server: the text ``dca fmt`` would write.

:func:`formatted` is :func:`semantics.formatting.format_source`, the formatter ``dca fmt``
prints with (it keeps every comment), applied to the editor's unsaved text.
"""

from __future__ import annotations

from semantics.formatting import format_source

__all__ = ["formatted"]


def formatted(text: str, file: str) -> str | None:
    """The formatted ``text`` of ``file``; ``None`` when it does not parse (the syntax errors
    are already shown as diagnostics)."""
    new, _ = format_source(text, file)
    return new
