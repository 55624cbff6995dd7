"""Text -> AST: the DCA parser (``shared/dca-language.md`` §2, plus the ``properties`` extension).

Public API::

    parse(text, file="<string>")      -> (Spec | None, diagnostics)
    parse_term(text, file="<string>") -> (Term | None, diagnostics)
    read_source(path)                 -> (text | None, diagnostics)
    parse_file(path)                  -> (Spec | None, diagnostics, text | None)

None of them raises on bad input: every problem becomes a :class:`~semantics.diagnostics.Diagnostic`
(``E0001``/``E0002`` reading, ``E0101``–``E0105`` syntax). The first syntax error is reported;
the parser does not try to recover and report more. The result is ``None`` exactly when
there is an error.

How it works. The grammar is ``semantics/grammar.lark``: lark builds its LALR(1) table
once per process. A contextual lexer of our own (:class:`_Lexer`, one regular expression
made from the grammar's terminals) feeds a small LALR driver (:class:`_Driver`) that runs
the rule callbacks of :class:`_Build` while it reduces, so no parse tree is built, and
nothing recurses on the depth of the input: operator chains of any length (``a, a, a,
...`` 100,000 long) parse into a left-deep tree. When the input has an error, lark's own
parser loop re-parses it to describe the error from its state. (The driver exists for
speed: lark's loop is about 1.5x slower on large specs; a test checks both build the same
trees.) The cyclic garbage collector is paused while a parse runs.

Parentheses may nest :data:`MAX_NESTING` (10,000) deep; deeper is ``E0105`` (the limit
bounds the parser's stacks on hostile input such as a file of ten million ``(``). The
trees themselves may be arbitrarily deep (a long chain is), so later phases should walk
terms with an explicit stack; note that the dataclasses' own ``==``, ``hash`` and
``repr`` recurse, and so fail on trees deeper than Python's recursion limit.

Keywords. These words are keywords *only where the grammar can accept them*, because the
contextual lexer looks for a keyword only in a state that expects it::

    import controller process host instof
    instantiated_processes instantiated-processes external_io external-io
    internal_connections internal-connections internal_event_actions internal-event-actions
    inputs outputs needs uses terminates may terminate runs forever fail
    properties never always after eventually only formula running start stop done

So an instance, port, type, parameter or label may be called ``done`` or ``process``. The one
place where a keyword cannot be a name is a property's name: ``runs``, ``never``, ``always``,
``after``, ``formula``, ``start``, ``stop``, ``done`` and ``fail`` begin a property, so
``never: ...`` is read as the keyword. A keyword is a whole word: ``mayfail`` is one name
(and an error where a clause belongs), never ``may fail``.

Lexical details: identifiers ``[A-Za-z_][A-Za-z0-9_]*``; numbers ``-?digits(.digits)?`` with
an optional exponent, kept as written; strings ``"..."`` on one line with the escapes
``\\"`` ``\\\\`` ``\\n`` ``\\t`` (any other escape, or a raw newline, is an error); comments
``// ...`` and ``/* ... */`` (not nested). A leading byte-order mark is ignored by
:func:`read_source`.

Spans: 1-based lines and columns, ``end_column`` exclusive, from the node's first token to
its last (a term in parentheses has the span of what is inside them).
"""

from __future__ import annotations

import difflib
import gc
import itertools
import os
import re
import threading
from collections.abc import Iterator
from importlib import resources
from typing import Any

from lark import Lark, Tree
from lark.common import LexerConf
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.lexer import Lexer

from semantics.diagnostics import Diagnostic, error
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

__all__ = ["MAX_NESTING", "parse", "parse_file", "parse_term", "read_source"]

#: Deepest nesting of parentheses accepted; one more is ``E0105``.
MAX_NESTING = 10_000

_ESCAPES = {'"': '"', "\\": "\\", "n": "\n", "t": "\t"}
_ESCAPE_RE = re.compile(r'\\(["\\nt])')


class _Tok:
    """A token. Lighter than lark's ``Token`` (a ``str`` subclass): the parser only reads
    ``type``, and the rule callbacks the value and the position."""

    __slots__ = ("column", "end_column", "end_line", "end_pos", "line", "start_pos", "type", "value")

    def __init__(self, type_: str, value: str, start_pos: int, line: int, column: int, end_pos: int) -> None:
        self.type = type_
        self.value = value
        self.start_pos = start_pos
        self.line = line
        self.column = column
        self.end_line = line
        self.end_column = column + (end_pos - start_pos)
        self.end_pos = end_pos

    def __repr__(self) -> str:
        return f"_Tok({self.type!r}, {self.value!r}, {self.line}:{self.column})"


