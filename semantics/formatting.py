"""``dca fmt``: a spec's canonical text with its comments kept where they were.

Public API::

    format_source(text, file="<string>") -> (str | None, diagnostics)  # None: a syntax error
    scan_comments(text)                  -> list[Comment]

The code is laid out by the printer (:func:`semantics.printer.spec_lines`, one
:class:`~semantics.printer.Line` per output line, each with the source positions of what it
prints); this module puts every ``//`` and ``/* */`` comment of the source back, by the
position of the code it was next to:

* a comment on a line of its own (only whitespace, or other such comments, before it)
  goes on a line of its own before the first output line that prints code after it, at
  that line's indentation (inside the block when that line closes one), so it stays with
  the declaration, section, operand or closing brace it was written above;
* a comment after code on its line, or inside a construct printed on one line, goes at
  the end of the output line that prints the code just before it (one space apart);
  after a ``//`` comment nothing can follow on a line, so further ones go on lines of
  their own just below, which is where a second run finds them again;
* a chain of operators with a comment between its operands is broken one operand a line
  (:func:`semantics.printer._breaks`), so the comment stays between them.

Blank lines: one blank line of the source before a comment or a declaration-level line
is kept (several become one); none is added after an opening ``{`` or before a ``}``.
Block comments are copied as written (their inner lines are not re-indented); trailing
whitespace of line comments is dropped. Comments keep their order, and the result is
idempotent (``format_source`` of its own output is that output); a hypothesis test in
``tests/frontend`` checks both and that the tree is unchanged.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass

from semantics.diagnostics import Diagnostic
from semantics.parse import parse
from semantics.printer import INDENT, Line, Pos, spec_lines
from semantics.source import pos_of

__all__ = ["Comment", "format_source", "scan_comments"]


@dataclass(frozen=True)
class Comment:
    """A comment of the source, as written (``//`` to the end of its line, or ``/* */``)."""

    text: str
    line: int
    column: int
    end_line: int
    end_column: int
    own_line: bool  #: nothing but whitespace and other comments before it on its line
    blank_before: bool  #: a blank line just before it

    @property
    def pos(self) -> Pos:
        return (self.line, self.column)

    @property
    def is_line_comment(self) -> bool:
        return self.text.startswith("//")


# Strings first, so that a `//` inside a string literal is not a comment.
_LEXEMES = re.compile(r'"(?:[^"\\\n]|\\.)*"|//[^\n]*|/\*[\s\S]*?\*/')


def _blank_before(text: str, index: int) -> bool:
    """Is the whitespace just before ``index`` two line breaks or more (a blank line)?"""
    i = index
    breaks = 0
    while i > 0 and text[i - 1] in " \t\r\n\f":
        i -= 1
        breaks += text[i] == "\n"
    return breaks >= 2 and i > 0


def scan_comments(text: str) -> list[Comment]:
    """The comments of ``text`` in order (the text should lex: an unterminated string or
    comment ends the scan where the lexer would report it)."""
    out: list[Comment] = []
    prev_end = -1
    prev_own = False
    for m in _LEXEMES.finditer(text):
        lexeme = m.group(0)
        if lexeme.startswith('"'):
            continue
        start, end = m.start(), m.end()
        line_start = text.rfind("\n", 0, start) + 1
        if prev_end > line_start:  # after another comment that ends on this line
            own = prev_own and text[prev_end:start].strip() == ""
        else:
            own = text[line_start:start].strip() == ""
        line, col = pos_of(text, start)
        body = lexeme.rstrip() if lexeme.startswith("//") else lexeme
        el, ec = pos_of(text, start + len(body))
        out.append(Comment(body, line, col, el, ec, own, _blank_before(text, start)))
        prev_end, prev_own = end, own
    return out


class _Comments:
    """The comments of a text, for :func:`semantics.printer.spec_lines`."""

    def __init__(self, text: str, comments: list[Comment]) -> None:
        self.text = text
        self.positions = [c.pos for c in comments]
        self.comments = comments
        self.line_starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def between(self, a: Pos, b: Pos) -> bool:
        i = bisect.bisect_right(self.positions, a)
        return i < len(self.positions) and self.positions[i] < b

    def index(self, pos: Pos) -> int:
        line, col = pos
        if not 1 <= line <= len(self.line_starts):
            return len(self.text)
        return min(len(self.text), self.line_starts[line - 1] + col - 1)

    def next_code(self, pos: Pos) -> Pos:
        i = self.index(pos)
        k = bisect.bisect_left(self.positions, pos)
        text = self.text
        while i < len(text):
            if text[i] in " \t\r\n\f":
                i += 1
            elif k < len(self.comments) and self.index(self.positions[k]) == i:
                c = self.comments[k]
                i = self.index((c.end_line, c.end_column))
                k += 1
            else:
                break
        return pos_of(text, i)


def _comment_indent(line: Line) -> str:
    return line.indent + INDENT if line.closing else line.indent


def merge(lines: list[Line], comments: list[Comment], text: str) -> str:
    """The output text: ``lines`` with ``comments`` put back (see the module docs)."""
    starts = [line.start for line in lines]
    leading: dict[int, list[Comment]] = {}
    trailing: dict[int, list[Comment]] = {}
    last = (-1, 0)  # the slot of the previous comment: (line, 0 before it / 1 after it)
    for c in comments:
        i = bisect.bisect_left(starts, c.pos)  # the lines that print code before the comment
        j = i - 1
        while j >= 0 and lines[j].blank:
            j -= 1
        while i < len(lines) and lines[i].blank:
            i += 1
        slot = (j, 1) if j >= 0 and (not c.own_line or lines[j].end > c.pos) else (i, 0)
        if slot < last:  # keep the order: after a comment that went below this line
            slot, c = last, _as_own_line(c)
        if slot[1]:
            trailing.setdefault(slot[0], []).append(c)
        else:
            leading.setdefault(slot[0], []).append(c)
        last = slot
    # After a `//` comment the line is over: the comments after it go just below.
    for j in sorted(trailing):
        group = trailing[j]
        cut = next((k + 1 for k, c in enumerate(group) if c.is_line_comment), len(group))
        if cut < len(group):
            trailing[j] = group[:cut]
            nxt = j + 1
            while nxt < len(lines) and lines[nxt].blank:
                nxt += 1
            leading[nxt] = [*(_as_own_line(c) for c in group[cut:]), *leading.get(nxt, [])]

    line_starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def index(pos: Pos) -> int:
        return line_starts[pos[0] - 1] + pos[1] - 1 if 1 <= pos[0] <= len(line_starts) else 0

    out: list[str] = []
    after_opener = True  # at the start of the file, as after a `{`: no blank line

    def blank_line() -> None:
        if out and out[-1] != "" and not after_opener:
            out.append("")

    for i in range(len(lines) + 1):
        line = lines[i] if i < len(lines) else None
        indent = "" if line is None else _comment_indent(line)
        for c in leading.get(i, []):
            if c.blank_before:
                blank_line()
            out.append(indent + c.text)
            after_opener = False
        if line is None:
            break
        if line.blank:
            if out and out[-1] != "":
                out.append("")
            continue
        if line.keeps_blank and not line.closing and _blank_before(text, index(line.start)):
            blank_line()
        tail = "".join(" " + c.text for c in trailing.get(i, []))
        out.append(line.indent + line.text + tail)
        after_opener = line.opens and not tail
    while out and out[-1] == "":
        out.pop()
    return "".join(x + "\n" for x in out)


def _as_own_line(c: Comment) -> Comment:
    return Comment(c.text, c.line, c.column, c.end_line, c.end_column, True, False)


def format_source(text: str, file: str = "<string>") -> tuple[str | None, list[Diagnostic]]:
    """The ``dca fmt`` text of a spec, comments kept; ``(None, the syntax errors)`` when it
    does not parse. Never raises on bad input."""
    spec, diags = parse(text, file)
    if spec is None:
        return None, diags
    comments = scan_comments(text)
    lines = spec_lines(spec, _Comments(text, comments))
    return merge(lines, comments, text), diags
