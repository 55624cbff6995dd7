"""Syntax errors explained: an error of a parse -> one located diagnostic with a hint.

Internal to the parser (:mod:`semantics.parse`). On an error, lark's loop stops with an
:class:`~lark.exceptions.UnexpectedInput`; :func:`syntax_error` reads what the parser was
in the middle of (:class:`~semantics.parse_context.Context`), which terminals it would
really accept (:meth:`InteractiveParser.accepts`), and turns them into words:
``E0101`` unexpected token, ``E0102`` unexpected end of file, ``E0103`` bad character or
escape, ``E0104`` unterminated string or comment, ``E0105`` nesting too deep
(:func:`too_deep`). Operator symbols and words come from :mod:`semantics.operators`.
"""

from __future__ import annotations

import difflib
import re
from typing import Any

from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from semantics.diagnostics import Diagnostic, error
from semantics.operators import OPERATORS, Op
from semantics.parse_context import Context, after_text
from semantics.parse_lalr import lark_parser, value_stack
from semantics.parse_lexer import ESCAPES, MAX_NESTING, Tok
from semantics.source import pos_of
from semantics.span import Span


# ---------------------------------------------------------------- syntax errors
def _and_list(items: list[str]) -> str:
    """``a, b and c``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


_SECTION_KWS = {
    "host", "instantiated_processes", "external_io", "internal_connections",
    "internal_event_actions", "properties",
}
_CLAUSE_KWS = {"inputs", "outputs", "needs", "uses", "terminates", "may", "runs"}
_PROP_KWS = {"runs", "never", "always", "after", "formula", "start", "stop", "done", "fail"}
_TERM_OPS = {op.symbol for op in Op}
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
_OPERATOR_HINT = "terms are combined with " + _and_list(
    [f"`{row.symbol}` ({row.word})" for row in OPERATORS.values()]
)


def _literal(name: str) -> str | None:
    """The text of terminal ``name`` when it is a fixed string (a keyword or punctuation)."""
    try:
        term = lark_parser().get_terminal(name)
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
        parts.append("an operator (" + " ".join(f"`{op.symbol}`" for op in Op) + ")")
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


def _eof_span(text: str, file: str, last: Any = None) -> Span:
    """Where an unexpected end of file is reported: just after the last token."""
    if last is not None and getattr(last, "end_line", None) is not None:
        return Span(file, last.end_line, last.end_column, last.end_line, last.end_column)
    line, col = pos_of(text, len(text))
    return Span(file, line, col, line, col)


def too_deep(tok: Tok, file: str) -> Diagnostic:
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


_WORD_RE = re.compile(r"[A-Za-z0-9_\-]+")


def _word_at(text: str, pos: int) -> str:
    """The word (hyphens allowed) at ``pos``, at most 64 characters of it."""
    m = _WORD_RE.match(text[pos : pos + 64])
    return m.group(0).rstrip("-") if m else ""


def syntax_error(e: UnexpectedInput, text: str, file: str, start: str = "start") -> Diagnostic:
    """The diagnostic of lark's exception ``e`` (raised by its loop, with its parser state)."""
    accepted = _acceptable(e) if isinstance(e, UnexpectedToken) else set()
    return describe(e, value_stack(e), accepted, text, file, start)


def describe(e: UnexpectedInput, stack: list[Any], accepted: set[str], text: str, file: str,
             start: str = "start") -> Diagnostic:
    """The diagnostic of the error ``e``, given the parser's value stack at it and the
    terminals the parser would really accept there (for an unexpected token); the error
    recovery of :mod:`semantics.parse_recover` calls it with its own parser's state."""
    ctx = Context(stack)
    if start == "term_only":
        ctx.in_term = True
    where = f" {ctx.where}" if ctx.where else ""
    if isinstance(e, UnexpectedCharacters):
        return _bad_character(e, text, file, ctx, where)
    if isinstance(e, UnexpectedEOF):
        return _end_of_file(set(e.expected), text, file, ctx, where)
    assert isinstance(e, UnexpectedToken)
    tok = e.token
    expected = accepted or (set(e.expected) if e.expected else set())
    if tok.type == "$END":
        return _end_of_file(expected, text, file, ctx, where, tok)
    want, lits = _expected_words(expected, ctx.in_term, ctx.in_state)
    after = after_text(ctx, text)
    msg = f"expected {want}{after}{where}, found {_describe(tok)}"
    span = Span(file, tok.line, tok.column, tok.end_line, tok.end_column)  # type: ignore[arg-type]
    return error("E0101", msg, span, _hint_for_token(tok, expected, lits, ctx, text))


def _hint_for_token(tok: Any, expected: set[str], lits: list[str], ctx: Context, text: str) -> str | None:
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
            isinstance(ctx.stack[-1], Tok) and ctx.stack[-1].value in "{}"):
        return _CONN_HINT
    if value == "}" and ctx.in_term and isinstance(ctx.stack[-1:] and ctx.stack[-1], Tok) \
            and ctx.stack[-1].value == ";":
        return "in a term `;` means sequential composition: remove the `;` before `}`"
    if value in ("(", "[") and ctx.in_term and tok.type != "NAME":
        return None
    if value == "=" and "instof" in lits:
        return "an instance is declared as `name instof Type(args);`"
    if value == "." and ctx.in_term:
        return "a term names the instances of this group; a path (`a.b`) is not allowed here"
    return None


def _end_of_file(expected: set[str], text: str, file: str, ctx: Context, where: str,
                 last: Any = None) -> Diagnostic:
    want, _ = _expected_words(expected, ctx.in_term, ctx.in_state)
    hint = None
    if ctx.unclosed is not None:
        u = ctx.unclosed
        closer = {"(": ")", "{": "}", "[": "]"}[u.value]
        hint = f"the `{u.value}` at line {u.line}, column {u.column} is never closed: add `{closer}`"
    span = _eof_span(text, file, last)
    return error("E0102", f"unexpected end of file{where}: expected {want}", span, hint)


def _bad_character(e: UnexpectedCharacters, text: str, file: str, ctx: Context, where: str) -> Diagnostic:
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
        if nxt not in ESCAPES:
            bl, bc = pos_of(text, i)
            shown = nxt if nxt.isprintable() and nxt else ""
            return error("E0103", f"unknown escape `\\{shown}` in a string",
                         Span(file, bl, bc, bl, bc + 1 + (1 if shown else 0)),
                         'the escapes are `\\"`, `\\\\`, `\\n` and `\\t`')
        i += 2
    return error("E0104", "unterminated string: no closing `\"` on this line",
                 Span(file, line, col, line, col + 1),
                 'close the string with `"`; write a line break inside a string as `\\n`')