class _TooDeep(Exception):
    """Raised by the lexer when parentheses nest deeper than :data:`MAX_NESTING`."""

    def __init__(self, token: _Tok) -> None:
        super().__init__("nesting too deep")
        self.token = token


class _State(threading.local):
    """Per-thread parse state: the lexer and the rule callbacks read it."""

    def __init__(self) -> None:
        self.file = "<string>"
        self.text = ""


_STATE = _State()


class _Lexer(Lexer):
    """The contextual lexer of the grammar, in one regular expression.

    It is lark's contextual lexer in effect: a word is a keyword only when the parser's
    current state accepts that keyword, else a NAME; a keyword glued to more letters
    (``mayfail``) is one NAME, which the parser then reports. It is faster than lark's
    (one match per token, light tokens) and counts parentheses for :data:`MAX_NESTING`.
    The token patterns come from the grammar's own terminals, so there is one definition.
    """

    __future_interface__ = 2

    def __init__(self, conf: LexerConf) -> None:
        terms = {t.name: t for t in conf.terminals}
        self.keywords: dict[str, str] = {}
        self.punct: dict[str, str] = {}
        hyphens: dict[str, str] = {}
        for t in conf.terminals:
            if t.pattern.type != "str":
                continue
            v = str(t.pattern.value)
            if v[0].isalpha():
                (hyphens if "-" in v else self.keywords)[v] = t.name
            else:
                self.punct[v] = t.name
        self.keywords.update(hyphens)

        def rx(name: str) -> str:
            return str(terms[name].pattern.to_regexp())

        by_len = sorted(self.punct, key=len, reverse=True)
        hy = sorted(hyphens, key=len, reverse=True)
        # Atomic: a token must never be found by backtracking into a comment.
        ignore = "(?>(?:" + "|".join(f"(?:{rx(n)})" for n in conf.ignore) + ")*)"
        self.ignore = re.compile(ignore)
        # One match per token: the whitespace and comments before it, then the token.
        self.pattern = re.compile(
            ignore + "(?:" + "|".join([
                "(?P<HYPHEN>(?:" + "|".join(map(re.escape, hy)) + ")(?![A-Za-z0-9_]))",
                f"(?P<NAME>{rx('NAME')})",
                f"(?P<STRING>{rx('STRING')})",
                "(?P<PUNCT>" + "|".join(map(re.escape, by_len)) + ")",
                f"(?P<NUMBER>{rx('NUMBER')})",
            ]) + ")"
        )

    def lex(self, lexer_state: Any, parser_state: Any) -> Iterator[_Tok]:  # type: ignore[override]
        """Lark's lexer interface (the slow path, used to report errors)."""
        return self.tokens(_STATE.text, parser_state.parse_conf.states, parser_state.state_stack)

    def tokens(self, text: str, states: Any, stack: list[Any]) -> Iterator[_Tok]:
        """The tokens of ``text``; ``states[stack[-1]]`` is what the parser accepts next."""
        n = len(text)
        pos = 0
        line = 1
        line_start = 0
        depth = 0
        match = self.pattern.match
        keywords = self.keywords
        punct = self.punct
        while pos < n:
            m = match(text, pos)
            if m is None:
                # Only whitespace and comments left, or a character no token starts with.
                start = self.ignore.match(text, pos).end()  # type: ignore[union-attr]
                if start == n:
                    return
                nl = text.count("\n", pos, start)
                if nl:
                    line += nl
                    line_start = text.rfind("\n", pos, start) + 1
                raise UnexpectedCharacters(text, start, line, start - line_start + 1)
            kind = m.lastgroup
            start = m.start(kind)  # type: ignore[arg-type]
            if start != pos:
                nl = text.count("\n", pos, start)
                if nl:
                    line += nl
                    line_start = text.rfind("\n", pos, start) + 1
                pos = start
            end = m.end()
            value = m.group(kind)  # type: ignore[arg-type]
            if kind == "NAME":
                kw = keywords.get(value)  # a keyword only where the parser accepts it
                kind = kw if kw is not None and kw in states[stack[-1]] else "NAME"
            elif kind == "PUNCT":
                kind = punct[value]
                if kind == "LPAR":
                    depth += 1
                    if depth > MAX_NESTING:
                        raise _TooDeep(_Tok(kind, value, pos, line, pos - line_start + 1, end))
                elif kind == "RPAR":
                    depth -= 1
            elif kind == "HYPHEN":
                kind = keywords[value]
            yield _Tok(kind, value, pos, line, pos - line_start + 1, end)  # type: ignore[arg-type]
            pos = end


