"""AST -> text: the one printer of DCA terms, properties and specs.

Public API::

    format_spec(spec)                -> str        # a whole file, ending in one newline, no comments
    spec_lines(spec)                 -> list[Line] # the same, line by line, with source positions
    term_lines(term, indent)         -> list[str]  # a term laid out to WIDTH columns
    print_term(term, style)          -> str        # an event-action term on one line
    print_formula(state, style)      -> str        # a state formula of a property
    print_property(prop, style)      -> str        # a property, without its name and ``;``
    format_term / format_formula / format_property # the same in Style.CANONICAL
    show_term / show_property        -> str        # the same in Style.SHORT, as messages quote
    subterm_texts(term)              -> list[str]  # every subterm's text, abbreviated
    format_string(value) / format_arg(arg)         # literals

(``dca fmt`` itself is :func:`semantics.formatting.format_source`, which puts the comments
of the source back into :func:`spec_lines`.) The one-line forms and the styles live in
:mod:`semantics.oneline` (re-exported here); this module lays out whole specs. Parsed
and elaborated terms print the same.

The layout: items separated by a blank line; 4-space indentation; one declaration,
clause, connection or property per line; the underscore spellings of the section
keywords; the event-action term on one line inside its section when it fits in 100
columns, else one operand of its top-level chain a line (:func:`term_lines`); strings
re-escaped (``\\"`` ``\\\\`` ``\\n`` ``\\t``); numbers as written.

Terms are parenthesised in :attr:`Style.GROUPED`: every compound operand of a different
operator is bracketed (``a, (b ; (c # d))``, never ``a, b ; c # d``, which reads as if it
grouped ``(a, b) ; (c # d)``), chains of one operator are not (``a ; b ; c``). For every
AST whose names are identifiers, ``parse(format_spec(ast)) == ast`` and formatting is
idempotent. Printing is iterative, so terms and formulas of any depth print without
recursion: a 100,000-long chain ``a, a, a, ...`` is fine.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol, assert_never

from semantics.oneline import (
    RIGHT_ASSOC,
    SEPARATOR,
    AnyTerm,
    Style,
    format_arg,
    format_formula,
    format_property,
    format_string,
    format_term,
    leaf_text,
    needs_parens,
    print_formula,
    print_property,
    print_term,
    show_property,
    show_term,
    subterm_texts,
)
from semantics.operators import Op
from semantics.span import Span
from semantics.syntax import (
    Alias,
    BinOp,
    ConnDecl,
    ConnectionsSection,
    ControllerClause,
    ControllerDecl,
    EventActionsSection,
    ExternalIoSection,
    HostSection,
    Ident,
    Import,
    InstanceDecl,
    InstancesSection,
    MayFailClause,
    NamedProperty,
    PortsClause,
    ProcessDecl,
    PropertiesSection,
    Ref,
    Section,
    Spec,
    Term,
    TerminationClause,
)

__all__ = [
    "WIDTH",
    "AnyTerm",
    "Comments",
    "Line",
    "Pos",
    "Style",
    "format_arg",
    "format_formula",
    "format_property",
    "format_spec",
    "format_string",
    "format_term",
    "print_formula",
    "print_property",
    "print_term",
    "show_property",
    "show_term",
    "spec_lines",
    "subterm_texts",
    "term_lines",
]

INDENT = "    "
_FMT = Style.GROUPED  # how `dca fmt` parenthesises terms (see Style.GROUPED)

#: A place in the source: (line, column), 1-based, as in :class:`~semantics.span.Span`.
Pos = tuple[int, int]


@dataclass(frozen=True)
class Line:
    """One line of the formatted text, and where what it prints came from.

    ``start``/``end``: the source positions of the first and last thing the line prints
    (``end`` exclusive; a header line such as ``process p() {`` ends where it starts), so
    that :mod:`semantics.formatting` can put each comment back next to the code it was
    next to. ``closing``: a ``}`` or ``)`` line (a comment before it is inside the block).
    ``blank``: the blank line between two items. ``keeps_blank``: a blank line before this
    line's first token in the source is kept (false for lines whose first character is
    not that token, such as the ``(`` of a broken term).
    """

    indent: str
    text: str
    start: Pos
    end: Pos
    closing: bool = False
    blank: bool = False
    keeps_blank: bool = False

    @property
    def opens(self) -> bool:
        """Whether the line ends by opening a block or a parenthesis."""
        return self.text.endswith(("{", "("))


class Comments(Protocol):
    """Where the comments of the source are, as the layout needs to know it."""

    def between(self, a: Pos, b: Pos) -> bool:
        """Whether a comment starts strictly between two source positions."""
        ...

    def next_code(self, pos: Pos) -> Pos:
        """The first position at or after ``pos`` that is neither whitespace nor comment."""
        ...


class _NoComments:
    def between(self, a: Pos, b: Pos) -> bool:
        return False

    def next_code(self, pos: Pos) -> Pos:
        return pos


_NONE = _NoComments()


def _start(span: Span) -> Pos:
    return (span.line, span.column)


def _end(span: Span) -> Pos:
    return (span.end_line, span.end_column)


def _last_char(span: Span) -> Pos:
    """The position of a construct's last character (its closing `}`)."""
    return (span.end_line, span.end_column - 1)


