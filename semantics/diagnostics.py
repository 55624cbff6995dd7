"""Diagnostics: stable codes, severities, spans, and rendering like a compiler.

A diagnostic is data (:class:`Diagnostic`); :func:`render` turns it into the text a
user reads::

    door.dca:12:5: error[E0201]: unknown instance `OpenGripper` in the event actions of `DoorOpenSystem`
       |
    12 |     ((OpenGripper, Approach[lbl1]) # HitDetector) ;
       |       ^^^^^^^^^^^
       = hint: did you mean `opengrip` (instance of GripperControl)?

Codes are stable: once published a code keeps its meaning. ``E`` codes are errors,
``W`` codes warnings. The table :data:`CODES` is the single list of them (the docs
are generated from it and a test checks every code used is listed).
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from semantics.span import Span


class Severity(enum.Enum):
    """How bad a diagnostic is. Only ``ERROR`` stops the pipeline."""

    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


#: Every diagnostic code with a one-line description. Add new codes at the end of their group.
CODES: dict[str, str] = {
    # E00xx: reading files
    "E0001": "file cannot be read (missing, a directory, or no permission)",
    "E0002": "file is not valid UTF-8 text",
    "E0003": "import cycle",
    "E0004": "imported file not found",
    "E0005": "malformed LTS file (Aldebaran .aut)",
    # E01xx: syntax
    "E0101": "syntax error: unexpected token",
    "E0102": "syntax error: unexpected end of file",
    "E0103": "syntax error: unexpected character",
    "E0104": "unterminated string or comment",
    "E0105": "nesting too deep",
    "E0106": "more syntax errors than are listed (a note after the first 20)",
    # E02xx: names and types
    "E0201": "unknown instance",
    "E0202": "unknown type",
    "E0203": "wrong number of arguments",
    "E0204": "duplicate name",
    "E0205": "instantiation cycle",
    "E0206": "a type name where an instance name belongs",
    "E0207": "unknown parameter or host",
    "E0208": "duplicate clause in a controller declaration",
    "E0209": "no root process",
    "E0210": "unknown instance path in a property",
    "E0211": "a process section written twice (`host`, `internal_event_actions`)",
    "E0212": "syntax error in a property formula",
    # E03xx: ports and connections
    "E0301": "unknown port",
    "E0302": "output connected to output, or input to input",
    "E0303": "connection set label not declared for this instance",
    "E0304": "connection endpoint is not an instance of this group",
    "E0305": "`needs` names a port that is not an input",
    "E0306": "exported port is unknown",
    # E04xx: the deployment (dca-check --controllers)
    "E0401": "a controller parameter nothing provides, or of the wrong type",
    # W0xxx: warnings
    "W0001": "undeclared controller type (default behaviour assumed)",
    "W0002": "connection set is never activated",
    "W0003": "instance is never used in the event actions",
    "W0004": "process type is never instantiated",
    "W0005": "input port is never connected",
}


@dataclass(frozen=True)
class Diagnostic:
    """One finding about a spec, located in its source."""

    severity: Severity
    code: str
    message: str
    span: Span
    hint: str | None = None

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def to_json(self) -> dict[str, object]:
        """The object of ``dca-check --json`` (``diagnostics[]``). The position fields are
        ``null`` for a diagnostic about a file as a whole (one that cannot be read)."""
        at = self.span.located
        return {
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
            "file": self.span.file,
            "line": self.span.line if at else None,
            "column": self.span.column if at else None,
            "end_line": self.span.end_line if at else None,
            "end_column": self.span.end_column if at else None,
            "hint": self.hint,
        }


def error(code: str, message: str, span: Span, hint: str | None = None) -> Diagnostic:
    return Diagnostic(Severity.ERROR, code, message, span, hint)


def warning(code: str, message: str, span: Span, hint: str | None = None) -> Diagnostic:
    return Diagnostic(Severity.WARNING, code, message, span, hint)


def has_errors(diags: Iterable[Diagnostic]) -> bool:
    return any(d.is_error for d in diags)


def sort_key(d: Diagnostic) -> tuple[str, int, int, str]:
    return (d.span.file, d.span.line, d.span.column, d.code)


SourceLookup = Callable[[str], "str | None"]


def render(d: Diagnostic, source: SourceLookup | None = None, color: bool = False) -> str:
    """Render a diagnostic with a source excerpt and a caret under the place.

    ``source(file)`` returns the text of a file or ``None``; without it only the
    header line and the hint are printed.
    """
    sev = d.severity.value
    if color:
        tint = {"error": "\x1b[1;31m", "warning": "\x1b[1;33m", "note": "\x1b[1;36m"}[sev]
        head = f"\x1b[1m{d.span}:\x1b[0m {tint}{sev}[{d.code}]\x1b[0m\x1b[1m: {d.message}\x1b[0m"
    else:
        head = f"{d.span}: {sev}[{d.code}]: {d.message}"
    lines = [head]
    text = source(d.span.file) if source is not None else None
    if text is not None:
        src_lines = text.splitlines()
        if 1 <= d.span.line <= len(src_lines):
            line_text = src_lines[d.span.line - 1].expandtabs(1)
            if len(line_text) > 200:
                start = max(0, d.span.column - 60)
                line_text = line_text[start : start + 160]
                col = d.span.column - start
            else:
                col = d.span.column
            num = str(d.span.line)
            pad = " " * len(num)
            if d.span.end_line == d.span.line:
                width = max(1, d.span.end_column - d.span.column)
            else:
                width = max(1, len(line_text) - col + 1)
            width = min(width, max(1, len(line_text) - col + 1))
            lines.append(f"{pad} |")
            lines.append(f"{num} | {line_text}")
            lines.append(f"{pad} | {' ' * (col - 1)}{'^' * width}")
    if d.hint:
        lines.append(f"  = hint: {d.hint}")
    return "\n".join(lines)

