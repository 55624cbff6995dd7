"""Text -> AST: the DCA parser (``docs/language.md`` §2, plus the ``properties`` extension).

Public API::

    parse(text, file="<string>")      -> (Spec | None, diagnostics)
    parse_term(text, file="<string>") -> (Term | None, diagnostics)
    read_source(path)                 -> (text | None, diagnostics)
    parse_file(path)                  -> (Spec | None, diagnostics, text | None)

None of them raises on bad input: every problem becomes a :class:`~semantics.diagnostics.Diagnostic`
(``E0001``/``E0002`` reading, ``E0101``–``E0105`` syntax). Every syntax error of the text is
reported, in order, without cascades (:mod:`semantics.parse_recover` repairs the parse after
each one): the first :data:`MAX_SYNTAX_ERRORS`, then one note ``E0106`` "and N more". The
result is ``None`` exactly when there is an error.

How it works. The grammar is ``semantics/grammar.lark``; the parser is in four modules of
one job each. :mod:`semantics.parse_lexer`: a contextual lexer of our own (one regular
expression made from the grammar's terminals). :mod:`semantics.parse_lalr`: lark builds the
LALR(1) table once per process, and a small driver over it runs the rule callbacks of
:mod:`semantics.parse_build` while it reduces, so no parse tree is built, and nothing
recurses on the depth of the input: operator chains of any length (``a, a, a, ...``
100,000 long) parse into a left-deep tree. When the input has an error, lark's own parser
loop re-parses it and :mod:`semantics.parse_errors` describes the error from its state;
then :mod:`semantics.parse_recover` parses it once more, repairing, to find the others.
(The driver exists for speed: lark's loop is about 1.5x slower on large specs; a test
checks both build the same trees.) Reading files is :mod:`semantics.source`. The cyclic
garbage collector is paused while a parse runs.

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
its last (a term in parentheses has the span of what is inside them; a node that contains
a parenthesised one spans its parentheses too: ``c # (a ; b)`` runs to the `)`).
"""

from __future__ import annotations

from typing import Any

from lark import Lark
from lark.exceptions import UnexpectedCharacters, UnexpectedInput

from semantics.diagnostics import Diagnostic, Severity, error
from semantics.gcpause import gc_paused
from semantics.parse_errors import syntax_error, too_deep
from semantics.parse_lalr import Fail, fast_driver, lark_parser
from semantics.parse_lalr import grammar_text as grammar_text  # public: grammar fuzzing, docs
from semantics.parse_lexer import MAX_NESTING, STATE, TooDeep
from semantics.parse_recover import recover
from semantics.source import read_source
from semantics.span import Span
from semantics.syntax import Spec, Term

__all__ = ["MAX_NESTING", "MAX_SYNTAX_ERRORS", "parse", "parse_file", "parse_term", "read_source"]

#: Syntax errors listed for one text; the rest are counted in one note.
MAX_SYNTAX_ERRORS = 20


def _run(text: str, file: str, start: str) -> tuple[Any, list[Diagnostic]]:
    parser = lark_parser()
    STATE.file = file
    STATE.text = text
    # The cyclic GC finds no garbage in a tree being built (see gcpause).
    with gc_paused():
        return _run_paused(parser, text, file, start)


def _run_paused(parser: Lark, text: str, file: str, start: str) -> tuple[Any, list[Diagnostic]]:
    try:
        try:
            return fast_driver().parse(text, start), []
        except (Fail, UnexpectedCharacters):
            pass
        return parser.parse(text, start=start), []  # raises, with lark's context for the message
    except TooDeep as e:
        return None, [too_deep(e.token, file)]
    except UnexpectedInput as e:
        return None, _all_errors(syntax_error(e, text, file, start), text, file, start)
    except RecursionError:  # pragma: no cover - nothing here recurses; kept as a last guard
        return None, [error("E0105", "nesting too deep", Span(file, 1, 1, 1, 1))]
    finally:
        STATE.text = ""
        STATE.parens.clear()


def _all_errors(first: Diagnostic, text: str, file: str, start: str) -> list[Diagnostic]:
    """``first`` (lark's report, the words a single error always had) and the errors that
    recovery finds after it, capped at :data:`MAX_SYNTAX_ERRORS` plus a note."""
    found, complete = recover(fast_driver(), text, file, start)
    here = (first.span.line, first.span.column)
    found = [first, *(d for d in found if (d.span.line, d.span.column) > here)]
    if len(found) <= MAX_SYNTAX_ERRORS and complete:
        return found
    more = len(found) - MAX_SYNTAX_ERRORS
    cut = found[min(MAX_SYNTAX_ERRORS, len(found) - 1)]
    counted = f"{more} more syntax error{'s' if more != 1 else ''}" if complete \
        else f"at least {max(more, 1)} more syntax errors (the count stopped there)"
    note = Diagnostic(Severity.NOTE, "E0106", f"and {counted}", cut.span,
                      "fix the errors above and check again to see the rest")
    return [*found[:MAX_SYNTAX_ERRORS], note]


def _reference_parse(text: str, start: str = "start", file: str = "<string>") -> Any:
    """Parse with lark's own LALR loop (no fast path); raises lark's exceptions.

    For the differential test that the fast :class:`LalrDriver` builds the same trees.
    """
    STATE.file = file
    STATE.text = text
    try:
        return lark_parser().parse(text, start=start)
    finally:
        STATE.text = ""
        STATE.parens.clear()


def parse(text: str, file: str = "<string>") -> tuple[Spec | None, list[Diagnostic]]:
    """Parse a whole spec. An empty (or all-comment) text is a valid, empty spec.

    Returns ``(spec, [])`` or ``(None, [every syntax error])``; never raises on bad input.
    """
    result, diags = _run(text, file, "start")
    return result, diags


def parse_term(text: str, file: str = "<string>") -> tuple[Term | None, list[Diagnostic]]:
    """Parse an event-action term alone (``a, b ; c``), for ``dca equiv`` and tests."""
    result, diags = _run(text, file, "term_only")
    return result, diags


def parse_file(path: str) -> tuple[Spec | None, list[Diagnostic], str | None]:
    """:func:`read_source` then :func:`parse`: ``(spec, diagnostics, text)``; ``text`` is ``None``
    when the file could not be read (so that diagnostics can be rendered with their source)."""
    text, diags = read_source(path)
    if text is None:
        return None, diags, None
    spec, diags = parse(text, path)
    return spec, diags, text