def _tok_span(t: _Tok) -> Span:
    return Span(_STATE.file, t.line, t.column, t.end_line, t.end_column)  # type: ignore[arg-type]


def _span(first: Any, last: Any) -> Span:
    """The span from the start of ``first`` to the end of ``last`` (tokens or AST nodes)."""
    if isinstance(first, _Tok):
        line, col = first.line, first.column
    else:
        s = first.span
        line, col = s.line, s.column
    if isinstance(last, _Tok):
        end_line, end_col = last.end_line, last.end_column
    else:
        s = last.span
        end_line, end_col = s.end_line, s.end_column
    return Span(_STATE.file, line, col, end_line, end_col)  # type: ignore[arg-type]


def _ident(t: _Tok) -> Ident:
    return Ident(t.value, _tok_span(t))


def decode_string(literal: str) -> str:
    """The value of a string literal as written (quotes included); escapes resolved."""
    body = literal[1:-1]
    if "\\" not in body:
        return body
    return _ESCAPE_RE.sub(lambda m: _ESCAPES[m.group(1)], body)


def _arg(t: _Tok) -> Arg:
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


class _Build:
    """Rule callbacks, called by lark at each reduction with all the rule's tokens and values.

    Positions in ``c`` follow the rules of ``grammar.lark`` (``keep_all_tokens``).
    """

    # ------------------------------------------------------------ top level
    def start(self, c: list[Any]) -> Spec:
        return Spec(tuple(c), file=_STATE.file)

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


def _grammar_text() -> str:
    return resources.files("semantics").joinpath("grammar.lark").read_text(encoding="utf-8")


_LOCK = threading.Lock()
_PARSER: Lark | None = None


def _parser() -> Lark:
    """The lark parser, built once per process (building it costs ~0.1 s)."""
    global _PARSER
    with _LOCK:
        if _PARSER is None:
            _PARSER = Lark(
                _grammar_text(),
                parser="lalr",
                lexer=_Lexer,
                start=["start", "term_only"],
                keep_all_tokens=True,
                propagate_positions=False,
                maybe_placeholders=False,
                transformer=_Build(),  # type: ignore[arg-type]
            )
        return _PARSER


class _Fail(Exception):
    """The fast path met a syntax error: lark's own loop re-parses to describe it."""


#: How a rule's value is made from its children (see :class:`_Driver`).
_PASS, _CALL, _SPLICE_CALL, _HELPER = range(4)


class _Driver:
    """An LALR driver over lark's parse table, for valid input.

    lark's loop wraps every rule callback in two or three helper calls and keys its
    table by ``Token`` objects whose ``__eq__`` is Python code; this loop reads a copy
    of the table keyed by plain strings, calls the :class:`_Build` callback directly, and
    passes the value of a one-child ``?rule`` through with no call at all. It builds the
    same values as lark's loop would (a test checks it); on an error it gives up
    (:class:`_Fail`) and lark's loop re-parses to report it.
    """

    def __init__(self, lark: Lark, builder: _Build) -> None:
        inner = lark.parser.parser.parser  # ParsingFrontend -> LALR_Parser -> _Parser
        table = inner.parse_table
        self.lexer: _Lexer = lark.parser.lexer  # type: ignore[assignment]
        self.start_states = {str(k): v for k, v in table.start_states.items()}
        self.end_states = {str(k): v for k, v in table.end_states.items()}
        infos: dict[Any, tuple[Any, ...]] = {}
        self.states: dict[Any, dict[str, tuple[bool, Any]]] = {}
        for state, actions in table.states.items():
            row: dict[str, tuple[bool, Any]] = {}
            for key, (action, arg) in actions.items():
                if action.name == "Shift":
                    row[str(key)] = (True, arg)
                else:
                    if arg not in infos:
                        infos[arg] = self._rule_info(arg, builder)
                    row[str(key)] = (False, infos[arg])
            self.states[state] = row

    @staticmethod
    def _rule_info(rule: Any, builder: _Build) -> tuple[Any, ...]:
        origin = str(rule.origin.name)
        names = [str(sym.name) for sym in rule.expansion]
        helpers = tuple(i for i, n in enumerate(names) if n.startswith("_") and not _is_terminal(n))
        size = len(names)
        if origin.startswith("_"):
            return (size, origin, _HELPER, None, helpers)
        if rule.options.expand1 and size == 1:
            return (size, origin, _PASS, None, helpers)
        name = rule.alias or rule.options.template_source or origin
        fn = getattr(builder, str(name), None)
        if fn is None:  # pragma: no cover - every rule of grammar.lark has a callback
            raise RuntimeError(f"grammar.lark: rule `{name}` has no callback in parse._Build")
        return (size, origin, _SPLICE_CALL if helpers else _CALL, fn, helpers)

    def parse(self, text: str, start: str) -> Any:
        states = self.states
        state_stack: list[Any] = [self.start_states[start]]
        value_stack: list[Any] = []
        end_state = self.end_states[start]
        push_state = state_stack.append
        push_value = value_stack.append
        for tok in itertools.chain(self.lexer.tokens(text, states, state_stack), (None,)):
            typ = "$END" if tok is None else tok.type
            while True:
                try:
                    shift, arg = states[state_stack[-1]][typ]
                except KeyError:
                    raise _Fail() from None
                if shift:
                    push_state(arg)
                    push_value(tok)
                    break
                # Reduce by the rule `arg` (inlined: this loop runs once per token and rule).
                size, origin, mode, fn, helpers = arg
                if size:
                    s = value_stack[-size:]
                    del state_stack[-size:]
                    del value_stack[-size:]
                else:
                    s = []
                if mode == _PASS:
                    value = s[0]
                elif mode == _CALL:
                    value = fn(s)
                elif mode == _SPLICE_CALL:
                    value = fn(_splice(s, helpers))
                else:
                    value = _splice(s, helpers)
                push_state(states[state_stack[-1]][origin][1])
                push_value(value)
                if tok is None and state_stack[-1] == end_state:
                    return value
        raise _Fail()  # pragma: no cover - the $END loop above returns or fails


