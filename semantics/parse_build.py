"""The parser's rule callbacks: each grammar rule's tokens and values -> an AST node.

Internal to the parser (:mod:`semantics.parse`). :class:`Build` has one method per rule
of ``grammar.lark`` (``keep_all_tokens``: the positions in its argument follow the
rule); both the fast driver and lark's own loop call them, so the two build the same
trees. Spans run from a node's first token to its last, parentheses around an operand
included (:func:`span_of`).
"""

from __future__ import annotations

import re
from typing import Any

from semantics.parse_lexer import ESCAPES, STATE, Tok
from semantics.span import Span
from semantics.syntax import (
    Alias,
    Always,
    Arg,
    BinOp,
    BoolBin,
    BoolOp,
    ConnDecl,
    ConnectionsSection,
    ControllerDecl,
    EventActionsSection,
    EventKind,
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
    NumberLit,
    Op,
    PathRef,
    PortsClause,
    Precedence,
    ProcessDecl,
    PropertiesSection,
    Ref,
    Response,
    Running,
    RunsForever,
    Spec,
    StringLit,
    Term,
    Termination,
    TerminationClause,
)


def _tok_span(t: Tok) -> Span:
    return Span(STATE.file, t.line, t.column, t.end_line, t.end_column)  # type: ignore[arg-type]


def _span(first: Any, last: Any) -> Span:
    """The span from the start of ``first`` to the end of ``last`` (tokens or AST nodes),
    the parentheses around a node included: ``c # (a ; b)`` ends at its `)`."""
    if isinstance(first, Tok):
        line, col = first.line, first.column
    else:
        p = STATE.parens.get(id(first))
        if p is not None and p[0] is first:
            line, col = p[1].line, p[1].column
        else:
            s = first.span
            line, col = s.line, s.column
    if isinstance(last, Tok):
        end_line, end_col = last.end_line, last.end_column
    else:
        p = STATE.parens.get(id(last))
        if p is not None and p[0] is last:
            end_line, end_col = p[2].end_line, p[2].end_column
        else:
            s = last.span
            end_line, end_col = s.end_line, s.end_column
    return Span(STATE.file, line, col, end_line, end_col)  # type: ignore[arg-type]


def _ident(t: Tok) -> Ident:
    return Ident(t.value, _tok_span(t))


_ESCAPE_RE = re.compile(r'\\(["\\nt])')


def decode_string(literal: str) -> str:
    """The value of a string literal as written (quotes included); escapes resolved."""
    body = literal[1:-1]
    if "\\" not in body:
        return body
    return _ESCAPE_RE.sub(lambda m: ESCAPES[m.group(1)], body)


def _arg(t: Tok) -> Arg:
    if t.type == "NAME":
        return Ident(t.value, _tok_span(t))
    if t.type == "STRING":
        return StringLit(decode_string(t.value), _tok_span(t))
    return NumberLit(t.value, _tok_span(t))


def _opt_tuple(children: list[Any], i: int) -> tuple[tuple[Any, ...], int]:
    """An optional list (``params?``/``args?``) at position ``i``: its items and the next index."""
    c = children[i]
    if isinstance(c, tuple):
        return c, i + 1
    return (), i


