"""Error recovery: every syntax error of a text in one run, without cascades.

Internal to the parser (:mod:`semantics.parse`), which calls :func:`recover` only after the
fast driver has failed, so a valid text never pays for it. :func:`recover` parses the text
again over the same LALR table (:meth:`semantics.parse_lalr.LalrDriver.feed`), and at each
error reports it (:func:`semantics.parse_errors.describe`, the same words as the first
error) and repairs the parse, trying in turn:

1. deleting the unexpected token (a stray token), inserting one token before it (a missing
   `;`, `}`, `)`, name ...) or replacing it by one, whichever lets the parse go on
   furthest (a bracket is not deleted while an insertion does as well, nor replaced);
2. skipping to a synchronising point: just after a `;` or `}`, or a declaration
   (``process NAME (``, ``controller NAME (``, ``import "..."``), with the parser's stack
   popped back to where what follows fits (the next statement, section or declaration).

A repair is taken only when the parser then shifts :data:`_CHECK` more tokens (or reaches
the end), and errors met before :data:`_QUIET` tokens have been shifted after a repair are
repaired silently: they are the echo of the first one, not new mistakes (a bad character
is reported all the same: it is bad in any parser state). A bad character (a run of them)
is skipped (a bad string read as a string), an unterminated comment or an unexpected end
of file ends the run, and so does nesting too deep.

Positions are the original text's: the lexer restarts at an offset, never on a copy.
"""

from __future__ import annotations

import re
from typing import Any

from lark.exceptions import UnexpectedCharacters, UnexpectedToken

from semantics.diagnostics import Diagnostic
from semantics.parse_errors import describe, too_deep
from semantics.parse_lalr import LalrDriver
from semantics.parse_lexer import Tok, TooDeep
from semantics.source import pos_of

#: A repair must let the parser shift this many tokens after it (or reach the end).
_CHECK = 2
#: How far ahead repairs are compared.
_LOOK = 6
#: Errors before this many tokens are shifted after a repair are repaired silently.
_QUIET = 2
#: How many stack depths a synchronisation tries (bounds the work on hostile input).
_MAX_DEPTHS = 200
#: Tokens tried first when inserting one (then the other acceptable ones, a name last).
_INSERT_FIRST = (";", "}", ")", "]", ",")

_BRACKETS = frozenset("(){}[]")

#: Where the lexer (re)starts: offset, line, offset of that line's start.
_At = tuple[int, int, int]

#: A string as far as it goes: to its closing quote, else to the end of its line.
_STRING = re.compile(r'"[^"\\\n]*(?:\\.[^"\\\n]*)*"?')

#: Synchronising points (`end`: after a `;` or `}`; `decl`: maybe a declaration), and the
#: strings and comments that hide them (unnamed, skipped).
_SYNC = re.compile(
    r'"(?:[^"\\\n]|\\.)*"?|//[^\n]*|/\*[\s\S]*?(?:\*/|\Z)'
    r"|(?P<end>[;}])|(?<![A-Za-z0-9_])(?P<decl>process|controller|import)(?![A-Za-z0-9_])"
)


#: Bounds on the work of one recovery (each repair costs a few trial parses).
MAX_ROUNDS = 5_000
MAX_FOUND = 1_000


def recover(driver: LalrDriver, text: str, file: str, start: str) -> tuple[list[Diagnostic], bool]:
    """Every syntax error of ``text`` parsed from rule ``start``, in order, no cascades; and
    whether that is all of them (False when a bound on the work stopped the run first)."""
    r = _Recovery(driver, text, file, start)
    found = r.run()
    return found, r.complete


def _line_start(tok: Tok) -> int:
    return tok.start_pos - tok.column + 1  # tokens are on one line