def _is_terminal(name: str) -> bool:
    """Terminal names are upper case (``__ANON_0`` included); rule names lower case."""
    return name.isupper()


def _splice(s: list[Any], helpers: tuple[int, ...]) -> list[Any]:
    """Children with the lists of ``__x_star_n`` helper rules spliced in (lark inlines them).

    A left-recursive helper is the first child: extend its list in place, so a list of n
    items costs O(n) in all."""
    if helpers and helpers[0] == 0:
        out = s[0]
        rest = range(1, len(s))
    else:
        out = []
        rest = range(len(s))
    for i in rest:
        if i in helpers:
            out.extend(s[i])
        else:
            out.append(s[i])
    return out


_DRIVER: _Driver | None = None


def _driver() -> _Driver:
    global _DRIVER
    lark = _parser()
    with _LOCK:
        if _DRIVER is None:
            _DRIVER = _Driver(lark, lark.options.transformer)  # type: ignore[arg-type]
        return _DRIVER


def grammar_text() -> str:
    """The text of ``grammar.lark`` (for grammar fuzzing and the docs)."""
    return _grammar_text()


def _run(text: str, file: str, start: str) -> tuple[Any, list[Diagnostic]]:
    parser = _parser()
    _STATE.file = file
    _STATE.text = text
    # The cyclic GC finds no garbage in a tree being built but would walk it again and
    # again (it nearly doubles the time of a large parse); pause it while parsing.
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        try:
            return _driver().parse(text, start), []
        except (_Fail, UnexpectedCharacters):
            pass
        return parser.parse(text, start=start), []  # raises, with lark's context for the message
    except _TooDeep as e:
        return None, [_too_deep(e.token, file)]
    except UnexpectedInput as e:
        return None, [_syntax_error(e, text, file, start)]
    except RecursionError:  # pragma: no cover - nothing here recurses; kept as a last guard
        return None, [error("E0105", "nesting too deep", Span(file, 1, 1, 1, 1))]
    finally:
        _STATE.text = ""
        if gc_was_enabled:
            gc.enable()


def _reference_parse(text: str, start: str = "start", file: str = "<string>") -> Any:
    """Parse with lark's own LALR loop (no fast path); raises lark's exceptions.

    For the differential test that the fast :class:`_Driver` builds the same trees.
    """
    _STATE.file = file
    _STATE.text = text
    try:
        return _parser().parse(text, start=start)
    finally:
        _STATE.text = ""


def parse(text: str, file: str = "<string>") -> tuple[Spec | None, list[Diagnostic]]:
    """Parse a whole spec. An empty (or all-comment) text is a valid, empty spec.

    Returns ``(spec, [])`` or ``(None, [the first syntax error])``; never raises on bad input.
    """
    result, diags = _run(text, file, "start")
    return result, diags


def parse_term(text: str, file: str = "<string>") -> tuple[Term | None, list[Diagnostic]]:
    """Parse an event-action term alone (``a, b ; c``), for ``dca equiv`` and tests."""
    result, diags = _run(text, file, "term_only")
    return result, diags


