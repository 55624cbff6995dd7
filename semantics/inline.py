"""Inline terms: ``a , b? ; c~!`` as a spec of its own (``docs/language.md`` §2.4).

Every command that takes a spec also takes a term written on the command line. Each
name in it becomes a controller instance of a generated spec whose root process is
``main`` (:data:`ROOT`); the term is that process's event actions. A name may carry a
**suffix** giving its controller's behaviour, written right after it (no space):

========  ==============================================================
(none)    terminates (the default)
``?``     may terminate (may end, or run for ever)
``~``     runs forever (never ends by itself)
``!``     may fail (also ends with ``fail``); combines: ``a?!``, ``a~!``
``<x``    needs the input ``x``: can end only while ``x`` is fed
``>x``    feeds ``x``: while it runs, its output ``x`` feeds every ``<x``
========  ==============================================================

Behaviour given by options (:class:`Behaviours`, the flags ``--terminates``,
``--may-terminate``, ``--forever``, ``--may-fail``) combines with the suffixes; a name given
two different termination clauses is an error. A suffix on one occurrence of a name
applies to the name (one controller per name).

Data flow: ``b>x`` declares, for the instance ``b``, the connection set ``x`` holding a
connection from ``b``'s output ``x`` to the input ``x`` of every controller that needs
``x``, and activates it on every leaf of ``b`` (so ``a<x , b>x`` lets ``a`` end while ``b``
runs, and ``b>x ; a<x`` deadlocks). An ``<x`` that nothing feeds is never fed.

:func:`load_inline` returns a :class:`~semantics.frontend.FrontendResult` like
:func:`~semantics.frontend.load_file`: every diagnostic and every term position of the
model is located in the term as the user wrote it (file ``<term>`` or the name given),
so errors show carets under the term and witnesses point into it. Bad input is a
diagnostic, never an exception.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from semantics.diagnostics import Diagnostic, error
from semantics.frontend import FrontendResult, load_text
from semantics.model import Model, Position
from semantics.parse import parse_term
from semantics.span import Span
from semantics.syntax import BinOp, Ref, Term, Termination

__all__ = [
    "ROOT",
    "SUFFIXES",
    "Behaviours",
    "Controller",
    "InlineTerm",
    "is_inline",
    "load_inline",
    "names_of",
    "parse_inline",
    "term_names",
]

#: The root process of every inline term's spec.
ROOT = "main"

#: The suffixes and what they mean, in the order the docs list them.
SUFFIXES: tuple[tuple[str, str], ...] = (
    ("", "terminates (the default)"),
    ("?", "may terminate (may end, or run for ever)"),
    ("~", "runs forever (never ends by itself)"),
    ("!", "may fail (may also end with fail); combines with the above: a?! a~!"),
    ("<x", "needs the input x: can end only while x is fed"),
    (">x", "feeds x: while it runs, its output x feeds every <x"),
)

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
# A name immediately followed by one or more suffixes.
_SUFFIXED = re.compile(rf"(?<![A-Za-z0-9_])({_NAME})((?:[?~!]|[<>]{_NAME})+)")
_ITEM = re.compile(rf"[?~!]|[<>]({_NAME})")


@dataclass(frozen=True)
class Behaviours:
    """Controller behaviours given by options (names not listed: ``terminates``)."""

    may_terminate: frozenset[str] = frozenset()
    forever: frozenset[str] = frozenset()
    may_fail: frozenset[str] = frozenset()
    terminates: frozenset[str] = frozenset()

    def termination(self, name: str) -> Termination | None:
        """The termination an option gives ``name``, or ``None``."""
        if name in self.forever:
            return Termination.RUNS_FOREVER
        if name in self.may_terminate:
            return Termination.MAY_TERMINATE
        if name in self.terminates:
            return Termination.TERMINATES
        return None

    @property
    def named(self) -> frozenset[str]:
        """Every name an option mentions."""
        return self.terminates | self.may_terminate | self.forever | self.may_fail


@dataclass(frozen=True)
class Controller:
    """The controller an inline term's name stands for."""

    name: str
    termination: Termination = Termination.TERMINATES
    may_fail: bool = False
    needs: tuple[str, ...] = ()
    feeds: tuple[str, ...] = ()

    @property
    def type_name(self) -> str:
        return f"Ctl_{self.name}"

    def declaration(self) -> str:
        """Its ``controller`` declaration, on one line."""
        clauses: list[str] = []
        if self.needs:
            clauses.append(f"inputs {', '.join(self.needs)};")
        if self.feeds:
            clauses.append(f"outputs {', '.join(self.feeds)};")
        clauses.append(f"{self.termination.value};")
        if self.needs:
            clauses.append(f"needs {', '.join(self.needs)};")
        if self.may_fail:
            clauses.append("may fail;")
        return f"controller {self.type_name}(h) {{ {' '.join(clauses)} }}"

    @property
    def suffix(self) -> str:
        """The suffix that gives this behaviour (``""`` for the default)."""
        t = {Termination.TERMINATES: "", Termination.MAY_TERMINATE: "?", Termination.RUNS_FOREVER: "~"}
        return (
            t[self.termination]
            + ("!" if self.may_fail else "")
            + "".join(f"<{p}" for p in self.needs)
            + "".join(f">{p}" for p in self.feeds)
        )


