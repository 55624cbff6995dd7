"""The one printer's two styles (:mod:`semantics.printer`): CANONICAL and SHORT, on parsed
and elaborated terms, properties, and the abbreviated texts of every subterm."""

from __future__ import annotations

import time

from semantics.frontend import load_text
from semantics.model import Bin, Leaf, TermNode
from semantics.parse import parse_term
from semantics.printer import (
    Style,
    format_property,
    format_term,
    print_formula,
    print_term,
    show_property,
    show_term,
    subterm_texts,
)
from semantics.syntax import (
    Always,
    BinOp,
    BoolBin,
    BoolOp,
    EventKind,
    EventPat,
    Formula,
    Ident,
    Never,
    Not,
    Op,
    PathRef,
    Precedence,
    Ref,
    Response,
    Running,
    RunsForever,
    StringLit,
    Term,
)


def _term(text: str) -> Term:
    term, diags = parse_term(text)
    assert term is not None and not diags, diags
    return term


def _running(name: str) -> Running:
    return Running(PathRef((Ident(name),)))


def test_short_spells_out_the_grouping_within_a_level() -> None:
    t = _term("a : (b :; c)")
    assert print_term(t) == "a : b :; c"
    assert show_term(t) == print_term(t, Style.SHORT) == "a : (b :; c)"
    # Elsewhere the two agree: the fewest parentheses that keep the tree.
    for text in ("a, b, c", "a, (b, c)", "(a : b) : c", "a : b : c", "(a, b) ; c # d[l, m]", "a # (b # c)"):
        assert show_term(_term(text)) == format_term(_term(text)) == text


def test_parsed_and_elaborated_terms_print_alike() -> None:
    res = load_text(
        "controller C() { terminates; }\n"
        "process main() {\n"
        "    instantiated_processes { a instof C(); b instof C(); c instof C(); }\n"
        "    internal_event_actions { a : (b :; c) , (a # b) ; c }\n"
        "}\n"
    )
    assert res.model is not None, res.diagnostics
    node = res.model.term_of("main")
    assert node is not None
    ast = _term("a : (b :; c) , (a # b) ; c")
    for style in Style:
        assert print_term(node, style) == print_term(ast, style)
    assert show_term(node) == "a : (b :; c), a # b ; c"


def test_short_parenthesises_every_nested_connective() -> None:
    a, b, c = _running("a"), _running("b"), _running("c")
    f = BoolBin(BoolOp.OR, BoolBin(BoolOp.AND, a, b), Not(BoolBin(BoolOp.OR, c, a)))
    assert print_formula(f) == "running(a) && running(b) || !(running(c) || running(a))"
    assert print_formula(f, Style.SHORT) == "(running(a) && running(b)) || !(running(c) || running(a))"
    chain = BoolBin(BoolOp.AND, BoolBin(BoolOp.AND, a, b), c)
    assert show_property(Never(chain)) == "never (running(a) && running(b)) && running(c)"
    assert format_property(Always(chain)) == "always running(a) && running(b) && running(c)"
    assert show_property(Never(Not(Not(a)))) == "never !!running(a)"


def test_the_other_properties() -> None:
    e1 = EventPat(EventKind.START, PathRef((Ident("x"), Ident("y"))))
    e2 = EventPat(EventKind.DONE, PathRef((Ident("z"),)))
    assert show_property(RunsForever()) == "runs forever"
    assert show_property(Response(e1, e2)) == "after start(x.y) eventually done(z)"
    assert show_property(Precedence(e2, e1)) == "done(z) only after start(x.y)"
    f = Formula(StringLit('[true*] <done("a")> true'))
    # Messages quote the text as written; the canonical form re-escapes it.
    assert show_property(f) == 'formula "[true*] <done("a")> true"'
    assert format_property(f) == 'formula "[true*] <done(\\"a\\")> true"'


def _preorder(t: Term) -> list[Term]:
    out: list[Term] = []
    stack = [t]
    while stack:
        n = stack.pop()
        out.append(n)
        if isinstance(n, BinOp):
            stack += [n.right, n.left]
    return out


def test_subterm_texts_are_the_subterms_texts_in_preorder() -> None:
    t = _term("(a, b) ; c # d[l] : (e :; f), g")
    assert subterm_texts(t) == [format_term(n) for n in _preorder(t)]


def test_long_subterm_texts_are_abbreviated_in_linear_time() -> None:
    t: Term = Ref(Ident("first"))
    for i in range(30_000):
        t = BinOp(Op.PAR, t, Ref(Ident(f"x{i}")))
    t0 = time.perf_counter()
    texts = subterm_texts(t, max_len=160, end=60)
    assert time.perf_counter() - t0 < 10
    whole = format_term(t)
    assert texts[0] == f"{whole[:60]} ... {whole[-60:]}"
    assert texts[-1] == "x29999"
    for text in texts:
        assert len(text) <= 160 or len(text) == 60 + 5 + 60


def test_elaborated_leaves_and_labels() -> None:
    node: TermNode = Bin(0, Op.DIS, Leaf(1, "a", ("l", "m")), Leaf(2, "b"))
    assert print_term(node) == show_term(node) == "a[l, m] # b"
    assert print_term(Leaf(0, "solo")) == "solo"