# ---------------------------------------------------------------- reading files
def _pos_of(text: str, index: int) -> tuple[int, int]:
    """1-based (line, column) of character ``index`` of ``text``."""
    line = text.count("\n", 0, index) + 1
    col = index - (text.rfind("\n", 0, index) + 1) + 1
    return line, col


def read_source(path: str) -> tuple[str | None, list[Diagnostic]]:
    """Read a spec file as UTF-8 text.

    ``E0001``: missing, a directory, or unreadable. ``E0002``: not text (NUL bytes) or not
    valid UTF-8, located at the first bad byte. A leading byte-order mark is dropped.
    """
    here = Span(path, 1, 1, 1, 1)
    if os.path.isdir(path):
        return None, [error("E0001", f"`{path}` is a directory, not a DCA file", here,
                            "give the path of a `.dca` file")]
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return None, [error("E0001", f"no such file `{path}`", here,
                            "check the path (it is relative to the current directory)")]
    except PermissionError:
        return None, [error("E0001", f"`{path}` cannot be read: permission denied", here)]
    except OSError as e:
        return None, [error("E0001", f"`{path}` cannot be read: {e.strerror or e}", here)]
    except ValueError:  # a NUL byte or a lone surrogate in the path
        shown = path.encode("utf-8", "backslashreplace").decode("ascii", "backslashreplace")
        return None, [error("E0001", f"`{shown}` is not a valid file name", here)]
    nul = data.find(b"\x00")
    limit = nul if nul >= 0 else len(data)
    try:
        text = data[:limit].decode("utf-8")
    except UnicodeDecodeError as e:
        prefix = data[: e.start].decode("utf-8")
        line, col = _pos_of(prefix, len(prefix))
        return None, [error("E0002", f"`{path}` is not valid UTF-8 text (byte 0x{data[e.start]:02x})",
                            Span(path, line, col, line, col + 1), "save the file as UTF-8")]
    if nul >= 0:
        line, col = _pos_of(text, len(text))
        return None, [error("E0002", f"`{path}` is a binary file (it contains NUL bytes), not DCA text",
                            Span(path, line, col, line, col + 1))]
    if text.startswith("\ufeff"):
        text = text[1:]
    return text, []


def parse_file(path: str) -> tuple[Spec | None, list[Diagnostic], str | None]:
    """:func:`read_source` then :func:`parse`: ``(spec, diagnostics, text)``; ``text`` is ``None``
    when the file could not be read (so that diagnostics can be rendered with their source)."""
    text, diags = read_source(path)
    if text is None:
        return None, diags, None
    spec, diags = parse(text, path)
    return spec, diags, text


# ---------------------------------------------------------------- syntax errors
_SECTION_KWS = {
    "host", "instantiated_processes", "external_io", "internal_connections",
    "internal_event_actions", "properties",
}
_CLAUSE_KWS = {"inputs", "outputs", "needs", "uses", "terminates", "may", "runs"}
_PROP_KWS = {"runs", "never", "always", "after", "formula", "start", "stop", "done", "fail"}
_TERM_OPS = {",", ";", "#", ":", ":;"}
_KEYWORDS = {
    "import", "controller", "process", "host", "instof", "instantiated_processes",
    "instantiated-processes", "external_io", "external-io", "internal_connections",
    "internal-connections", "internal_event_actions", "internal-event-actions", "inputs",
    "outputs", "needs", "uses", "terminates", "may", "terminate", "runs", "forever", "fail",
    "properties", "never", "always", "after", "eventually", "only", "formula", "running",
    "start", "stop", "done",
}
_PHRASES = ("may fail", "may terminate", "runs forever")
_CONN_HINT = "a connection is written `src, OutPort -> dst, InPort;`"
_OPERATOR_HINT = (
    "terms are combined with `,` (concurrent), `;` (sequence), `#` (disabling), "
    "`:` (conditional) and `:;` (recurrent)"
)


def _literal(name: str) -> str | None:
    """The text of terminal ``name`` when it is a fixed string (a keyword or punctuation)."""
    try:
        term = _parser().get_terminal(name)
    except KeyError:
        return None
    if term.pattern.type == "str":
        return str(term.pattern.value)
    return None


_WORDS = {"NAME": "a name", "STRING": "a string", "NUMBER": "a number", "$END": "the end of the file"}


def _hyphen_kw(s: str) -> bool:
    """The hyphenated spelling of a section keyword (not shown in "expected" lists)."""
    return "-" in s and s[0].isalpha()