# ---------------------------------------------------------------- term layout
#: The width the event actions are laid out to (the section's indentation included).
WIDTH = 100
_SUFFIX = {op: text.rstrip() for op, text in SEPARATOR.items()}
_MAX_BREAK_DEPTH = 20  # deeper groups stay on one line (and nothing recurses further)


def _term_paren(parent: Op, child: Term, right: bool) -> bool:
    return needs_parens(parent, child, right, _FMT)


def _operands(t: BinOp) -> list[tuple[Term, bool, str]]:
    """The chain of operands of ``t``'s operator, iteratively: for a left-grouping operator
    the left spine of that operator, for ``:``/``:;`` its right spine. Each with whether it
    needs parentheses and the operator after it."""
    out: list[tuple[Term, bool, str]] = []
    node: Term = t
    if not RIGHT_ASSOC[t.op]:
        rights: list[Term] = []
        while isinstance(node, BinOp) and node.op is t.op:
            rights.append(node.right)
            node = node.left
        out.append((node, _term_paren(t.op, node, right=False), _SUFFIX[t.op]))
        for r in reversed(rights):
            out.append((r, _term_paren(t.op, r, right=True), _SUFFIX[t.op]))
    else:
        while isinstance(node, BinOp) and node.op is t.op:
            out.append((node.left, _term_paren(t.op, node.left, right=False), _SUFFIX[t.op]))
            node = node.right
        out.append((node, _term_paren(t.op, node, right=True), ""))
    last, paren, _ = out[-1]
    out[-1] = (last, paren, "")
    return out


def _flat_lengths(term: Term) -> dict[int, int]:
    """``len(print_term(x, GROUPED))`` for every node ``x`` of ``term`` (by ``id``), in one
    iterative post-order pass, so that laying out a term costs time linear in its size."""
    lengths: dict[int, int] = {}
    stack: list[tuple[Term, bool]] = [(term, False)]
    while stack:
        node, done = stack.pop()
        if isinstance(node, Ref):
            lengths[id(node)] = len(leaf_text(node))
        elif done:
            n = lengths[id(node.left)] + len(SEPARATOR[node.op]) + lengths[id(node.right)]
            n += 2 * _term_paren(node.op, node.left, right=False)
            lengths[id(node)] = n + 2 * _term_paren(node.op, node.right, right=True)
        else:
            stack += [(node, True), (node.right, False), (node.left, False)]
    return lengths


def term_lines(term: Term, indent: int = 0) -> list[str]:
    """The term as ``dca fmt`` lays it out (:attr:`Style.GROUPED`): on one line when it
    fits in :data:`WIDTH` (counting ``indent``), else one operand of its top-level chain a
    line; an operand that does not fit either goes between a `(` and a `)` on lines of
    their own, indented by four, and is laid out the same way. The broken text parses back
    to the same tree and the layout is a function of the tree alone (formatting is
    idempotent)."""
    return [row.indent + row.text for row in _term_rows(term, indent, "", _NONE)]


def _term_rows(term: Term, indent: int, pad: str, between: Comments) -> list[Line]:
    return _rows(term, indent, pad, _flat_lengths(term), 0, between)


def _first(term: Term) -> Pos:
    """Where the first name of a term is (its span may start at a `(`)."""
    while isinstance(term, BinOp):
        term = term.left
    return _start(term.span)


def _breaks(term: BinOp, ops: list[tuple[Term, bool, str]], between: Comments) -> bool:
    """A comment between the first name of the chain and the first name of its last
    operand forces the chain to break, so that the comment stays between the operands it
    was between (one in the last operand ends up after the line, where it stays: stable).
    Lines of a term start at their first name, so that a comment between a `(` and that
    name goes before the line, wherever the parentheses were in the source."""
    return between.between(_first(term), _first(ops[-1][0]))


def _rows(term: Term, indent: int, pad: str, lengths: dict[int, int], depth: int,
          between: Comments) -> list[Line]:
    def flat(x: Term, text: str) -> Line:
        return Line(pad, text, _first(x), _end(x.span))

    if not isinstance(term, BinOp) or depth >= _MAX_BREAK_DEPTH:
        return [flat(term, print_term(term, _FMT))]
    ops = _operands(term)
    if indent + lengths[id(term)] <= WIDTH and not _breaks(term, ops, between):
        return [flat(term, print_term(term, _FMT))]
    lines: list[Line] = []
    for x, paren, sep in ops:
        fits = indent + lengths[id(x)] + len(sep) + (2 if paren else 0) <= WIDTH
        if not isinstance(x, BinOp) or (fits and not _breaks(x, _operands(x), between)):
            text = print_term(x, _FMT)
            lines.append(flat(x, f"({text}){sep}" if paren else text + sep))
        else:
            lines.append(Line(pad, "(", _first(x), _first(x)))
            lines.extend(_rows(x, indent + len(INDENT), pad + INDENT, lengths, depth + 1, between))
            # The `)` is placed where the code after the operand starts, so that a comment
            # just after the operand stays inside the parentheses.
            close = between.next_code(_end(x.span))
            lines.append(Line(pad, ")" + sep, close, close, closing=True))
    return lines


