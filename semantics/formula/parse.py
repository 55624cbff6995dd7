"""Text -> :data:`~semantics.formula.syntax.Formula`, with located errors.

``parse_formula(text)`` parses with the LALR grammar in ``formula.lark`` and checks what
the grammar cannot: the operands of the action operators ``!`` ``&&`` ``||`` inside
``[ ]`` / ``< >`` are actions (not sequences), every fixpoint variable is bound, and each
occurs under an even number of negations (so that every fixpoint exists). Any problem
raises :class:`FormulaError` with the span of the offending text; ``origin`` places the
formula in its file (the position of its first character) so spans point into the spec.
A formula nested more than :data:`MAX_DEPTH` deep is refused, so that the recursive walks
over formulas (the tree transformer, path resolution, the model checker) stay bounded.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from semantics.formula import syntax as s
from semantics.span import Span

__all__ = ["MAX_DEPTH", "FormulaError", "Origin", "check_formula", "parse_formula"]

#: Deepest nesting of operators accepted in a formula; deeper is an error (see :func:`_check_depth`).
MAX_DEPTH = 200

_NAMES = {
    "LSQB": "`[`",
    "RSQB": "`]`",
    "LESSTHAN": "`<`",
    "MORETHAN": "`>`",
    "LPAR": "`(`",
    "RPAR": "`)`",
    "BANG": "`!`",
    "DOT": "`.`",
    "STAR": "`*`",
    "PLUS": "`+`",
    "VBAR": "`|`",
    "VAR": "a variable (X)",
    "PATTERN": "an instance pattern",
    "KIND": "`start`/`stop`/`done`/`fail`",
    "MU": "`mu`",
    "NU": "`nu`",
    "TRUE": "`true`",
    "FALSE": "`false`",
    "TAU": "`tau`",
    "STABLE": "`stable`",
    "FINAL": "`final`",
    "RUNNING": "`running`",
    "$END": "the end of the formula",
}


class FormulaError(Exception):
    """A formula that cannot be read, with where and (if known) how to fix it."""

    def __init__(self, message: str, span: Span, hint: str | None = None) -> None:
        super().__init__(f"{span}: {message}")
        self.message = message
        self.span = span
        self.hint = hint


@dataclass(frozen=True)
class Origin:
    """Where the formula text starts: ``file``, 1-based ``line`` and ``column``."""

    file: str = "<formula>"
    line: int = 1
    column: int = 1

    def span(self, line: int, column: int, end_line: int, end_column: int) -> Span:
        def place(ln: int, col: int) -> tuple[int, int]:
            return (self.line, self.column + col - 1) if ln == 1 else (self.line + ln - 1, col)

        a, b = place(line, column)
        c, d = place(end_line, end_column)
        return Span(self.file, a, b, c, d)


@lru_cache(maxsize=1)
def _parser() -> Lark:
    grammar = resources.files("semantics.formula").joinpath("formula.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", propagate_positions=True, maybe_placeholders=False)


class _Build(Transformer[Token, s.Formula]):
    def __init__(self, origin: Origin) -> None:
        super().__init__()
        self.origin = origin

    def _sp(self, meta: object) -> Span:
        m = meta
        if getattr(m, "empty", True):
            return Span.unknown(self.origin.file)
        return self.origin.span(m.line, m.column, m.end_line, m.end_column)  # type: ignore[attr-defined]

    def _action(self, r: s.Regex, op: str) -> s.Action:
        if isinstance(r, s.RAct):
            return r.action
        raise FormulaError(
            f"`{op}` applies to actions, not to the regular formula `{s.show_regex(r)}`",
            r.span,
            "write the action operators inside a single step, e.g. `!(done(a) || done(b))`",
        )

    # state formulas
    @v_args(meta=True)
    def true(self, meta: object, _c: list[object]) -> s.Formula:
        return s.FTrue(self._sp(meta))

    @v_args(meta=True)
    def false(self, meta: object, _c: list[object]) -> s.Formula:
        return s.FFalse(self._sp(meta))

    @v_args(meta=True)
    def stable(self, meta: object, _c: list[object]) -> s.Formula:
        return s.FStable(self._sp(meta))

    @v_args(meta=True)
    def final(self, meta: object, _c: list[object]) -> s.Formula:
        return s.FFinal(self._sp(meta))

    @v_args(meta=True)
    def running(self, meta: object, c: list[Token]) -> s.Formula:
        return s.FRunning(str(c[0]), self._sp(meta))

    @v_args(meta=True)
    def var(self, meta: object, c: list[Token]) -> s.Formula:
        return s.FVar(str(c[0]), self._sp(meta))

    @v_args(meta=True)
    def not_(self, meta: object, c: list[s.Formula]) -> s.Formula:
        return s.FNot(c[0], self._sp(meta))

    @v_args(meta=True)
    def and_(self, meta: object, c: list[s.Formula]) -> s.Formula:
        return s.FAnd(c[0], c[1], self._sp(meta))

    @v_args(meta=True)
    def or_(self, meta: object, c: list[s.Formula]) -> s.Formula:
        return s.FOr(c[0], c[1], self._sp(meta))

    @v_args(meta=True)
    def implies(self, meta: object, c: list[s.Formula]) -> s.Formula:
        return s.FImplies(c[0], c[1], self._sp(meta))

    @v_args(meta=True)
    def box(self, meta: object, c: list[object]) -> s.Formula:
        return s.FBox(c[0], c[1], self._sp(meta))  # type: ignore[arg-type]

    @v_args(meta=True)
    def diamond(self, meta: object, c: list[object]) -> s.Formula:
        return s.FDiamond(c[0], c[1], self._sp(meta))  # type: ignore[arg-type]

    @v_args(meta=True)
    def mu(self, meta: object, c: list[object]) -> s.Formula:
        return s.FMu(str(c[1]), c[2], self._sp(meta))  # type: ignore[arg-type]

    @v_args(meta=True)
    def nu(self, meta: object, c: list[object]) -> s.Formula:
        return s.FNu(str(c[1]), c[2], self._sp(meta))  # type: ignore[arg-type]

    # regular formulas and actions
    @v_args(meta=True)
    def ralt(self, meta: object, c: list[s.Regex]) -> s.Regex:
        return s.RAlt(c[0], c[1], self._sp(meta))

    @v_args(meta=True)
    def rseq(self, meta: object, c: list[s.Regex]) -> s.Regex:
        return s.RSeq(c[0], c[1], self._sp(meta))

    @v_args(meta=True)
    def rstar(self, meta: object, c: list[s.Regex]) -> s.Regex:
        return s.RStar(c[0], self._sp(meta))

    @v_args(meta=True)
    def rplus(self, meta: object, c: list[s.Regex]) -> s.Regex:
        return s.RPlus(c[0], self._sp(meta))

    @v_args(meta=True)
    def aor(self, meta: object, c: list[s.Regex]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.AOr(self._action(c[0], "||"), self._action(c[1], "||"), sp), sp)

    @v_args(meta=True)
    def aand(self, meta: object, c: list[s.Regex]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.AAnd(self._action(c[0], "&&"), self._action(c[1], "&&"), sp), sp)

    @v_args(meta=True)
    def anot(self, meta: object, c: list[s.Regex]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.ANot(self._action(c[0], "!"), sp), sp)

    @v_args(meta=True)
    def atrue(self, meta: object, _c: list[object]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.ATrue(sp), sp)

    @v_args(meta=True)
    def afalse(self, meta: object, _c: list[object]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.AFalse(sp), sp)

    @v_args(meta=True)
    def atau(self, meta: object, _c: list[object]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.ATau(sp), sp)

    @v_args(meta=True)
    def alabel(self, meta: object, c: list[Token]) -> s.Regex:
        sp = self._sp(meta)
        return s.RAct(s.ALabel(str(c[0]), str(c[1]), sp), sp)


def _expected(exc: UnexpectedInput) -> str:
    names = sorted({_NAMES.get(e, f"`{e.lower()}`") for e in getattr(exc, "expected", set()) or set()})
    if not names:
        return ""
    if len(names) > 6:
        names = [*names[:6], "…"]
    return "expected " + ", ".join(names)


def parse_formula(text: str, origin: Origin | None = None) -> s.Formula:
    """Parse and check ``text``; raises :class:`FormulaError` (located) on any problem."""
    org = origin or Origin()
    if not text.strip():
        raise FormulaError(
            "the formula is empty", org.span(1, 1, 1, 2), "write a formula such as `[true*] !final`"
        )
    try:
        tree = _parser().parse(text)
    except UnexpectedCharacters as e:
        raise FormulaError(
            f"unexpected character {text[e.pos_in_stream or 0]!r} in the formula",
            org.span(e.line, e.column, e.line, e.column + 1),
            _expected(e) or None,
        ) from None
    except UnexpectedEOF as e:
        lines = text.split("\n")
        ln, col = len(lines), len(lines[-1]) + 1
        raise FormulaError(
            "the formula ends too early", org.span(ln, col, ln, col + 1), _expected(e) or None
        ) from None
    except UnexpectedToken as e:
        tok = e.token
        if tok.type == "$END":
            lines = text.split("\n")
            ln, col = len(lines), len(lines[-1]) + 1
            raise FormulaError(
                "the formula ends too early", org.span(ln, col, ln, col + 1), _expected(e) or None
            ) from None
        raise FormulaError(
            f"unexpected `{tok}` in the formula",
            org.span(tok.line or 1, tok.column or 1, tok.end_line or 1, tok.end_column or 1),
            _expected(e) or None,
        ) from None
    if isinstance(tree, Tree):
        _check_depth(tree, org)
    try:
        built = _Build(org).transform(tree) if isinstance(tree, Tree) else tree
    except VisitError as e:
        if isinstance(e.orig_exc, FormulaError):
            raise e.orig_exc from None
        raise
    formula: s.Formula = built  # type: ignore[assignment]
    check_formula(formula)
    return formula


def _check_depth(tree: Tree[Token], origin: Origin) -> None:
    """Reject a formula nested deeper than :data:`MAX_DEPTH` (measured without recursion):
    the tree transformer, :func:`check_formula`, path resolution and the model checker all
    recurse on the nesting of a formula."""
    stack: list[tuple[Tree[Token], int]] = [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            m = node.meta
            span = (
                origin.span(m.line, m.column, m.end_line, m.end_column)
                if not getattr(m, "empty", True)
                else origin.span(1, 1, 1, 2)
            )
            raise FormulaError(
                f"the formula is nested more than {MAX_DEPTH} deep",
                span,
                "split it into several properties",
            )
        stack.extend((c, depth + 1) for c in node.children if isinstance(c, Tree))


def check_formula(f: s.Formula) -> None:
    """Every variable bound, and positive (under an even number of negations); else :class:`FormulaError`."""

    def walk(g: s.Formula, bound: dict[str, bool], positive: bool) -> None:
        if isinstance(g, s.FVar):
            if g.name not in bound:
                raise FormulaError(
                    f"the variable `{g.name}` is not bound",
                    g.span,
                    f"bind it with `mu {g.name}. …` or `nu {g.name}. …`",
                )
            if bound[g.name] != positive:
                raise FormulaError(
                    f"the variable `{g.name}` occurs under a negation, so its fixpoint need not exist",
                    g.span,
                    "push the negation inwards (`![a]X` is `<a>!X`, and negate the fixpoint instead)",
                )
        elif isinstance(g, s.FNot):
            walk(g.operand, bound, not positive)
        elif isinstance(g, s.FImplies):
            walk(g.left, bound, not positive)
            walk(g.right, bound, positive)
        elif isinstance(g, (s.FAnd, s.FOr)):
            walk(g.left, bound, positive)
            walk(g.right, bound, positive)
        elif isinstance(g, (s.FBox, s.FDiamond)):
            walk(g.operand, bound, positive)
        elif isinstance(g, (s.FMu, s.FNu)):
            walk(g.body, {**bound, g.var: positive}, positive)

    walk(f, {}, True)
