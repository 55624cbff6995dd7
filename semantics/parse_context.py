"""What the parser was in the middle of at a syntax error, read off its LALR value stack.

Internal to the parser's error report (:mod:`semantics.parse_errors`). :class:`Context`
names the construct being parsed (``in process `main```, ``in the `inputs` clause``) and
whether a term or a state formula was being read; :func:`after_text` quotes the source
just before the error (``after `a instof B()` ``). The stack holds the tokens and values
of every rule not yet reduced, so both read it from the top down, without recursion.
"""

from __future__ import annotations

from typing import Any

from lark import Tree

from semantics.parse_lexer import Tok
from semantics.syntax import (
    Alias,
    ConnDecl,
    ConnectionsSection,
    ControllerDecl,
    EventActionsSection,
    ExternalIoSection,
    HostSection,
    Import,
    InstanceDecl,
    InstancesSection,
    MayFailClause,
    NamedProperty,
    PortsClause,
    ProcessDecl,
    PropertiesSection,
    TerminationClause,
)

_SECTION_TOKENS = {
    "instantiated_processes", "instantiated-processes", "external_io", "external-io",
    "internal_connections", "internal-connections", "properties", "host",
}
_OPENERS = {"(": ")", "{": "}", "[": "]"}
_CLOSERS = {")", "}", "]"}


class Context:
    """What the parser was in the middle of, read off its LALR value stack.

    The stack holds the tokens and finished values of every rule not yet reduced, so the
    innermost keyword on it whose block is still open names the construct being parsed.
    """

    def __init__(self, stack: list[Any]) -> None:
        self.stack = stack
        self.where = ""
        self.in_term = False
        self.in_state = False
        self.section: str | None = None
        self.unclosed: Tok | None = None
        inner = ""
        owner = ""
        closed: list[str] = []  # closers seen walking down, waiting for their opener
        skip_block = False  # the `{...}` after the next section keyword down is closed
        skip_paren = False  # the `(...)` just above is closed (ends `host(...)`)
        ended = False  # a statement-ending `;` was seen: its statement is finished
        for i in range(len(stack) - 1, -1, -1):
            item = stack[i]
            if not isinstance(item, Tok):
                continue
            v = item.value
            if v in _CLOSERS:
                closed.append(v)
                continue
            if v in _OPENERS:
                if closed and closed[-1] == _OPENERS[v]:
                    closed.pop()
                    skip_block = skip_block or v == "{"
                    skip_paren = v == "("
                elif self.unclosed is None:
                    self.unclosed = item
                continue
            if v == ";":
                ended = True
                continue
            nxt = stack[i + 1] if i + 1 < len(stack) else None
            name = nxt.value if isinstance(nxt, Tok) and nxt.type == "NAME" else ""
            if item.type in ("PROCESS", "CONTROLLER"):
                if inner:
                    owner = f" of {v} `{name}`" if name else ""
                else:
                    inner = f"in {v} `{name}`" if name else f"in a {v} declaration"
                break
            if inner or item.type == "NAME":
                continue
            if skip_block and (v in _SECTION_TOKENS or v.startswith("internal")):
                skip_block = False
                continue
            if v == "host" and skip_paren:
                continue
            skip_paren = False
            if ended and v in ("instof", "inputs", "outputs", "needs", "uses"):
                ended = False
                continue
            if v == "instof" and i > 0 and isinstance(stack[i - 1], Tok):
                inner = f"in the declaration of instance `{stack[i - 1].value}`"
                self.section = "instantiated_processes"
            elif v in ("internal_event_actions", "internal-event-actions"):
                inner = "in the event actions"
                self.in_term = True
                self.section = "internal_event_actions"
            elif v in _SECTION_TOKENS:
                self.section = v.replace("-", "_")
                inner = f"in `{self.section}`"
                self.in_state = v == "properties"
            elif v in ("inputs", "outputs", "needs", "uses"):
                inner = f"in the `{v}` clause"
            elif item.type == "IMPORT":
                inner = "in the import"
                break
        self.where = inner + owner


