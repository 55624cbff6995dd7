"""AST -> text: the canonical layout of DCA specs (``dca fmt``).

Public API::

    format_spec(spec)     -> str   # a whole file, ending in one newline
    format_term(term)     -> str   # an event-action term on one line
    format_formula(state) -> str   # a state formula of a property

The layout: items separated by a blank line; 4-space indentation; one declaration, clause,
connection or property per line; the underscore spellings of the section keywords; the
event-action term on one line inside its section when it fits in 100 columns, else one
operand of its top-level chain a line (:func:`term_lines`); strings re-escaped (``\\"``
``\\\\`` ``\\n`` ``\\t``); numbers as written.

Parentheses are the fewest that keep the tree: a child is parenthesised when it binds
looser than its parent, or equally tight on the side against the associativity
(``a, (b, c)`` keeps its parentheses because ``,`` groups to the left; ``(a : b) : c``
because ``:`` groups to the right). Hence, for every AST whose names are identifiers,
``parse(format_spec(ast)) == ast`` and formatting is idempotent.

Printing is iterative (an explicit stack), so terms and formulas of any depth print
without recursion: a 100,000-long chain ``a, a, a, ...`` is fine.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

from semantics.syntax import (
    Alias,
    Always,
    Arg,
    BinOp,
    BoolBin,
    BoolOp,
    ConnectionsSection,
    ControllerClause,
    ControllerDecl,
    EventActionsSection,
    EventPat,
    ExternalIoSection,
    Formula,
    HostSection,
    Ident,
    Import,
    InstanceDecl,
    InstancesSection,
    MayFailClause,
    NamedProperty,
    Never,
    Not,
    Op,
    PathRef,
    PortsClause,
    Precedence,
    ProcessDecl,
    PropertiesSection,
    Property,
    Ref,
    Response,
    Running,
    RunsForever,
    Section,
    Spec,
    StateFormula,
    StringLit,
    Term,
    TerminationClause,
)

__all__ = [
    "format_arg",
    "format_formula",
    "format_property",
    "format_spec",
    "format_string",
    "format_term",
    "term_lines",
]

INDENT = "    "

# Op.precedence and Op.right_assoc, looked up once (the properties build a dict per call).
_PREC = {op: op.precedence for op in Op}
_RIGHT = {op: op.right_assoc for op in Op}
_SPACED = {Op.PAR: ", ", Op.SEQ: " ; ", Op.DIS: " # ", Op.COND: " : ", Op.REC: " :; "}

#: Binding strength of the state-formula operators (``!`` binds tightest, then atoms).
_BOOL_PREC = {BoolOp.IMPLIES: 0, BoolOp.OR: 1, BoolOp.AND: 2}
_NOT_PREC = 3


def format_string(value: str) -> str:
    """A string literal whose decoded value is ``value``."""
    escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
    return f'"{escaped}"'


def format_arg(arg: Arg) -> str:
    if isinstance(arg, Ident):
        return arg.name
    if isinstance(arg, StringLit):
        return format_string(arg.value)
    return arg.text


# ---------------------------------------------------------------- terms
def _ref(r: Ref) -> str:
    if r.labels:
        return f"{r.name.name}[{', '.join(x.name for x in r.labels)}]"
    return r.name.name


def _term_paren(parent: Op, child: Term, right: bool) -> bool:
    """Whether ``child`` (left or right operand of ``parent``) needs parentheses."""
    if not isinstance(child, BinOp):
        return False
    p, c = _PREC[parent], _PREC[child.op]
    if c != p:
        return c < p
    # Same level: keep parentheses on the side against the associativity.
    return right != _RIGHT[parent]


def _walk(root: Any, expand: Callable[[Any], list[Any]]) -> str:
    """Print iteratively: ``expand(node)`` gives the pieces of a node, strings and child
    nodes, left to right; an explicit stack replaces recursion."""
    out: list[str] = []
    stack: list[Any] = [root]
    while stack:
        x = stack.pop()
        if isinstance(x, str):
            out.append(x)
        else:
            stack.extend(reversed(expand(x)))
    return "".join(out)


def _term_pieces(t: Any) -> list[Any]:
    if isinstance(t, Ref):
        return [_ref(t)]
    assert isinstance(t, BinOp), t
    pieces: list[Any] = []
    if _term_paren(t.op, t.left, right=False):
        pieces += ["(", t.left, ")"]
    else:
        pieces.append(t.left)
    pieces.append(_SPACED[t.op])
    if _term_paren(t.op, t.right, right=True):
        pieces += ["(", t.right, ")"]
    else:
        pieces.append(t.right)
    return pieces


def format_term(term: Term) -> str:
    """An event-action term on one line, with the fewest parentheses that keep its tree."""
    if isinstance(term, Ref):
        return _ref(term)
    return _walk(term, _term_pieces)


#: The width the event actions are laid out to (the section's indentation included).
WIDTH = 100
_SUFFIX = {Op.PAR: ",", Op.SEQ: " ;", Op.DIS: " #", Op.COND: " :", Op.REC: " :;"}
_MAX_BREAK_DEPTH = 20  # deeper groups stay on one line (and nothing recurses further)


def _operands(t: BinOp) -> list[tuple[Term, bool, str]]:
    """The chain of operands at the level of ``t``'s operator, iteratively: for a
    left-grouping operator the left spine of the same operator, for ``:``/``:;`` the right
    spine of that level. Each with whether it needs parentheses and the operator after it."""
    out: list[tuple[Term, bool, str]] = []
    if not _RIGHT[t.op]:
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
        while isinstance(node, BinOp) and _RIGHT[node.op]:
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
            lengths[id(node)] = len(_ref(node))
        elif done:
            n = lengths[id(node.left)] + len(_SPACED[node.op]) + lengths[id(node.right)]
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


# ---------------------------------------------------------------- properties
def _path(p: PathRef) -> str:
    return ".".join(x.name for x in p.parts)


def _event(e: EventPat) -> str:
    return f"{e.kind.value}({_path(e.path)})"


def _prec(f: StateFormula) -> int:
    if isinstance(f, BoolBin):
        return _BOOL_PREC[f.op]
    if isinstance(f, Not):
        return _NOT_PREC
    return _NOT_PREC + 1


def _formula_pieces(f: Any) -> list[Any]:
    if isinstance(f, Running):
        return [f"running({_path(f.path)})"]
    if isinstance(f, Not):
        if _prec(f.operand) < _NOT_PREC:
            return ["!(", f.operand, ")"]
        return ["!", f.operand]
    assert isinstance(f, BoolBin), f
    p = _BOOL_PREC[f.op]
    right_assoc = f.op is BoolOp.IMPLIES
    pieces: list[Any] = []
    lp = _prec(f.left)
    if lp < p or (lp == p and right_assoc):
        pieces += ["(", f.left, ")"]
    else:
        pieces.append(f.left)
    pieces.append(f" {f.op.value} ")
    rp = _prec(f.right)
    if rp < p or (rp == p and not right_assoc):
        pieces += ["(", f.right, ")"]
    else:
        pieces.append(f.right)
    return pieces


def format_formula(formula: StateFormula) -> str:
    """A state formula (``never``/``always``) with the fewest parentheses that keep its tree."""
    return _walk(formula, _formula_pieces)


def format_property(prop: Property) -> str:
    if isinstance(prop, RunsForever):
        return "runs forever"
    if isinstance(prop, Never):
        return f"never {format_formula(prop.formula)}"
    if isinstance(prop, Always):
        return f"always {format_formula(prop.formula)}"
    if isinstance(prop, Response):
        return f"after {_event(prop.trigger)} eventually {_event(prop.response)}"
    if isinstance(prop, Precedence):
        return f"{_event(prop.event)} only after {_event(prop.after)}"
    assert isinstance(prop, Formula), prop
    return f"formula {format_string(prop.text.value)}"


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
    assert isinstance(c, MayFailClause), c
    return "may fail;"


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
    else:
        assert isinstance(s, PropertiesSection), s
        yield from _block("properties", [_named(p) for p in s.properties], depth)


_Item = Import | ProcessDecl | ControllerDecl


def _item(item: _Item) -> Iterator[str]:
    if isinstance(item, Import):
        yield f"import {format_string(item.path.value)};"
    elif isinstance(item, ControllerDecl):
        yield from _block(f"controller {item.name.name}({_params(item.params)})",
                          [_clause(c) for c in item.clauses], 0)
    else:
        assert isinstance(item, ProcessDecl), item
        head = f"process {item.name.name}({_params(item.params)})"
        if not item.sections:
            yield f"{head} {{}}"
            return
        yield f"{head} {{"
        for s in item.sections:
            yield from _section(s, 1)
        yield "}"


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
