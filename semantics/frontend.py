"""The front end in one call: read, parse, resolve imports, elaborate.

``load_file(path)`` and ``load_text(text)`` return a :class:`FrontendResult` with the
model (``None`` when the spec has errors), every diagnostic sorted by file, line and
column, and the text of every file read (for :func:`semantics.diagnostics.render`).
Neither raises on bad input.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from semantics import parse as _parse
from semantics.diagnostics import Diagnostic, has_errors, sort_key
from semantics.elab_imports import unreadable_file
from semantics.elaborate import elaborate
from semantics.gcpause import gc_paused
from semantics.model import Model
from semantics.syntax import Spec

__all__ = ["FrontendResult", "load_file", "load_text"]


@dataclass(frozen=True)
class FrontendResult:
    """What the front end made of a spec."""

    model: Model | None
    diagnostics: tuple[Diagnostic, ...]
    sources: Mapping[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """No errors (warnings allowed)."""
        return not has_errors(self.diagnostics)

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.is_error)

    @property
    def warnings(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if not d.is_error)

    def source(self, file: str) -> str | None:
        """The text of ``file`` if it was read (the ``source`` argument of ``render``)."""
        return self.sources.get(file)


def _finish(spec: Spec | None, diags: list[Diagnostic], file: str, text: str | None) -> FrontendResult:
    sources: dict[str, str] = {} if text is None else {file: text}
    if spec is None or has_errors(diags):
        return FrontendResult(None, tuple(sorted(diags, key=sort_key)), sources)
    # `elaborate` adds every imported file's text to `sources`, errors or not.
    model, more = elaborate(spec, sources=sources)  # the default loader guards like load_file
    return FrontendResult(model, tuple(sorted([*diags, *more], key=sort_key)), sources)


def load_file(path: str) -> FrontendResult:
    """Read and elaborate the spec in ``path`` (imports relative to it)."""
    bad = unreadable_file(path)
    if bad is not None:
        return FrontendResult(None, (bad,), {})
    with gc_paused():
        spec, diags, text = _parse.parse_file(path)
        return _finish(spec, list(diags), path, text)


def load_text(text: str, file: str = "<string>") -> FrontendResult:
    """Elaborate ``text`` as if read from ``file`` (imports relative to its directory)."""
    with gc_paused():
        spec, diags = _parse.parse(text, file)
        return _finish(spec, list(diags), file, text)
