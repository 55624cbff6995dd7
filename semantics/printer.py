"""AST -> text: the one printer of DCA terms, properties and specs.

Public API::

    format_spec(spec)                -> str        # a whole file, ending in one newline (``dca fmt``)
    term_lines(term, indent)         -> list[str]  # a term laid out to WIDTH columns
    print_term(term, style)          -> str        # an event-action term on one line
    print_formula(state, style)      -> str        # a state formula of a property
    print_property(prop, style)      -> str        # a property, without its name and ``;``
    format_term / format_formula / format_property # the same in Style.CANONICAL
    show_term / show_property        -> str        # the same in Style.SHORT, as messages quote
    subterm_texts(term)              -> list[str]  # every subterm's text, abbreviated
    format_string(value) / format_arg(arg)         # literals

The one-line forms and the two styles live in :mod:`semantics.oneline` (re-exported
here); this module lays out whole specs. Parsed and elaborated terms print the same.

The layout: items separated by a blank line; 4-space indentation; one declaration,
clause, connection or property per line; the underscore spellings of the section
keywords; the event-action term on one line inside its section when it fits in 100
columns, else one operand of its top-level chain a line (:func:`term_lines`); strings
re-escaped (``\\"`` ``\\\\`` ``\\n`` ``\\t``); numbers as written.

Parentheses (:attr:`Style.CANONICAL`) are the fewest that keep the tree, so, for every
AST whose names are identifiers, ``parse(format_spec(ast)) == ast`` and formatting is
idempotent. Printing is iterative, so terms and formulas of any depth print without
recursion: a 100,000-long chain ``a, a, a, ...`` is fine.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import assert_never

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
from semantics.syntax import (
    Alias,
    BinOp,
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
    "subterm_texts",
    "term_lines",
]

INDENT = "    "


# ---------------------------------------------------------------- term layout
#: The width the event actions are laid out to (the section's indentation included).
WIDTH = 100
_SUFFIX = {op: text.rstrip() for op, text in SEPARATOR.items()}
_MAX_BREAK_DEPTH = 20  # deeper groups stay on one line (and nothing recurses further)


def _term_paren(parent: Op, child: Term, right: bool) -> bool:
    return needs_parens(parent, child, right)


def _operands(t: BinOp) -> list[tuple[Term, bool, str]]:
    """The chain of operands at the level of ``t``'s operator, iteratively: for a
    left-grouping operator the left spine of the same operator, for ``:``/``:;`` the right
    spine of that level. Each with whether it needs parentheses and the operator after it."""
    out: list[tuple[Term, bool, str]] = []
    if not RIGHT_ASSOC[t.op]:
        node: Term = t
        rights: list[Term] = []
        while isinstance(node, BinOp) and node.op is t.op:
            rights.append(node.right)
            node = node.left
        out.append((node, _term_paren(t.op, node, right=False), _SUFFIX[t.op]))
        for r in reversed(rights):
            out.append((r, _term_paren(t.op, r, right=True), _SUFFIX[t.op]))
    else:
        node = t
        parent = t.op
        while isinstance(node, BinOp) and RIGHT_ASSOC[node.op]:
            out.append((node.left, _term_paren(node.op, node.left, right=False), _SUFFIX[node.op]))
            parent = node.op
            node = node.right
        # The spine ends in an operand of a looser operator (``a : (b, c)``): it keeps its
        # parentheses, exactly as on one line, or the broken layout would parse as another tree.
        out.append((node, _term_paren(parent, node, right=True), ""))
    last, paren, _ = out[-1]
    out[-1] = (last, paren, "")
    return out


def _flat_lengths(term: Term) -> dict[int, int]:
    """``len(format_term(x))`` for every node ``x`` of ``term`` (by ``id``), in one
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
    """The term laid out in lines: on one line when it fits in :data:`WIDTH` (counting
    ``indent``), else one operand of its top-level chain a line; an operand that does not
    fit either goes between a `(` and a `)` on lines of their own, indented by four, and
    is laid out the same way. An operand that needs parentheses on one line keeps them
    on its own line, so the broken text parses back to the same tree and the layout is
    a function of the tree alone (formatting is idempotent). (The `(`/`)` lines may be
    more than the fewest, which the one-line form keeps to; the tree is the same.)"""
    return _lines(term, indent, _flat_lengths(term), 0)


