"""Terms, state formulas and properties as one line of text, in two styles.

This is the one-line half of the printer; :mod:`semantics.printer` (the module callers
import) re-exports it and adds the layout of whole specs. Terms are either parsed
(:class:`~semantics.syntax.Ref` / :class:`~semantics.syntax.BinOp`) or elaborated
(:class:`~semantics.model.Leaf` / :class:`~semantics.model.Bin`); both print the same.
Operator symbols, spacing, precedence and associativity come from
:mod:`semantics.operators`.

:attr:`Style.CANONICAL` uses the fewest parentheses that keep the tree: a child is
parenthesised when it binds looser than its parent, or equally tight on the side against
the associativity (``a, (b, c)`` keeps its parentheses because ``,`` groups to the left;
``(a : b) : c`` because ``:`` groups to the right), so ``parse(print_term(t)) == t``.
:attr:`Style.SHORT` is the form check messages quote: it also parenthesises a child of
another operator of the same level (``a : (b :; c)``) and every connective nested in a
state formula (``(running(a) && running(b)) || running(c)``), and quotes a
``formula "..."`` property's text as written, without re-escaping. :attr:`Style.GROUPED` is
what ``dca fmt`` writes: a compound operand whose operator differs from its parent's is
always parenthesised (``a, (b ; (c # d))``), so the grouping of mixed operators is on the
page and not only in the precedence table; chains of one operator stay unbracketed
(``a, b, c``). (Terms only: state formulas print as in :attr:`Style.CANONICAL`.)

Printing is iterative (an explicit stack): a 100,000-long chain ``a, a, a, ...`` is fine.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, assert_never

from semantics.model import Bin, Leaf, TermNode
from semantics.operators import OPERATORS, Op
from semantics.syntax import (
    Always,
    Arg,
    BinOp,
    BoolBin,
    BoolOp,
    EventPat,
    Formula,
    Ident,
    Never,
    Not,
    NumberLit,
    PathRef,
    Precedence,
    Property,
    Ref,
    Response,
    Running,
    RunsForever,
    StateFormula,
    StringLit,
    Term,
)

__all__ = [
    "AnyTerm",
    "Style",
    "format_arg",
    "format_formula",
    "format_property",
    "format_string",
    "format_term",
    "print_formula",
    "print_property",
    "print_term",
    "show_property",
    "show_term",
    "subterm_texts",
]


class Style(enum.Enum):
    """How much a term, formula or property printed on one line is parenthesised."""

    CANONICAL = "canonical"  #: the fewest parentheses that keep the tree
    SHORT = "short"  #: the form check messages quote: grouping spelled out within a level
    GROUPED = "grouped"  #: ``dca fmt``: every compound operand of another operator parenthesised


#: A parsed or an elaborated term.
AnyTerm = Term | TermNode

# Read once from the operator table: one dict look-up per node instead of a property call.
PRECEDENCE = {op: row.precedence for op, row in OPERATORS.items()}
RIGHT_ASSOC = {op: op.right_assoc for op in Op}
SEPARATOR = {op: row.separator for op, row in OPERATORS.items()}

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
    if isinstance(arg, NumberLit):
        return arg.text
    assert_never(arg)


def walk(root: Any, expand: Callable[[Any], list[Any]]) -> str:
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


# ---------------------------------------------------------------- terms
def leaf_text(t: Ref | Leaf) -> str:
    """``name`` or ``name[l1, l2]``."""
    if isinstance(t, Ref):
        name, labels = t.name.name, [x.name for x in t.labels]
    elif isinstance(t, Leaf):
        name, labels = t.child, list(t.labels)
    else:
        assert_never(t)
    return f"{name}[{', '.join(labels)}]" if labels else name


def needs_parens(parent: Op, child: AnyTerm, right: bool, style: Style = Style.CANONICAL) -> bool:
    """Whether ``child`` (the left or right operand of ``parent``) is parenthesised."""
    if isinstance(child, Ref | Leaf):
        return False
    if style is Style.GROUPED:
        return child.op is not parent or right != RIGHT_ASSOC[parent]
    p, c = PRECEDENCE[parent], PRECEDENCE[child.op]
    if c != p:
        return c < p
    if style is Style.SHORT and child.op is not parent:
        return True
    # Same level: keep parentheses on the side against the associativity.
    return right != RIGHT_ASSOC[parent]


def _term_pieces(t: AnyTerm, style: Style) -> list[Any]:
    if isinstance(t, Ref | Leaf):
        return [leaf_text(t)]
    if isinstance(t, BinOp | Bin):
        pieces: list[Any] = []
        if needs_parens(t.op, t.left, False, style):
            pieces += ["(", t.left, ")"]
        else:
            pieces.append(t.left)
        pieces.append(SEPARATOR[t.op])
        if needs_parens(t.op, t.right, True, style):
            pieces += ["(", t.right, ")"]
        else:
            pieces.append(t.right)
        return pieces
    assert_never(t)


def print_term(term: AnyTerm, style: Style = Style.CANONICAL) -> str:
    """An event-action term (parsed or elaborated) on one line, parenthesised per ``style``."""
    if isinstance(term, Ref | Leaf):
        return leaf_text(term)
    return walk(term, lambda t: _term_pieces(t, style))


def format_term(term: AnyTerm) -> str:
    """An event-action term on one line, with the fewest parentheses that keep its tree."""
    return print_term(term, Style.CANONICAL)


def show_term(term: AnyTerm) -> str:
    """A term as check messages quote it (:attr:`Style.SHORT`)."""
    return print_term(term, Style.SHORT)


# ------------------------------------------------------- abbreviated subterm texts
@dataclass(frozen=True)
class _Text:
    """The canonical text of a subterm, kept whole when short, else only its two ends."""

    head: str
    tail: str
    whole: bool


def subterm_texts(term: AnyTerm, max_len: int = 160, end: int = 60) -> list[str]:
    """:func:`format_term` of every subterm of ``term``, in pre-order (a node, then its
    left operand's subterms, then its right's), each longer than ``max_len`` abbreviated
    to its first and last ``end`` characters around ``" ... "``.

    Texts are composed bottom-up from the ends of the children's texts, so the cost is
    linear in the size of the term whatever its shape (printing every subterm in full
    would be quadratic for a long chain); a text of at most ``max_len`` characters is
    exactly the subterm's :func:`format_term`."""

    def whole(text: str) -> _Text:
        return _Text(text, text, True) if len(text) <= max_len else _Text(text[:end], text[-end:], False)

    def cat(parts: list[_Text]) -> _Text:
        if all(p.whole for p in parts):
            return whole("".join(p.head for p in parts))
        head = ""
        for p in parts:
            head += p.head
            if not p.whole or len(head) >= end:
                break
        tail = ""
        for p in reversed(parts):
            tail = p.tail + tail
            if not p.whole or len(tail) >= end:
                break
        return _Text(head[:end], tail[-end:], False)

    order: list[AnyTerm] = []
    stack: list[AnyTerm] = [term]
    while stack:
        node = stack.pop()
        order.append(node)
        if isinstance(node, BinOp | Bin):
            stack.append(node.right)
            stack.append(node.left)
    opening, closing = whole("("), whole(")")
    separator = {op: whole(text) for op, text in SEPARATOR.items()}
    built: list[_Text] = []  # the texts of the subterms just built, as a stack
    out = [""] * len(order)
    # Reverse pre-order: a node's right subterm, then its left, then the node itself.
    for i in range(len(order) - 1, -1, -1):
        node = order[i]
        if isinstance(node, Ref | Leaf):
            built.append(whole(leaf_text(node)))
        else:
            left, right = built.pop(), built.pop()
            parts: list[_Text] = []
            if needs_parens(node.op, node.left, False):
                parts += [opening, left, closing]
            else:
                parts.append(left)
            parts.append(separator[node.op])
            if needs_parens(node.op, node.right, True):
                parts += [opening, right, closing]
            else:
                parts.append(right)
            built.append(cat(parts))
        top = built[-1]
        out[i] = top.head if top.whole else f"{top.head} ... {top.tail}"
    return out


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
    if isinstance(f, Running):
        return _NOT_PREC + 1
    assert_never(f)