def _expected_words(expected: set[str], in_term: bool, in_state: bool) -> tuple[str, list[str]]:
    """Describe the set of expected terminals in words; also return the literal texts."""
    lits = sorted({t for n in expected if (t := _literal(n)) is not None and not _hyphen_kw(t)})
    words = [w for n, w in _WORDS.items() if n in expected]
    parts: list[str] = []
    rest = set(lits)
    if in_term and "NAME" in expected and "(" in rest:
        parts.append("a term")
        words.remove("a name")
        rest.discard("(")
    if _TERM_OPS <= rest:
        parts.append("an operator (`,` `;` `#` `:` `:;`)")
        rest -= _TERM_OPS
    if len(_SECTION_KWS & rest) >= 4:
        parts.append("a section (`host`, `instantiated_processes`, `external_io`, "
                     "`internal_connections`, `internal_event_actions`, `properties`)")
        rest -= _SECTION_KWS
    if len(_CLAUSE_KWS & rest) >= 4:
        parts.append("a clause (`inputs`, `outputs`, `needs`, `uses`, `terminates`, "
                     "`may terminate`, `runs forever`, `may fail`)")
        rest -= _CLAUSE_KWS
    if len(_PROP_KWS & rest) >= 5:
        parts.append("a property (`never`, `always`, `after`, `runs forever`, `formula`, "
                     "or an event such as `done(x)`)")
        rest -= _PROP_KWS
    if in_state and {"!", "running"} <= rest:
        parts.append("a state formula (`running(x)`, `!`, `(`)")
        rest -= {"!", "running", "("}
    if {"import", "controller", "process"} <= rest:
        parts += ["`import`", "`controller`", "`process`"]
        rest -= {"import", "controller", "process"}
    parts.extend(words)
    kw_first = sorted(rest, key=lambda s: (not s[0].isalpha(), s))
    parts.extend(f"`{s}`" for s in kw_first)
    if not parts:
        return "something else", lits
    if len(parts) == 1:
        return parts[0], lits
    return ", ".join(parts[:-1]) + " or " + parts[-1], lits


def _describe(tok: Any) -> str:
    if tok.type == "$END":
        return "the end of the file"
    value = str(tok.value)
    if tok.type == "STRING":
        return "a string" if len(value) > 30 else f"the string {value}"
    if tok.type == "NUMBER":
        return f"the number `{value}`"
    shown = value if len(value) <= 30 else value[:27] + "..."
    return f"`{shown}`"


_SECTION_TOKENS = {
    "instantiated_processes", "instantiated-processes", "external_io", "external-io",
    "internal_connections", "internal-connections", "properties", "host",
}
_OPENERS = {"(": ")", "{": "}", "[": "]"}
_CLOSERS = {")", "}", "]"}


class _Context:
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
        self.unclosed: _Tok | None = None
        inner = ""
        owner = ""
        closed: list[str] = []  # closers seen walking down, waiting for their opener
        skip_block = False  # the `{...}` after the next section keyword down is closed
        skip_paren = False  # the `(...)` just above is closed (ends `host(...)`)
        ended = False  # a statement-ending `;` was seen: its statement is finished
        for i in range(len(stack) - 1, -1, -1):
            item = stack[i]
            if not isinstance(item, _Tok):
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
            name = nxt.value if isinstance(nxt, _Tok) and nxt.type == "NAME" else ""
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
            if v == "instof" and i > 0 and isinstance(stack[i - 1], _Tok):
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
    if isinstance(x, _Tok):
        return (x.line, x.column) if x.line is not None else None  # type: ignore[return-value]
    span = getattr(x, "span", None)
    return (span.line, span.column) if span is not None else None


def _end_of(x: Any) -> tuple[int, int] | None:
    if isinstance(x, _Tok):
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


#: Values on the parser's stack that end the statement being quoted by :func:`_after`.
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
        if not isinstance(item, _Tok):
            continue
        if item.value in _CLOSERS:
            depth += 1
        elif item.value in _OPENERS:
            depth -= 1
            if depth == 0:
                for j in range(i - 1, -1, -1):  # back over `name(a, b)` to the keyword
                    prev = stack[j]
                    if not isinstance(prev, _Tok) or prev.value in ("{", ";"):
                        return None
                    if prev.type != "NAME" and prev.value[:1].isalpha():
                        return str(prev.value)
                return None
    return None