def _lines(term: Term, indent: int, lengths: dict[int, int], depth: int) -> list[str]:
    if indent + lengths[id(term)] <= WIDTH or not isinstance(term, BinOp) or depth >= _MAX_BREAK_DEPTH:
        return [format_term(term)]
    lines: list[str] = []
    for x, paren, sep in _operands(term):
        if indent + lengths[id(x)] + len(sep) + (2 if paren else 0) <= WIDTH or not isinstance(x, BinOp):
            flat = format_term(x)
            lines.append(f"({flat}){sep}" if paren else flat + sep)
        else:
            lines.append("(")
            lines.extend(INDENT + ln for ln in _lines(x, indent + len(INDENT), lengths, depth + 1))
            lines.append(")" + sep)
    return lines


def _named(p: NamedProperty) -> str:
    body = format_property(p.prop)
    return f"{p.name.name}: {body};" if p.name is not None else f"{body};"


# ---------------------------------------------------------------- declarations
def _params(params: tuple[Ident, ...]) -> str:
    return ", ".join(p.name for p in params)


def _block(head: str, lines: list[str], depth: int) -> Iterator[str]:
    pad = INDENT * depth
    if not lines:
        yield f"{pad}{head} {{}}"
        return
    yield f"{pad}{head} {{"
    inner = INDENT * (depth + 1)
    for line in lines:
        yield f"{inner}{line}"
    yield f"{pad}}}"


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


def _section(s: Section, depth: int) -> Iterator[str]:
    pad = INDENT * depth
    if isinstance(s, HostSection):
        yield f"{pad}host({format_arg(s.host)})"
    elif isinstance(s, InstancesSection):
        yield from _block("instantiated_processes", [_instance(d) for d in s.instances], depth)
    elif isinstance(s, ExternalIoSection):
        yield from _block("external_io", [_alias(a) for a in s.aliases], depth)
    elif isinstance(s, ConnectionsSection):
        conns = [f"{c.src.name}, {c.src_port.name} -> {c.dst.name}, {c.dst_port.name};"
                 for c in s.connections]
        yield from _block(f"internal_connections({s.owner.name}, {s.label.name})", conns, depth)
    elif isinstance(s, EventActionsSection):
        body = [] if s.term is None else term_lines(s.term, len(INDENT) * (depth + 1))
        yield from _block("internal_event_actions", body, depth)
    elif isinstance(s, PropertiesSection):
        yield from _block("properties", [_named(p) for p in s.properties], depth)
    else:
        assert_never(s)


_Item = Import | ProcessDecl | ControllerDecl


def _item(item: _Item) -> Iterator[str]:
    if isinstance(item, Import):
        yield f"import {format_string(item.path.value)};"
    elif isinstance(item, ControllerDecl):
        yield from _block(f"controller {item.name.name}({_params(item.params)})",
                          [_clause(c) for c in item.clauses], 0)
    elif isinstance(item, ProcessDecl):
        head = f"process {item.name.name}({_params(item.params)})"
        if not item.sections:
            yield f"{head} {{}}"
            return
        yield f"{head} {{"
        for s in item.sections:
            yield from _section(s, 1)
        yield "}"
    else:
        assert_never(item)


def format_spec(spec: Spec) -> str:
    """The canonical text of a spec (empty for an empty spec, else ending in a newline).

    Consecutive imports stay together; every other item is separated by a blank line.
    """
    chunks: list[str] = []
    prev: _Item | None = None
    for item in spec.items:
        if prev is not None:
            chunks.append("\n" if isinstance(prev, Import) and isinstance(item, Import) else "\n\n")
        chunks.append("\n".join(_item(item)))
        prev = item
    return "".join(chunks) + ("\n" if chunks else "")