@dataclass(frozen=True)
class InlineTerm:
    """A parsed inline term: ``term`` is the term without its suffixes (spans as written),
    ``controllers`` one per name in order of first occurrence, ``spec`` the generated spec
    and ``line`` the spec line the term starts on."""

    text: str
    file: str
    term: Term
    controllers: tuple[Controller, ...]
    spec: str
    line: int
    # Per term line (0-based): the columns where text was inserted and how much.
    inserted: tuple[tuple[tuple[int, int], ...], ...]

    @property
    def spec_file(self) -> str:
        return f"<spec of {self.file}>"

    def user_span(self, span: Span) -> Span | None:
        """A span of the generated spec on the term's lines, in the term as written."""
        last = self.line + len(self.inserted) - 1
        if span.file != self.spec_file or not (self.line <= span.line <= last):
            return None
        end_line = min(max(span.end_line, span.line), last)
        return Span(
            self.file,
            span.line - self.line + 1,
            self._column(span.line, span.column),
            end_line - self.line + 1,
            self._column(end_line, span.end_column),
        )

    def _column(self, spec_line: int, column: int) -> int:
        shift = 0
        for col, length in self.inserted[spec_line - self.line]:
            if column <= col + shift:
                break
            shift += min(length, column - (col + shift))
        return column - shift


def term_names(term: Term) -> list[str]:
    """The names of a term, in order of first occurrence (iterative: terms may be deep)."""
    out: list[str] = []
    seen: set[str] = set()
    stack: list[Term] = [term]
    while stack:
        t = stack.pop()
        if isinstance(t, Ref):
            if t.name.name not in seen:
                seen.add(t.name.name)
                out.append(t.name.name)
        else:
            assert isinstance(t, BinOp)
            stack.append(t.right)
            stack.append(t.left)
    return out


def _refs(term: Term) -> list[Ref]:
    out: list[Ref] = []
    stack: list[Term] = [term]
    while stack:
        t = stack.pop()
        if isinstance(t, Ref):
            out.append(t)
        else:
            assert isinstance(t, BinOp)
            stack.append(t.right)
            stack.append(t.left)
    return out


@dataclass
class _Draft:
    """A controller being put together from suffixes and options."""

    termination: Termination | None = None
    where: Span | None = None
    may_fail: bool = False
    needs: list[str] = dataclasses.field(default_factory=list)
    feeds: list[str] = dataclasses.field(default_factory=list)


def _line_starts(text: str) -> list[int]:
    starts = [0]
    for i, ch in enumerate(text):
        if ch == "\n":
            starts.append(i + 1)
    return starts


def _span_at(file: str, starts: list[int], begin: int, end: int) -> Span:
    import bisect

    line = bisect.bisect_right(starts, begin) - 1
    end_line = bisect.bisect_right(starts, max(begin, end - 1)) - 1
    return Span(file, line + 1, begin - starts[line] + 1, end_line + 1, end - starts[end_line] + 1)