def _after(ctx: _Context, text: str) -> str:
    """`` after `...` `` quoting what came just before the error: the current statement
    (from the last `{`, or `;` outside terms), else the last token; nothing when that is `{`."""
    stack = ctx.stack
    if not stack:
        return ""
    boundaries = ("{",) if ctx.in_term else ("{", ";")
    top = stack[-1]
    start = len(stack) - 1 if isinstance(top, _Tok) and top.value == ";" else len(stack)
    while start > 0:
        prev = stack[start - 1]
        if isinstance(prev, _Tok) and prev.value in boundaries:
            break
        if isinstance(prev, _STATEMENTS):
            break  # a finished statement or section, or a list of them
        start -= 1
    lines = text.split("\n")
    pieces = stack[start:]
    quoted = _quote(pieces, lines) if pieces else None
    if quoted in (None, "}", ")") and isinstance(top, _Tok) and top.value in ("}", ")"):
        kw = _block_keyword(stack)
        if kw is not None:
            quoted = f"{kw} {{ ... }}" if top.value == "}" else f"{kw}(...)"
    if quoted is None:
        quoted = _quote([top], lines)
    if quoted is None or quoted == "{":
        return ""
    return f" after `{quoted}`"


def _eof_span(text: str, file: str, last: Any = None) -> Span:
    """Where an unexpected end of file is reported: just after the last token."""
    if last is not None and getattr(last, "end_line", None) is not None:
        return Span(file, last.end_line, last.end_column, last.end_line, last.end_column)
    line, col = _pos_of(text, len(text))
    return Span(file, line, col, line, col)


def _too_deep(tok: _Tok, file: str) -> Diagnostic:
    return error(
        "E0105",
        f"parentheses nested more than {MAX_NESTING} deep",
        Span(file, tok.line, tok.column, tok.end_line, tok.end_column),  # type: ignore[arg-type]
        "split the term into groups (a `process` of its own)",
    )


def _acceptable(e: UnexpectedToken) -> set[str]:
    """The terminals that the parser would really accept here.

    LALR merges states, so lark's ``expected`` can list tokens that would fail one step
    later (a `)` with no `(` open); trying each one on a copy of the parser removes them.
    """
    expected = set(e.expected) if e.expected else set()
    ip = getattr(e, "interactive_parser", None)
    if ip is None:
        return expected
    try:
        accepted = set(ip.accepts())
    except Exception:  # pragma: no cover - fall back to lark's own (over-approximated) set
        return expected
    return accepted or expected


def _stack_of(e: UnexpectedInput) -> list[Any]:
    ip = getattr(e, "interactive_parser", None)
    if ip is None:
        return []
    try:
        return list(ip.parser_state.value_stack)
    except AttributeError:  # pragma: no cover - lark internals moved
        return []


_WORD_RE = re.compile(r"[A-Za-z0-9_\-]+")


def _word_at(text: str, pos: int) -> str:
    """The word (hyphens allowed) at ``pos``, at most 64 characters of it."""
    m = _WORD_RE.match(text[pos : pos + 64])
    return m.group(0).rstrip("-") if m else ""


def _syntax_error(e: UnexpectedInput, text: str, file: str, start: str = "start") -> Diagnostic:
    ctx = _Context(_stack_of(e))
    if start == "term_only":
        ctx.in_term = True
    where = f" {ctx.where}" if ctx.where else ""
    if isinstance(e, UnexpectedCharacters):
        return _bad_character(e, text, file, ctx, where)
    if isinstance(e, UnexpectedEOF):
        return _end_of_file(set(e.expected), text, file, ctx, where)
    assert isinstance(e, UnexpectedToken)
    tok = e.token
    expected = _acceptable(e)
    if tok.type == "$END":
        return _end_of_file(expected, text, file, ctx, where, tok)
    want, lits = _expected_words(expected, ctx.in_term, ctx.in_state)
    after = _after(ctx, text)
    msg = f"expected {want}{after}{where}, found {_describe(tok)}"
    span = Span(file, tok.line, tok.column, tok.end_line, tok.end_column)  # type: ignore[arg-type]
    return error("E0101", msg, span, _hint_for_token(tok, expected, lits, ctx, text))