def _named(p: NamedProperty) -> str:
    body = format_property(p.prop)
    return f"{p.name.name}: {body};" if p.name is not None else f"{body};"


# ---------------------------------------------------------------- declarations
def _params(params: tuple[Ident, ...]) -> str:
    return ", ".join(p.name for p in params)


def _member(pad: str, text: str, span: Span) -> Line:
    """A one-line member of a block (a clause, a declaration, a connection, a property)."""
    return Line(pad, text, _start(span), _end(span), keeps_blank=True)


def _block(head: str, span: Span, members: list[Line], pad: str) -> Iterator[Line]:
    if not members:
        yield Line(pad, f"{head} {{}}", _start(span), _end(span), keeps_blank=True)
        return
    yield Line(pad, f"{head} {{", _start(span), _start(span), keeps_blank=True)
    yield from members
    yield Line(pad, "}", _last_char(span), _last_char(span), closing=True)


def _clause(c: ControllerClause) -> str:
    if isinstance(c, PortsClause):
        return f"{c.keyword} {', '.join(n.name for n in c.names)};"
    if isinstance(c, TerminationClause):
        return f"{c.termination.value};"
    if isinstance(c, MayFailClause):
        return "may fail;"
    assert_never(c)


def _instance(d: InstanceDecl) -> str:
    return f"{d.name.name} instof {d.type_name.name}({', '.join(format_arg(a) for a in d.args)});"


def _alias(a: Alias) -> str:
    return f"{a.name.name} = {a.instance.name}, {a.port.name};"


def _conn(c: ConnDecl) -> str:
    return f"{c.src.name}, {c.src_port.name} -> {c.dst.name}, {c.dst_port.name};"


def _section(s: Section, depth: int, between: Comments) -> Iterator[Line]:
    pad = INDENT * depth
    inner = pad + INDENT
    if isinstance(s, HostSection):
        yield _member(pad, f"host({format_arg(s.host)})", s.span)
    elif isinstance(s, InstancesSection):
        members = [_member(inner, _instance(d), d.span) for d in s.instances]
        yield from _block("instantiated_processes", s.span, members, pad)
    elif isinstance(s, ExternalIoSection):
        yield from _block("external_io", s.span, [_member(inner, _alias(a), a.span) for a in s.aliases], pad)
    elif isinstance(s, ConnectionsSection):
        head = f"internal_connections({s.owner.name}, {s.label.name})"
        yield from _block(head, s.span, [_member(inner, _conn(c), c.span) for c in s.connections], pad)
    elif isinstance(s, EventActionsSection):
        body = [] if s.term is None else _term_rows(s.term, len(inner), inner, between)
        yield from _block("internal_event_actions", s.span, body, pad)
    elif isinstance(s, PropertiesSection):
        props = [_member(inner, _named(p), p.span) for p in s.properties]
        yield from _block("properties", s.span, props, pad)
    else:
        assert_never(s)


_Item = Import | ProcessDecl | ControllerDecl


def _item(item: _Item, between: Comments) -> Iterator[Line]:
    if isinstance(item, Import):
        yield _member("", f"import {format_string(item.path.value)};", item.span)
    elif isinstance(item, ControllerDecl):
        head = f"controller {item.name.name}({_params(item.params)})"
        yield from _block(head, item.span, [_member(INDENT, _clause(c), c.span) for c in item.clauses], "")
    elif isinstance(item, ProcessDecl):
        head = f"process {item.name.name}({_params(item.params)})"
        sections = [line for s in item.sections for line in _section(s, 1, between)]
        yield from _block(head, item.span, sections, "")
    else:
        assert_never(item)


def spec_lines(spec: Spec, comments: Comments = _NONE) -> list[Line]:
    """The lines of :func:`format_spec`, each with the source positions of what it prints.

    ``comments`` says where the source's comments are (a chain of operators with one
    between its operands breaks; see :func:`_breaks`).
    """
    lines: list[Line] = []
    prev: _Item | None = None
    for item in spec.items:
        if prev is not None and not (isinstance(prev, Import) and isinstance(item, Import)):
            here = lines[-1].end
            lines.append(Line("", "", here, here, blank=True))
        lines.extend(_item(item, comments))
        prev = item
    return lines


def format_spec(spec: Spec) -> str:
    """The canonical text of a spec (empty for an empty spec, else ending in a newline),
    without comments (:func:`semantics.formatting.format_source` keeps them).

    Consecutive imports stay together; every other item is separated by a blank line.
    """
    lines = spec_lines(spec)
    return "".join(f"{line.indent}{line.text}\n" if line.text else "\n" for line in lines)