def _first_last(item: Any) -> tuple[Any, Any] | None:
    """The first and last token-or-node inside a value-stack item."""
    first = last = item
    while isinstance(first, (Tree, list, tuple)):
        kids = first.children if isinstance(first, Tree) else first
        if not kids:
            return None
        first = kids[0]
    while isinstance(last, (Tree, list, tuple)):
        kids = last.children if isinstance(last, Tree) else last
        if not kids:
            return None
        last = kids[-1]
    return first, last


def _start_of(x: Any) -> tuple[int, int] | None:
    if isinstance(x, Tok):
        return (x.line, x.column) if x.line is not None else None  # type: ignore[return-value]
    span = getattr(x, "span", None)
    return (span.line, span.column) if span is not None else None


def _end_of(x: Any) -> tuple[int, int] | None:
    if isinstance(x, Tok):
        return (x.end_line, x.end_column) if x.end_line is not None else None  # type: ignore[return-value]
    span = getattr(x, "span", None)
    return (span.end_line, span.end_column) if span is not None else None


def _quote(items: list[Any], lines: list[str]) -> str | None:
    """The source text from the first item to the last, when it is short and on one line."""
    fl = _first_last(items)
    if fl is None:
        return None
    a, b = _start_of(fl[0]), _end_of(fl[1])
    if a is None or b is None or a[0] != b[0] or not 1 <= a[0] <= len(lines):
        return None
    s = lines[a[0] - 1][a[1] - 1 : b[1] - 1]
    if not s or len(s) > 40:
        return None
    return " ".join(s.split())


#: Values on the parser's stack that end the statement being quoted by :func:`after_text`.
_STATEMENTS = (
    Tree, list, InstanceDecl, Alias, ConnDecl, NamedProperty, PortsClause, TerminationClause,
    MayFailClause, HostSection, InstancesSection, ExternalIoSection, ConnectionsSection,
    EventActionsSection, PropertiesSection, Import, ProcessDecl, ControllerDecl,
)


def _block_keyword(stack: list[Any]) -> str | None:
    """The keyword that opens the block closed by the `}` or `)` on top of the stack."""
    depth = 0
    for i in range(len(stack) - 1, -1, -1):
        item = stack[i]
        if not isinstance(item, Tok):
            continue
        if item.value in _CLOSERS:
            depth += 1
        elif item.value in _OPENERS:
            depth -= 1
            if depth == 0:
                for j in range(i - 1, -1, -1):  # back over `name(a, b)` to the keyword
                    prev = stack[j]
                    if not isinstance(prev, Tok) or prev.value in ("{", ";"):
                        return None
                    if prev.type != "NAME" and prev.value[:1].isalpha():
                        return str(prev.value)
                return None
    return None


def after_text(ctx: Context, text: str) -> str:
    """`` after `...` `` quoting what came just before the error: the current statement
    (from the last `{`, or `;` outside terms), else the last token; nothing when that is `{`."""
    stack = ctx.stack
    if not stack:
        return ""
    boundaries = ("{",) if ctx.in_term else ("{", ";")
    top = stack[-1]
    start = len(stack) - 1 if isinstance(top, Tok) and top.value == ";" else len(stack)
    while start > 0:
        prev = stack[start - 1]
        if isinstance(prev, Tok) and prev.value in boundaries:
            break
        if isinstance(prev, _STATEMENTS):
            break  # a finished statement or section, or a list of them
        start -= 1
    lines = text.split("\n")
    pieces = stack[start:]
    quoted = _quote(pieces, lines) if pieces else None
    if quoted in (None, "}", ")") and isinstance(top, Tok) and top.value in ("}", ")"):
        kw = _block_keyword(stack)
        if kw is not None:
            quoted = f"{kw} {{ ... }}" if top.value == "}" else f"{kw}(...)"
    if quoted is None:
        quoted = _quote([top], lines)
    if quoted is None or quoted == "{":
        return ""
    return f" after `{quoted}`"