def _hint_for_token(tok: Any, expected: set[str], lits: list[str], ctx: _Context, text: str) -> str | None:
    value = str(tok.value)
    if value in ("||", "&&") and ctx.in_term:
        return f"a term has no `{value}`: {_OPERATOR_HINT}"
    if tok.type == "NAME" or value in _KEYWORDS:
        word = _word_at(text, tok.start_pos) if tok.start_pos is not None else value
        keywords = [s for s in lits if s[0].isalpha()]
        if "-" in word:
            keywords += [k for k in _KEYWORDS if "-" in k]
        glued = {p.replace(" ", ""): p for p in _PHRASES if p.split()[0] in keywords}
        close = difflib.get_close_matches(word.replace("_", "").lower(), list(glued), n=1, cutoff=0.85)
        if close:
            return f"did you mean `{glued[close[0]]}`?"
        close = difflib.get_close_matches(word, keywords, n=1, cutoff=0.75)
        if close and close[0] != word:
            return f"did you mean `{close[0].replace('-', '_')}`?"
        if ctx.in_term and _TERM_OPS & set(lits):
            return f"two instances in a row need an operator between them: {_OPERATOR_HINT}"
        if ctx.section == "internal_connections":
            return _CONN_HINT
        if "," in lits and ";" in lits:
            return "separate the names with `,` and end the list with `;`"
        if ";" in lits and len(lits) <= 2:
            return "add `;` at the end of the previous declaration"
    if tok.type == "NUMBER" and "NAME" in expected:
        return "a name starts with a letter or `_`"
    if "->" in lits and value in ("=", "-", ">", "=>"):
        return "an arrow is written `->`"
    if ctx.section == "internal_connections" and ctx.stack and not (
            isinstance(ctx.stack[-1], _Tok) and ctx.stack[-1].value in "{}"):
        return _CONN_HINT
    if value == "}" and ctx.in_term and isinstance(ctx.stack[-1:] and ctx.stack[-1], _Tok) \
            and ctx.stack[-1].value == ";":
        return "in a term `;` means sequential composition: remove the `;` before `}`"
    if value in ("(", "[") and ctx.in_term and tok.type != "NAME":
        return None
    if value == "=" and "instof" in lits:
        return "an instance is declared as `name instof Type(args);`"
    if value == "." and ctx.in_term:
        return "a term names the instances of this group; a path (`a.b`) is not allowed here"
    return None


def _end_of_file(expected: set[str], text: str, file: str, ctx: _Context, where: str,
                 last: Any = None) -> Diagnostic:
    want, _ = _expected_words(expected, ctx.in_term, ctx.in_state)
    hint = None
    if ctx.unclosed is not None:
        u = ctx.unclosed
        closer = {"(": ")", "{": "}", "[": "]"}[u.value]
        hint = f"the `{u.value}` at line {u.line}, column {u.column} is never closed: add `{closer}`"
    span = _eof_span(text, file, last)
    return error("E0102", f"unexpected end of file{where}: expected {want}", span, hint)


def _bad_character(e: UnexpectedCharacters, text: str, file: str, ctx: _Context, where: str) -> Diagnostic:
    pos = e.pos_in_stream or 0
    ch = text[pos] if 0 <= pos < len(text) else ""
    line, col = e.line, e.column
    here = Span(file, line, col, line, col + 1)
    if ch == '"':
        return _bad_string(text, pos, file, line, col)
    if text.startswith("/*", pos):
        return error("E0104", "unterminated comment: this `/*` has no matching `*/`",
                     Span(file, line, col, line, col + 2), "close the comment with `*/`")
    shown = ch if ch.isprintable() and not ch.isspace() else f"U+{ord(ch):04X}"
    hint: str | None = None
    if ch == "-":
        hint = "an arrow is written `->`" if ctx.section in ("internal_connections", "properties") \
            else "`-` is only part of `->`; a name cannot contain `-`"
    elif ch in "|&":
        if ctx.in_state:
            hint = f"write `{ch * 2}`"
        else:
            hint = f"a term has no `{ch}`: {_OPERATOR_HINT}"
    elif ch == "=" and text.startswith("=>", pos):
        hint = "an arrow is written `->`"
    elif ch == "/":
        hint = "comments are written `// ...` or `/* ... */`"
    return error("E0103", f"unexpected character `{shown}`{where}", here, hint)


_STRING_SPECIAL = re.compile(r'["\\\n]')


def _bad_string(text: str, pos: int, file: str, line: int, col: int) -> Diagnostic:
    """Why the string starting at ``pos`` does not lex: a bad escape, or no closing quote."""
    i = pos + 1
    while (m := _STRING_SPECIAL.search(text, i)) is not None:
        ch = m.group()
        i = m.start()
        if ch != "\\":
            break  # the closing quote, or the end of the line: unterminated
        nxt = text[i + 1 : i + 2]
        if nxt not in _ESCAPES:
            bl, bc = _pos_of(text, i)
            shown = nxt if nxt.isprintable() and nxt else ""
            return error("E0103", f"unknown escape `\\{shown}` in a string",
                         Span(file, bl, bc, bl, bc + 1 + (1 if shown else 0)),
                         'the escapes are `\\"`, `\\\\`, `\\n` and `\\t`')
        i += 2
    return error("E0104", "unterminated string: no closing `\"` on this line",
                 Span(file, line, col, line, col + 1),
                 'close the string with `"`; write a line break inside a string as `\\n`')