def _formula_pieces(f: StateFormula, style: Style, top: bool) -> list[Any]:
    """The pieces of one formula node; a nested connective is ``(f, False)``, so that
    :attr:`Style.SHORT` can tell the root from the rest."""
    if isinstance(f, Running):
        return [f"running({_path(f.path)})"]
    if isinstance(f, Not):
        if _prec(f.operand) < _NOT_PREC:
            return ["!(", (f.operand, True), ")"]
        return ["!", (f.operand, False)]
    if isinstance(f, BoolBin):
        p = _BOOL_PREC[f.op]
        right_assoc = f.op is BoolOp.IMPLIES
        lp, rp = _prec(f.left), _prec(f.right)
        short = style is Style.SHORT
        pieces: list[Any] = []
        if lp < p or (lp == p and (right_assoc or short)):
            pieces += ["(", (f.left, True), ")"]
        else:
            pieces.append((f.left, False))
        pieces.append(f" {f.op.value} ")
        if rp < p or (rp == p and (not right_assoc or short)):
            pieces += ["(", (f.right, True), ")"]
        else:
            pieces.append((f.right, False))
        if short and not top:
            return ["(", *pieces, ")"]
        return pieces
    assert_never(f)


def print_formula(formula: StateFormula, style: Style = Style.CANONICAL) -> str:
    """A state formula (``never``/``always``), parenthesised per ``style``.

    A child already parenthesised counts as a root: SHORT never doubles parentheses."""
    return walk((formula, True), lambda x: _formula_pieces(x[0], style, x[1]))


def format_formula(formula: StateFormula) -> str:
    """A state formula with the fewest parentheses that keep its tree."""
    return print_formula(formula, Style.CANONICAL)


def print_property(prop: Property, style: Style = Style.CANONICAL) -> str:
    """A property as a spec writes it, without its name and ``;``."""
    if isinstance(prop, RunsForever):
        return "runs forever"
    if isinstance(prop, Never):
        return f"never {print_formula(prop.formula, style)}"
    if isinstance(prop, Always):
        return f"always {print_formula(prop.formula, style)}"
    if isinstance(prop, Response):
        return f"after {_event(prop.trigger)} eventually {_event(prop.response)}"
    if isinstance(prop, Precedence):
        return f"{_event(prop.event)} only after {_event(prop.after)}"
    if isinstance(prop, Formula):
        if style is Style.SHORT:
            return f'formula "{prop.text.value}"'
        return f"formula {format_string(prop.text.value)}"
    assert_never(prop)


def format_property(prop: Property) -> str:
    """A property in :attr:`Style.CANONICAL`."""
    return print_property(prop, Style.CANONICAL)


def show_property(prop: Property) -> str:
    """A property as check messages quote it (:attr:`Style.SHORT`)."""
    return print_property(prop, Style.SHORT)
