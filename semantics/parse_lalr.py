"""The LALR(1) parser of ``grammar.lark``: lark's table, and a fast driver over it.

Internal to the parser (:mod:`semantics.parse`). lark builds the table once per process
(:func:`lark_parser`); :class:`LalrDriver` runs it for valid input without building a
parse tree, about 1.5x faster than lark's own loop, which re-parses an input with an
error to describe it.

The driver and the error report read lark internals that no public API exposes: the
LALR table (``Lark.parser.parser.parser.parse_table``), the lexer instance, and the
parser state behind :class:`lark.parsers.lalr_interactive_parser.InteractiveParser`
(``parser_state.value_stack``, ``state_stack``, ``parse_conf.states``). That is why
``pyproject.toml`` pins lark to the tested range; ``tests/frontend`` checks the driver
against lark's loop on the corpus and random specs, so a lark change that moved them
fails there first.
"""

from __future__ import annotations

import itertools
import threading
from importlib import resources
from typing import Any

from lark import Lark
from lark.exceptions import UnexpectedInput

from semantics.parse_build import Build
from semantics.parse_lexer import DcaLexer


def grammar_text() -> str:
    """The text of ``grammar.lark`` (for grammar fuzzing and the docs)."""
    return resources.files("semantics").joinpath("grammar.lark").read_text(encoding="utf-8")


_LOCK = threading.Lock()
_PARSER: Lark | None = None


def lark_parser() -> Lark:
    """The lark parser, built once per process (building it costs ~0.1 s)."""
    global _PARSER
    with _LOCK:
        if _PARSER is None:
            _PARSER = Lark(
                grammar_text(),
                parser="lalr",
                lexer=DcaLexer,
                start=["start", "term_only"],
                keep_all_tokens=True,
                propagate_positions=False,
                maybe_placeholders=False,
                transformer=Build(),  # type: ignore[arg-type]
            )
        return _PARSER


class Fail(Exception):
    """The fast path met a syntax error: lark's own loop re-parses to describe it."""


#: How a rule's value is made from its children (see :class:`LalrDriver`).
_PASS, _CALL, _SPLICE_CALL, _HELPER = range(4)


class LalrDriver:
    """An LALR driver over lark's parse table, for valid input.

    lark's loop wraps every rule callback in two or three helper calls and keys its
    table by ``Token`` objects whose ``__eq__`` is Python code; this loop reads a copy
    of the table keyed by plain strings, calls the :class:`Build` callback directly, and
    passes the value of a one-child ``?rule`` through with no call at all. It builds the
    same values as lark's loop would (a test checks it); on an error it gives up
    (:class:`Fail`) and lark's loop re-parses to report it.
    """

    def __init__(self, lark: Lark, builder: Build) -> None:
        inner = lark.parser.parser.parser  # ParsingFrontend -> LALR_Parser -> _Parser
        table = inner.parse_table
        self.lexer: DcaLexer = lark.parser.lexer  # type: ignore[assignment]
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
    def _rule_info(rule: Any, builder: Build) -> tuple[Any, ...]:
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
                    raise Fail() from None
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
        raise Fail()  # pragma: no cover - the $END loop above returns or fails


    def feed(self, state_stack: list[Any], value_stack: list[Any] | None, tok: Any) -> bool:
        """One token through the table, as :meth:`parse` does (for error recovery, not the
        fast path): reduce, then shift ``tok`` (``$END``: reduce to the end state). False,
        with the reductions done so far left on the stacks, when the table has no action.
        With ``value_stack`` ``None`` no callback runs (a trial on a copy of the states)."""
        states = self.states
        typ = tok if isinstance(tok, str) else tok.type
        ends = self.end_states.values()
        while True:
            act = states[state_stack[-1]].get(typ)
            if act is None:
                return False
            shift, arg = act
            if shift:
                state_stack.append(arg)
                if value_stack is not None:
                    value_stack.append(tok)
                return True
            size, origin, mode, fn, helpers = arg
            if size:
                del state_stack[-size:]
            if value_stack is not None:
                s = value_stack[-size:] if size else []
                if size:
                    del value_stack[-size:]
                value_stack.append(_value(s, mode, fn, helpers))
            state_stack.append(states[state_stack[-1]][origin][1])
            if typ == "$END" and state_stack[-1] in ends:
                return True


def _value(s: list[Any], mode: int, fn: Any, helpers: tuple[int, ...]) -> Any:
    """The value of a rule reduced during error recovery. A repair's invented token can
    hand a callback what valid input never does; the tree is thrown away after an error,
    so a callback that fails just leaves its children (the error context reads tokens)."""
    try:
        if mode == _PASS:
            return s[0]
        if mode == _CALL:
            return fn(s)
        if mode == _SPLICE_CALL:
            return fn(_splice(s, helpers))
        return _splice(s, helpers)
    except Exception:
        return list(s)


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


_DRIVER: LalrDriver | None = None


def fast_driver() -> LalrDriver:
    global _DRIVER
    lark = lark_parser()
    with _LOCK:
        if _DRIVER is None:
            _DRIVER = LalrDriver(lark, lark.options.transformer)  # type: ignore[arg-type]
        return _DRIVER



def value_stack(e: UnexpectedInput) -> list[Any]:
    ip = getattr(e, "interactive_parser", None)
    if ip is None:
        return []
    try:
        return list(ip.parser_state.value_stack)
    except AttributeError:  # pragma: no cover - lark internals moved
        return []