class _Recovery:
    def __init__(self, driver: LalrDriver, text: str, file: str, start: str) -> None:
        self.driver = driver
        self.states = driver.states
        self.lexer = driver.lexer
        self.text = text
        self.file = file
        self.start = start
        self.stack: list[Any] = [driver.start_states[start]]
        self.values: list[Any] = []
        self.found: list[Diagnostic] = []
        self.quiet = 0
        self.complete = True
        self.last: Tok | None = None  # the last token lexed (an end of file is put after it)
        texts = {**self.lexer.punct, **self.lexer.keywords}
        self.literal = {name: value for value, name in texts.items() if "-" not in value}
        self._never_insert = {texts[w] for w in ("(", "{", "[", "process", "controller", "import")}
        # Characters no token, comment or space starts with.
        starts = {p[0] for p in texts} | set('"/-')
        self._bad_run = re.compile("[^A-Za-z0-9_\\s" + "".join(re.escape(c) for c in sorted(starts)) + "]*")

    def run(self) -> list[Diagnostic]:
        """The errors, in order; the run stops early (:attr:`complete` False) on hostile
        input, after :data:`MAX_ROUNDS` repairs or :data:`MAX_FOUND` errors."""
        at: _At | None = (0, 1, 0)
        rounds = 0
        while at is not None:
            if rounds >= MAX_ROUNDS or len(self.found) >= MAX_FOUND:
                self.complete = False
                break
            rounds += 1
            at = self._drive(at)
        return self.found

    # ------------------------------------------------------------- the parse
    def _drive(self, at: _At) -> _At | None:
        """Parse from ``at`` until an error (return where to go on) or the end (None)."""
        try:
            for tok in self.lexer.tokens(self.text, self.states, self.stack, *at):
                self.last = tok
                if not self.driver.feed(self.stack, self.values, tok):
                    return self._on_token(tok)
                if self.quiet:
                    self.quiet -= 1
        except UnexpectedCharacters as e:
            return self._on_character(e)
        except TooDeep as e:
            self._report(too_deep(e.token, self.file))
            return None
        end = self._end_token()
        if not self.driver.feed(self.stack, self.values, end):
            self._report(self._describe_token(end))
        return None

    def _end_token(self) -> Tok:
        last = self.last
        if last is not None:
            return Tok("$END", "", last.start_pos, last.line, last.column, last.end_pos)
        line, col = pos_of(self.text, len(self.text))
        return Tok("$END", "", len(self.text), line, col, len(self.text))

    def _report(self, d: Diagnostic) -> None:
        if not self.quiet:
            self.found.append(d)

    def _describe_token(self, tok: Tok) -> Diagnostic:
        row = self.states[self.stack[-1]]
        e = UnexpectedToken(tok, {t for t in row if t.isupper()})  # type: ignore[arg-type]
        return describe(e, self.values, self._accepts(self.stack), self.text, self.file, self.start)

    def _accepts(self, stack: list[Any]) -> set[str]:
        """The terminals the parser would really shift here (as lark's ``accepts``)."""
        return {t for t in self.states[stack[-1]] if t.isupper() and self.driver.feed(list(stack), None, t)}

    # ------------------------------------------------------------- repairs
    def _on_token(self, tok: Tok) -> _At | None:
        self._report(self._describe_token(tok))
        if tok.type == "$END":  # pragma: no cover - the lexer never yields $END
            return None
        after = (tok.end_pos, tok.line, _line_start(tok))
        here = (tok.start_pos, tok.line, _line_start(tok))
        # The repair that lets the parse go on furthest; the first among equals. A bracket is
        # kept where possible (deleting or replacing one unbalances the rest of the text).
        inserts = self._insertable()
        tries: list[tuple[str | None, _At]] = [(t, here) for t in inserts]
        if tok.value in _BRACKETS:
            tries.append((None, after))
        else:
            tries = [(None, after), *tries, *((t, after) for t in inserts)]
        best, how, where = 0, None, after
        for typ, at in tries:
            got = self._reach(self.stack, typ, at)
            if got > best:
                best, how, where = got, typ, at
                if got >= _LOOK:
                    break
        if best < _CHECK:
            return self._synchronise(tok)
        self.quiet = _QUIET
        if how is None:
            return after
        made = Tok(how, self.literal.get(how, "_"), tok.start_pos, tok.line, tok.column, tok.start_pos)
        self.driver.feed(self.stack, self.values, made)
        return where

    def _insertable(self) -> list[str]:
        """The tokens a repair may insert: what the parser accepts here, except an opening
        bracket (it would need its closer) and a declaration keyword (it would turn the
        section that follows a stray `}` into a declaration of its own)."""
        acc = self._accepts(self.stack) - self._never_insert
        first = [self.lexer.punct[p] for p in _INSERT_FIRST if self.lexer.punct.get(p) in acc]
        rest = sorted(t for t in acc if t in self.literal and t not in first)
        return first + rest + (["NAME"] if "NAME" in acc else [])

    def _trial(self, stack: list[Any], insert: str | None, at: _At) -> bool:
        """Whether the parser, from ``stack`` (after ``insert``), shifts :data:`_CHECK` tokens
        from ``at`` (or reaches the end)."""
        return self._reach(stack, insert, at, _CHECK) >= _CHECK

    def _reach(self, stack: list[Any], insert: str | None, at: _At, limit: int = _LOOK) -> int:
        """How many tokens from ``at``, up to ``limit``, the parser shifts from ``stack``
        (after ``insert``); ``limit`` when it reaches the end of the text and accepts it."""
        st = list(stack)
        feed = self.driver.feed
        if insert is not None and not feed(st, None, insert):
            return 0
        shifted = 0
        try:
            for t in self.lexer.tokens(self.text, self.states, st, *at):
                if not feed(st, None, t.type):
                    return shifted
                shifted += 1
                if shifted >= limit:
                    return limit
        except (UnexpectedCharacters, TooDeep):
            return limit if shifted else 0  # a bad character is an error of its own, found later
        return limit if feed(st, None, "$END") else shifted

    def _synchronise(self, tok: Tok) -> _At | None:
        """Skip from ``tok`` to the first point where the parser, its stack popped back, goes
        on: after a `;` or `}`, or at a declaration. The candidates are found by one regular
        expression (over strings and comments), so skipping even megabytes is quick."""
        text = self.text
        pos, line, line_start = tok.start_pos, tok.line, _line_start(tok)
        for m in _SYNC.finditer(text, tok.start_pos):
            kind = m.lastgroup
            if kind is None:
                continue  # a string or a comment
            p = m.start()
            nl = text.count("\n", pos, p)
            if nl:
                line += nl
                line_start = text.rfind("\n", pos, p) + 1
            pos = p
            if kind == "end":
                at = (m.end(), line, line_start)
            elif self.start == "start" and self._declaration_at((p, line, line_start)):
                at = (p, line, line_start)
            else:
                continue
            if self._pop_to(at):
                return at
        return None  # the end of the text: its end-of-file error would be an echo

    def _declaration_at(self, at: _At) -> bool:
        """Whether a declaration starts at ``at``: ``process NAME (``, ``controller NAME (``
        or ``import "..."``, as lexed at the top level."""
        sig: list[str] = []
        try:
            for t in self.lexer.tokens(self.text, self.states, [self.driver.start_states["start"]], *at):
                sig.append(t.type)
                if len(sig) == 3:
                    break
        except (UnexpectedCharacters, TooDeep):
            pass
        return sig[:2] == ["IMPORT", "STRING"] or (
            len(sig) == 3 and sig[0] in ("PROCESS", "CONTROLLER") and sig[1:] == ["NAME", "LPAR"])

    def _pop_to(self, at: _At) -> bool:
        """Pop the stack to the deepest state from which the text at ``at`` parses on."""
        tried = 0
        for i in range(len(self.stack), 0, -1):
            if i > 1:
                below = self.values[i - 2]
                if isinstance(below, Tok) and below.value not in ("{", ";", "}"):
                    continue
            if self._trial(self.stack[:i], None, at):
                del self.stack[i:]
                del self.values[i - 1:]
                self.quiet = _QUIET
                return True
            tried += 1
            if tried >= _MAX_DEPTHS:
                break
        return False

    def _skip_bad(self, pos: int) -> int | None:
        """Where lexing goes on after the bad text at ``pos`` (None: nothing more to lex)."""
        text = self.text
        if text.startswith("/*", pos):
            return None  # an unterminated comment runs to the end of the file
        if text[pos : pos + 1] == '"':
            return _STRING.match(text, pos).end()  # type: ignore[union-attr]
        m = self._bad_run.match(text, pos + 1)  # a run of them is one error
        return m.end() if m else pos + 1

    def _on_character(self, e: UnexpectedCharacters) -> _At | None:
        # Always reported: a bad character is bad in any parser state, never an echo.
        self.found.append(describe(e, self.values, set(), self.text, self.file, self.start))
        pos = e.pos_in_stream or 0
        end = self._skip_bad(pos)
        if end is None:
            return None
        line, line_start = e.line, pos - e.column + 1
        if self.text[pos] == '"':
            joined = self._string_on_two_lines(end)
            if self.driver.feed(list(self.stack), None, "STRING"):
                # A bad string is read as a string where one can be, so that nothing else is.
                bad = Tok("STRING", self.text[pos:end], pos, e.line, e.column, end)
                self.driver.feed(self.stack, self.values, bad)
            if joined is not None:
                end, line, line_start = joined, line + 1, end + 1
        self.quiet = _QUIET
        return (end, line, line_start)

    def _string_on_two_lines(self, end: int) -> int | None:
        """A string with a raw line break (``"open`` then ``");`` on the next line) is one
        mistake: when the string at ``end``'s line ends unclosed and the next line's first
        `"` would open another unclosed one, the end of that `"`, else None."""
        text = self.text
        if text[end : end + 1] != "\n":
            return None
        nxt = text.find('"', end + 1, text.find("\n", end + 1) % (len(text) + 1))
        if nxt < 0:
            return None
        rest = _STRING.match(text, nxt)
        if rest is None or (rest.group().endswith('"') and len(rest.group()) > 1):
            return None
        return nxt + 1
