"""A Python API for notebooks: terms, LTSs and verdicts that draw themselves in Jupyter.

::

    from dcacli.notebook import term
    p = term("a ; (b , c)", may_fail="a")    # shown as its LTS
    q = term("a : (b , c)", may_fail="a")
    p.lts.hide("start(*)")                   # an LTS with labels hidden, drawn
    p.equiv(q)                               # a verdict: text, and the two LTSs side by side
    q.refines(p, model="T")                  # does q refine p in the traces model?

Jupyter calls ``_repr_svg_`` / ``_repr_html_`` / ``_repr_markdown_``; the same methods give
the pictures and texts outside Jupyter (the tests call them). Pictures need Graphviz's
``dot``; without it the objects still show their text (``_repr_markdown_``), and
``_repr_svg_`` raises :class:`~dcaverify.draw.PictureError` naming the fix.
"""

from __future__ import annotations

import html
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

from dcaverify.abstraction import LabelMap, View, Viewed, view, view_generic
from dcaverify.draw import Drawing, Options, PictureError, render, side_by_side, to_dot, trace_path
from dcaverify.equiv import Behaviours, Operand, load
from dcaverify.minimise import Equivalence, EquivResult, Relation, equivalent, parse_relation, quotient
from dcaverify.refinement import RefinementModel, RefinementResult, refines

__all__ = ["LTS", "Term", "Verdict", "aut", "spec", "term"]


def _names(value: str | Iterable[str]) -> frozenset[str]:
    if isinstance(value, str):
        return frozenset(n.strip() for n in value.split(",") if n.strip())
    return frozenset(value)


def _svg(dot_text: str) -> str:
    return render(dot_text, "svg").decode()


@dataclass(frozen=True)
class LTS:
    """An LTS as seen (a view, hidden and renamed labels), drawn with ``_repr_svg_``."""

    operand: Operand
    title: str
    which: View = View.EXACT
    labels: LabelMap = field(default_factory=LabelMap)
    project: tuple[str, ...] | None = None
    highlight: int | None = None

    @property
    def viewed(self) -> Viewed:
        if self.operand.lts is None:
            return view_generic(self.operand.generic, self.labels)
        return view(self.operand.lts, self.which, self.operand.name, self.labels)

    @property
    def n_states(self) -> int:
        return self.viewed.lts.n_states

    @property
    def n_transitions(self) -> int:
        return len(self.viewed.lts.transitions)

    def with_view(self, which: str) -> LTS:
        """The ``exact``, ``events`` or ``unordered`` view (see :mod:`dcaverify.abstraction`)."""
        return replace(self, which=View.parse(which))

    def collapse(self) -> LTS:
        return self.with_view("unordered")

    def hide(self, *patterns: str) -> LTS:
        return replace(self, labels=LabelMap((*self.labels.hide, *patterns), self.labels.rename))

    def renamed(self, *pairs: str) -> LTS:
        """Labels renamed, each pair written ``FROM=TO`` as on the command line."""
        extra = LabelMap.parse((), pairs)
        return replace(self, labels=LabelMap(self.labels.hide, (*self.labels.rename, *extra.rename)))

    def projected(self, *names: str) -> LTS:
        return replace(self, project=tuple(names))

    def at(self, state: int | None) -> LTS:
        """The same LTS with ``state`` highlighted (the animator's current state)."""
        return replace(self, highlight=state)

    def minimise(self, equivalence: str = "branching") -> LTS:
        """The quotient, as an LTS read from an ``.aut`` file would be (states are classes)."""
        rel = Equivalence.parse(equivalence)
        q, _mapping = quotient(self.viewed.lts, rel)
        return LTS(Operand(q), f"{self.title} minimised ({rel.description})")

    def dot(self) -> str:
        o = Options(project=self.project, highlight=self.highlight, title=self.title)
        return to_dot(Drawing.of(self.viewed), o)

    def equiv(self, other: LTS | Term, equivalence: str = "branching") -> Verdict:
        b = other.lts if isinstance(other, Term) else other
        rel = parse_relation(equivalence)
        result = equivalent(self.viewed.lts, b.viewed.lts, rel, names=("A", "B"), with_formula=True)
        return Verdict(self, b, result, rel)

    def refines(self, spec: LTS | Term, model: str = "FD") -> Verdict:
        """Whether this LTS refines ``spec`` in model ``T``, ``F`` or ``FD``."""
        s = spec.lts if isinstance(spec, Term) else spec
        result = refines(s.viewed.lts, self.viewed.lts, RefinementModel.parse(model))
        return Verdict(s, self, result, None)

    def _repr_markdown_(self) -> str:
        size = f"{self.n_states} states, {self.n_transitions} transitions"
        return f"**{self.title}**: {size} ({self.which.value} view)"

    def _repr_svg_(self) -> str:
        return _svg(self.dot())