_WORDS = {
    Termination.TERMINATES: "terminates",
    Termination.MAY_TERMINATE: "may terminate (?)",
    Termination.RUNS_FOREVER: "runs forever (~)",
}


def _strip_suffixes(text: str, file: str, drafts: dict[str, _Draft], diags: list[Diagnostic]) -> str:
    """``text`` with every suffix blanked (columns stay put); what they say goes to ``drafts``."""
    starts = _line_starts(text)
    chars = list(text)
    for m in _SUFFIXED.finditer(text):
        name = m.group(1)
        d = drafts.setdefault(name, _Draft())
        for item in _ITEM.finditer(m.group(2)):
            begin, end = m.start(2) + item.start(), m.start(2) + item.end()
            where = _span_at(file, starts, begin, end)
            tok = item.group(0)
            if tok in ("?", "~"):
                t = Termination.MAY_TERMINATE if tok == "?" else Termination.RUNS_FOREVER
                if d.termination is not None and d.termination is not t:
                    diags.append(_clash(name, d.termination, t, where))
                d.termination, d.where = t, where
            elif tok == "!":
                d.may_fail = True
            else:
                port = item.group(1)
                into, other = (d.needs, d.feeds) if tok[0] == "<" else (d.feeds, d.needs)
                if port in other:
                    diags.append(
                        error(
                            "E0208",
                            f"`{name}` both needs and feeds `{port}`",
                            where,
                            f"a controller cannot feed its own input: let another name feed it, "
                            f"e.g. `{name}<{port} , b>{port}`",
                        )
                    )
                elif port not in into:
                    into.append(port)
        for i in range(m.start(2), m.end(2)):
            chars[i] = " "
    return "".join(chars)


def _clash(name: str, was: Termination, now: Termination, where: Span) -> Diagnostic:
    return error(
        "E0208",
        f"`{name}` is given two termination clauses: {_WORDS[was]} and {_WORDS[now]}",
        where,
        "give each name at most one of `?` (may terminate) and `~` (runs forever), "
        "and no option that says otherwise",
    )


def parse_inline(
    text: str, file: str = "<term>", options: Behaviours | None = None
) -> tuple[InlineTerm | None, list[Diagnostic]]:
    """Parse an inline term with its suffixes and the options' behaviours; ``None`` and the
    diagnostics (located in ``text``) on bad input."""
    options = options or Behaviours()
    diags: list[Diagnostic] = []
    drafts: dict[str, _Draft] = {}
    stripped = _strip_suffixes(text, file, drafts, diags)
    term, syntax = parse_term(stripped, file)
    if term is None:
        return None, syntax
    names = term_names(term)
    whole = Span(file, 1, 1, 1, 1 + len(text.splitlines()[0] if text.strip() else ""))
    for name in names:
        d = drafts.setdefault(name, _Draft())
        given = options.termination(name)
        if given is not None and d.termination is not None and given is not d.termination:
            diags.append(_clash(name, d.termination, given, d.where or whole))
        if d.termination is None:
            d.termination = given
        d.may_fail = d.may_fail or name in options.may_fail
    if diags:
        return None, diags
    controllers = tuple(
        Controller(
            n,
            drafts[n].termination or Termination.TERMINATES,
            drafts[n].may_fail,
            tuple(drafts[n].needs),
            tuple(drafts[n].feeds),
        )
        for n in names
    )
    spec, line, inserted = _spec(stripped, term, controllers)
    return InlineTerm(text, file, term, controllers, spec, line, inserted), []