class Build:
    """Rule callbacks, called by lark at each reduction with all the rule's tokens and values.

    Positions in ``c`` follow the rules of ``grammar.lark`` (``keep_all_tokens``).
    """

    # ------------------------------------------------------------ top level
    def start(self, c: list[Any]) -> Spec:
        return Spec(tuple(c), file=STATE.file)

    def term_only(self, c: list[Any]) -> Term:
        return c[0]  # type: ignore[no-any-return]

    def import_decl(self, c: list[Any]) -> Import:
        return Import(StringLit(decode_string(c[1].value), _tok_span(c[1])), _span(c[0], c[-1]))

    # ------------------------------------------------------------ controllers
    def controller(self, c: list[Any]) -> ControllerDecl:
        params, i = _opt_tuple(c, 3)
        return ControllerDecl(_ident(c[1]), params, tuple(c[i + 2 : -1]), _span(c[0], c[-1]))

    def params(self, c: list[Any]) -> tuple[Ident, ...]:
        return tuple(_ident(t) for t in c[::2])

    name_list = params
    labels = params

    def ports_clause(self, c: list[Any]) -> PortsClause:
        return PortsClause(c[0].value, c[1], _span(c[0], c[-1]))

    def terminates(self, c: list[Any]) -> TerminationClause:
        return TerminationClause(Termination.TERMINATES, _span(c[0], c[-1]))

    def may_terminate(self, c: list[Any]) -> TerminationClause:
        return TerminationClause(Termination.MAY_TERMINATE, _span(c[0], c[-1]))

    def runs_forever_clause(self, c: list[Any]) -> TerminationClause:
        return TerminationClause(Termination.RUNS_FOREVER, _span(c[0], c[-1]))

    def may_fail(self, c: list[Any]) -> MayFailClause:
        return MayFailClause(_span(c[0], c[-1]))

    # ------------------------------------------------------------ processes
    def process(self, c: list[Any]) -> ProcessDecl:
        params, i = _opt_tuple(c, 3)
        return ProcessDecl(_ident(c[1]), params, tuple(c[i + 2 : -1]), _span(c[0], c[-1]))

    def host_section(self, c: list[Any]) -> HostSection:
        return HostSection(_arg(c[2]), _span(c[0], c[-1]))

    def instances(self, c: list[Any]) -> InstancesSection:
        return InstancesSection(tuple(c[2:-1]), _span(c[0], c[-1]))

    def inst_decl(self, c: list[Any]) -> InstanceDecl:
        args, _ = _opt_tuple(c, 4)
        return InstanceDecl(_ident(c[0]), _ident(c[2]), args, _span(c[0], c[-1]))

    def args(self, c: list[Any]) -> tuple[Arg, ...]:
        return tuple(_arg(t) for t in c[::2])

    def external_io(self, c: list[Any]) -> ExternalIoSection:
        return ExternalIoSection(tuple(c[2:-1]), _span(c[0], c[-1]))

    def alias(self, c: list[Any]) -> Alias:
        return Alias(_ident(c[0]), _ident(c[2]), _ident(c[4]), _span(c[0], c[-1]))

    def connections(self, c: list[Any]) -> ConnectionsSection:
        return ConnectionsSection(_ident(c[2]), _ident(c[4]), tuple(c[7:-1]), _span(c[0], c[-1]))

    def conn(self, c: list[Any]) -> ConnDecl:
        return ConnDecl(_ident(c[0]), _ident(c[2]), _ident(c[4]), _ident(c[6]), _span(c[0], c[-1]))

    def event_actions(self, c: list[Any]) -> EventActionsSection:
        return EventActionsSection(c[2] if len(c) == 4 else None, _span(c[0], c[-1]))

    # ------------------------------------------------------------ terms
    def par(self, c: list[Any]) -> BinOp:
        return BinOp(Op.PAR, c[0], c[2], _span(c[0], c[2]))

    def seq(self, c: list[Any]) -> BinOp:
        return BinOp(Op.SEQ, c[0], c[2], _span(c[0], c[2]))

    def dis(self, c: list[Any]) -> BinOp:
        return BinOp(Op.DIS, c[0], c[2], _span(c[0], c[2]))

    def cond(self, c: list[Any]) -> BinOp:
        return BinOp(Op.COND, c[0], c[2], _span(c[0], c[2]))

    def rec(self, c: list[Any]) -> BinOp:
        return BinOp(Op.REC, c[0], c[2], _span(c[0], c[2]))

    def paren(self, c: list[Any]) -> Any:
        # The node keeps the span of what is inside; the parentheses are recorded for its
        # parent's span (nested parentheses: the outermost pair is reduced last, and wins).
        STATE.parens[id(c[1])] = (c[1], c[0], c[2])
        return c[1]

    def ref(self, c: list[Any]) -> Ref:
        if len(c) == 1:
            name = _ident(c[0])
            return Ref(name, (), name.span)
        return Ref(_ident(c[0]), c[2], _span(c[0], c[-1]))

    # ------------------------------------------------------------ properties
    def properties(self, c: list[Any]) -> PropertiesSection:
        return PropertiesSection(tuple(c[2:-1]), _span(c[0], c[-1]))

    def named_prop(self, c: list[Any]) -> NamedProperty:
        if len(c) == 4:
            return NamedProperty(_ident(c[0]), c[2], _span(c[0], c[-1]))
        return NamedProperty(None, c[0], _span(c[0], c[-1]))

    def p_runs_forever(self, c: list[Any]) -> RunsForever:
        return RunsForever(_span(c[0], c[-1]))

    def p_never(self, c: list[Any]) -> Never:
        return Never(c[1], _span(c[0], c[-1]))

    def p_always(self, c: list[Any]) -> Always:
        return Always(c[1], _span(c[0], c[-1]))

    def p_response(self, c: list[Any]) -> Response:
        return Response(c[1], c[3], _span(c[0], c[-1]))

    def p_precedence(self, c: list[Any]) -> Precedence:
        return Precedence(c[0], c[3], _span(c[0], c[-1]))

    def p_formula(self, c: list[Any]) -> Formula:
        return Formula(StringLit(decode_string(c[1].value), _tok_span(c[1])), _span(c[0], c[-1]))

    def s_implies(self, c: list[Any]) -> BoolBin:
        return BoolBin(BoolOp.IMPLIES, c[0], c[2], _span(c[0], c[2]))

    def s_or(self, c: list[Any]) -> BoolBin:
        return BoolBin(BoolOp.OR, c[0], c[2], _span(c[0], c[2]))

    def s_and(self, c: list[Any]) -> BoolBin:
        return BoolBin(BoolOp.AND, c[0], c[2], _span(c[0], c[2]))

    def s_neg(self, c: list[Any]) -> Not:
        return Not(c[1], _span(c[0], c[1]))

    def s_running(self, c: list[Any]) -> Running:
        return Running(c[2], _span(c[0], c[-1]))

    def event(self, c: list[Any]) -> EventPat:
        return EventPat(EventKind(c[0].value), c[2], _span(c[0], c[-1]))

    def path(self, c: list[Any]) -> PathRef:
        return PathRef(tuple(_ident(t) for t in c[::2]), _span(c[0], c[-1]))

