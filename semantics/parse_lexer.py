"""The DCA lexer: tokens, per-thread parse state, and the contextual lexer of the grammar.

Internal to the parser (:mod:`semantics.parse` is the public entry point). The lexer is
lark's custom-lexer interface (a :class:`lark.lexer.Lexer` subclass given to ``Lark``),
and also a plain generator of tokens for the fast LALR driver
(:mod:`semantics.parse_lalr`). It counts parentheses against :data:`MAX_NESTING`.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator
from typing import Any

from lark.common import LexerConf
from lark.exceptions import UnexpectedCharacters
from lark.lexer import Lexer

#: Deepest nesting of parentheses accepted; one more is ``E0105``.
MAX_NESTING = 10_000

ESCAPES = {'"': '"', "\\": "\\", "n": "\n", "t": "\t"}


class Tok:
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
        return f"Tok({self.type!r}, {self.value!r}, {self.line}:{self.column})"


class TooDeep(Exception):
    """Raised by the lexer when parentheses nest deeper than :data:`MAX_NESTING`."""

    def __init__(self, token: Tok) -> None:
        super().__init__("nesting too deep")
        self.token = token


class ParseState(threading.local):
    """Per-thread parse state: the lexer and the rule callbacks read it."""

    def __init__(self) -> None:
        self.file = "<string>"
        self.text = ""
        # id(node) -> (node, `(`, `)`) for each parenthesised term or state formula: the
        # outermost parentheses around it, so that whatever contains it spans them too.
        self.parens: dict[int, tuple[Any, Tok, Tok]] = {}


STATE = ParseState()


class DcaLexer(Lexer):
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

    def lex(self, lexer_state: Any, parser_state: Any) -> Iterator[Tok]:  # type: ignore[override]
        """Lark's lexer interface (the slow path, used to report errors).

        ``parser_state.parse_conf.states`` and ``state_stack`` are lark internals (the
        reason for the pin in ``pyproject.toml``): the contextual lexer needs the set of
        terminals the current state accepts."""
        return self.tokens(STATE.text, parser_state.parse_conf.states, parser_state.state_stack)

    def tokens(self, text: str, states: Any, stack: list[Any],
               pos: int = 0, line: int = 1, line_start: int = 0) -> Iterator[Tok]:
        """The tokens of ``text`` from offset ``pos`` (on line ``line``, which starts at offset
        ``line_start``: error recovery restarts there); ``states[stack[-1]]`` is what the
        parser accepts next."""
        n = len(text)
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
                        raise TooDeep(Tok(kind, value, pos, line, pos - line_start + 1, end))
                elif kind == "RPAR":
                    depth -= 1
            elif kind == "HYPHEN":
                kind = keywords[value]
            yield Tok(kind, value, pos, line, pos - line_start + 1, end)  # type: ignore[arg-type]
            pos = end