@dataclass(frozen=True)
class Term:
    """An inline term with the behaviour of its leaves; shown as its LTS."""

    text: str
    behaviours: Behaviours
    max_states: int = 200_000

    @property
    def lts(self) -> LTS:
        return LTS(load(self.text, "term", self.behaviours, self.max_states), self.text)

    def equiv(self, other: Term | LTS, equivalence: str = "branching") -> Verdict:
        return self.lts.equiv(other, equivalence)

    def refines(self, spec: Term | LTS, model: str = "FD") -> Verdict:
        return self.lts.refines(spec, model)

    def _repr_markdown_(self) -> str:
        return f"`{self.text}` — {self.lts._repr_markdown_()}"

    def _repr_svg_(self) -> str:
        return self.lts._repr_svg_()


@dataclass(frozen=True)
class Verdict:
    """An equivalence (``relation`` set) or refinement verdict, with its counterexample."""

    a: LTS
    b: LTS
    result: EquivResult | RefinementResult
    relation: Relation | None

    def __bool__(self) -> bool:
        return self.result.equivalent if isinstance(self.result, EquivResult) else self.result.holds

    @property
    def trace(self) -> list[str]:
        if isinstance(self.result, EquivResult):
            return list(self.result.trace or [])
        c = self.result.counterexample
        return list(c.trace) if c is not None else []

    def text(self) -> str:
        if isinstance(self.result, RefinementResult):
            return self.result.explain(f"`{self.a.title}`", f"`{self.b.title}`")
        assert self.relation is not None
        verdict = "equivalent" if self.result.equivalent else "not equivalent"
        lines = [f"`{self.a.title}` and `{self.b.title}`: {verdict} ({self.relation.description})"]
        if self.result.explanation:
            lines.append(self.result.explanation.replace(" A ", " the first ").replace(" B ", " the second "))
        return "\n".join(lines)

    def dot(self) -> str:
        weak = True if self.relation is None else self.relation.weak

        def opts(x: LTS, title: str) -> Options:
            path, end = trace_path(x.viewed.lts, self.trace, weak)
            return Options(project=x.project, highlight=end, marked=frozenset(path), title=title)

        first = "SPEC" if self.relation is None else "A"
        second = "IMPL" if self.relation is None else "B"
        return side_by_side(
            Drawing.of(self.a.viewed),
            opts(self.a, f"{first}: {self.a.title}"),
            Drawing.of(self.b.viewed),
            opts(self.b, f"{second}: {self.b.title}"),
            self.text().partition("\n")[0],
        )

    def _repr_markdown_(self) -> str:
        return "\n\n".join(self.text().splitlines())

    def _repr_html_(self) -> str:
        body = "".join(f"<p>{html.escape(line)}</p>" for line in self.text().splitlines())
        try:
            picture = _svg(self.dot())
        except PictureError as e:  # the text is worth showing without the picture
            picture = f"<p><em>{html.escape(str(e))}</em></p>"
        return f"<div>{body}{picture}</div>"

    def _repr_svg_(self) -> str:
        return _svg(self.dot())


def term(
    text: str,
    *,
    terminates: str | Iterable[str] = (),
    may_terminate: str | Iterable[str] = (),
    forever: str | Iterable[str] = (),
    may_fail: str | Iterable[str] = (),
    max_states: int = 200_000,
) -> Term:
    """An inline term; the behaviour options are those of ``dca equiv`` (names not given
    terminate)."""
    b = Behaviours(
        may_terminate=_names(may_terminate),
        forever=_names(forever),
        may_fail=_names(may_fail),
        terminates=_names(terminates),
    )
    return Term(text, b, max_states)


def spec(path: str, max_states: int = 200_000) -> LTS:
    """A ``.dca`` spec's LTS (its first root)."""
    return LTS(load(path, path, Behaviours(), max_states), path)


def aut(path: str) -> LTS:
    """An LTS read from an ``.aut`` file."""
    return LTS(load(path, path, Behaviours(), 1), path)