def _spec(
    stripped: str, term: Term, controllers: Sequence[Controller]
) -> tuple[str, int, tuple[tuple[tuple[int, int], ...], ...]]:
    """The generated spec, the line the term starts on, and the insertions per term line."""
    needers: dict[str, list[str]] = {}
    for c in controllers:
        for p in c.needs:
            needers.setdefault(p, []).append(c.name)
    # The sets each producer activates: only ports someone needs (a set with no
    # connection would be an empty declaration).
    active = {c.name: [p for p in c.feeds if p in needers] for c in controllers}
    lines = stripped.split("\n")
    inserts: list[list[tuple[int, str]]] = [[] for _ in lines]
    for ref in _refs(term):
        labels = active.get(ref.name.name) or []
        if not labels:
            continue
        # A ref's span runs to its `]` when it has brackets.
        row = ref.span.end_line - 1
        if ref.labels:
            inserts[row].append((ref.span.end_column - 1, "".join(f", {p}" for p in labels)))
        else:
            inserts[row].append((ref.span.end_column, f"[{', '.join(labels)}]"))
    out_lines: list[str] = []
    table: list[tuple[tuple[int, int], ...]] = []
    for row, line_text in enumerate(lines):
        pieces: list[str] = []
        prev = 0
        shifts: list[tuple[int, int]] = []
        for col, piece in sorted(inserts[row]):
            pieces.append(line_text[prev : col - 1])
            pieces.append(piece)
            shifts.append((col, len(piece)))
            prev = col - 1
        pieces.append(line_text[prev:])
        out_lines.append("".join(pieces))
        table.append(tuple(shifts))
    conns = []
    for c in controllers:
        for p in active[c.name]:
            body = " ".join(f"{c.name}, {p} -> {n}, {p};" for n in needers[p])
            conns.append(f"    internal_connections({c.name}, {p}) {{ {body} }}")
    insts = " ".join(f'{c.name} instof {c.type_name}("local");' for c in controllers)
    head = [
        *(c.declaration() for c in controllers),
        f"process {ROOT}() {{",
        f"    instantiated_processes {{ {insts} }}",
        *conns,
        "    internal_event_actions {",
    ]
    text = "\n".join([*head, *out_lines, "    }", "}"]) + "\n"
    return text, len(head) + 1, tuple(table)


def _relocated(inline: InlineTerm, d: Diagnostic) -> Diagnostic | None:
    """A diagnostic of the generated spec in the term as written; warnings about the
    generated declarations are dropped (nothing the user wrote), errors kept."""
    span = inline.user_span(d.span)
    if span is not None:
        return dataclasses.replace(d, span=span)
    return d if d.is_error else None


def _relocated_model(inline: InlineTerm, model: Model) -> Model:
    positions = []
    for p in model.positions:
        span = inline.user_span(p.span)
        positions.append(p if span is None else Position(p.pos, p.group_type, span, p.text))
    sources = {**model.sources, inline.file: inline.text}
    # The root stands for the whole term as written.
    lines = inline.text.split("\n")
    whole = Span(inline.file, 1, 1, len(lines), len(lines[-1]) + 1)
    instances = dict(model.instances)
    if ROOT in instances:
        instances[ROOT] = dataclasses.replace(instances[ROOT], span=whole)
    return dataclasses.replace(model, positions=tuple(positions), sources=sources, instances=instances)


def load_inline(text: str, file: str = "<term>", options: Behaviours | None = None) -> FrontendResult:
    """The front end's result for an inline term (see the module docstring)."""
    inline, diags = parse_inline(text, file, options)
    if inline is None:
        return FrontendResult(None, tuple(diags), {file: text})
    result = load_text(inline.spec, inline.spec_file)
    moved = tuple(x for x in (_relocated(inline, d) for d in result.diagnostics) if x is not None)
    sources = {**result.sources, file: text}
    model = None if result.model is None else _relocated_model(inline, result.model)
    return FrontendResult(model, moved, sources)


def is_inline(operand: str, exists: bool) -> bool:
    """Whether a command-line operand is a term rather than a file: it names no existing
    file (``exists``) and has no file extension of the toolkit's (``.dca``, ``.aut``)."""
    return not exists and not operand.endswith((".dca", ".aut"))


def names_of(texts: Iterable[str]) -> set[str]:
    """The names used in the inline terms among ``texts`` (unparsable ones contribute none)."""
    used: set[str] = set()
    for text in texts:
        stripped = _strip_suffixes(text, "<term>", {}, [])
        term, _ = parse_term(stripped)
        if term is not None:
            used.update(term_names(term))
    return used
