"""One open document, analysed: the front end's result and the syntax trees the index reads.

:func:`analyse` runs what ``dca check`` runs before its checks (:func:`semantics.frontend.load_text`,
so the diagnostics are the command's, word for word) and parses the document and every file
it imports, transitively, for :mod:`dcacli.lsp.index`. An imported file that is open in the
editor is read from its unsaved text (``open_texts``), any other from disk. Nothing here
raises on bad input: a file that cannot be read or parsed is left out of :attr:`Analysis.specs`.

:func:`suggestion` reads a "did you mean" hint, which the server offers as a quick fix.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

from dcacli.lsp.index import norm_path
from semantics.diagnostics import Diagnostic
from semantics.elab_imports import resolve_import_path, unreadable_file
from semantics.frontend import FrontendResult, load_text
from semantics.parse import parse, read_source
from semantics.syntax import Import, Spec

__all__ = ["Analysis", "analyse", "suggestion"]


@dataclass(frozen=True)
class Analysis:
    """What the server knows of one document: its ``text`` as analysed, the front end's
    ``result``, and the trees of it and of what it imports (file -> tree)."""

    path: str
    text: str
    result: FrontendResult
    specs: Mapping[str, Spec]

    @property
    def spec(self) -> Spec | None:
        """The document's own tree (``None`` while it has a syntax error)."""
        return self.specs.get(self.path)


def _read(path: str, open_texts: Mapping[str, str]) -> str | None:
    key = norm_path(path)
    for p, text in open_texts.items():
        if norm_path(p) == key:
            return text
    if unreadable_file(path) is not None:
        return None
    found, _ = read_source(path)
    return found


def analyse(path: str, text: str, open_texts: Mapping[str, str] | None = None) -> Analysis:
    """Analyse ``text`` as the content of ``path`` (imports resolved relative to it)."""
    opened = open_texts or {}
    result = load_text(text, path)
    specs: dict[str, Spec] = {}
    seen: set[str] = set()
    todo: list[tuple[str, str | None]] = [(path, text)]
    while todo:
        file, body = todo.pop()
        key = norm_path(file)
        if key in seen:
            continue
        seen.add(key)
        content = body if body is not None else _read(file, opened)
        if content is None:
            continue
        spec, _ = parse(content, file)
        if spec is None:
            continue
        specs[file] = spec
        for item in spec.items:
            if isinstance(item, Import):
                todo.append((resolve_import_path(file, item.path.value), None))
    return Analysis(path, text, result, specs)


# `did you mean `x`?`, `did you mean the parameter `x`?`, `…; did you mean `x`?`
_DID_YOU_MEAN = re.compile(r"did you mean (?:the parameter )?`([^`\s]+)`")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")


def suggestion(d: Diagnostic, text: str | None) -> str | None:
    """The name a diagnostic's hint suggests instead of what its span covers, if the span is
    one word of ``text`` (the document) that the suggestion can replace; else ``None``."""
    found = _DID_YOU_MEAN.search(d.hint or "") or _DID_YOU_MEAN.search(d.message)
    if found is None or text is None or d.span.line != d.span.end_line:
        return None
    lines = text.splitlines()
    if not 1 <= d.span.line <= len(lines):
        return None
    word = lines[d.span.line - 1][d.span.column - 1 : d.span.end_column - 1]
    new = found.group(1)
    if not _WORD.fullmatch(word) or word == new:
        return None
    return new
