"""Event-action terms: precedence, associativity, labels, parentheses and spans."""

from __future__ import annotations

import pytest

from semantics.parse import parse, parse_term
from semantics.span import Span
from semantics.syntax import BinOp, EventActionsSection, Ident, Op, ProcessDecl, Ref, Term


def R(name: str, *labels: str) -> Ref:
    return Ref(Ident(name), tuple(Ident(x) for x in labels))


def B(op: str, left: Term, right: Term) -> BinOp:
    return BinOp(Op(op), left, right)


def term(text: str) -> Term:
    t, diags = parse_term(text)
    assert diags == [], diags
    assert t is not None
    return t


a, b, c, d, e = (R(x) for x in "abcde")


def test_the_reference_example_of_precedence() -> None:
    # docs/language.md §2: `a, b ; c # d : e` is `a, (b ; (c # (d : e)))`.
    assert term("a, b ; c # d : e") == B(",", a, B(";", b, B("#", c, B(":", d, e))))


def test_precedence_the_other_way_round() -> None:
    assert term("a : b # c ; d , e") == B(",", B(";", B("#", B(":", a, b), c), d), e)


@pytest.mark.parametrize("op", [",", ";", "#"])
def test_associative_operators_group_to_the_left(op: str) -> None:
    assert term(f"a {op} b {op} c") == B(op, B(op, a, b), c)


@pytest.mark.parametrize("op", [":", ":;"])
def test_conditional_operators_group_to_the_right(op: str) -> None:
    assert term(f"a {op} b {op} c") == B(op, a, B(op, b, c))


def test_colon_and_recurrent_share_one_level_and_group_right() -> None:
    assert term("a : b :; c") == B(":", a, B(":;", b, c))
    assert term("a :; b : c") == B(":;", a, B(":", b, c))


def test_parentheses_override_precedence_and_associativity() -> None:
    assert term("(a, b) ; c") == B(";", B(",", a, b), c)
    assert term("a, (b, c)") == B(",", a, B(",", b, c))
    assert term("(a : b) : c") == B(":", B(":", a, b), c)
    assert term("((((a))))") == a


def test_left_and_right_nesting_are_different_trees() -> None:
    assert term("a, (b, c)") != term("(a, b), c")


def test_recurrent_is_one_token_and_colon_then_semicolon_is_not() -> None:
    assert term("a:;b") == B(":;", a, b)
    # `:` followed by `;` with a space is two operators, and `a : ; b` is then an error.
    t, diags = parse_term("a : ; b")
    assert t is None and diags[0].code == "E0101"


def test_labels_select_connection_sets() -> None:
    assert term("forcedata[lbl1], compliant[lbl1, lbl2]") == B(
        ",", R("forcedata", "lbl1"), R("compliant", "lbl1", "lbl2")
    )


def test_the_compliant_motion_term() -> None:
    t = term("hit # (forcedata[lbl1], compliant[lbl1], puma)")
    assert t == B("#", R("hit"), B(",", B(",", R("forcedata", "lbl1"), R("compliant", "lbl1")), R("puma")))


def test_tidy_up_term() -> None:
    t = term("timeout # (FindObjectA:PlaceA, FindObjectB:PlaceB, FindObjectC:PlaceC)")
    pairs = [B(":", R(f"FindObject{x}"), R(f"Place{x}")) for x in "ABC"]
    assert t == B("#", R("timeout"), B(",", B(",", pairs[0], pairs[1]), pairs[2]))


@pytest.mark.parametrize("word", ["process", "done", "start", "instof", "host", "never", "may", "runs"])
def test_keywords_are_names_inside_terms(word: str) -> None:
    assert term(f"{word}, x[{word}]") == B(",", R(word), R("x", word))


def test_comments_inside_terms() -> None:
    assert term("a /* first */ , // then\n b") == B(",", a, b)


def test_empty_event_actions_section_has_no_term() -> None:
    spec, diags = parse("process main() { internal_event_actions { } }")
    assert diags == [] and spec is not None
    proc = spec.items[0]
    assert isinstance(proc, ProcessDecl)
    assert proc.sections == (EventActionsSection(None),)


def test_spans_of_term_nodes() -> None:
    t = term("a, bb[l1]\n  # c")
    assert isinstance(t, BinOp)
    assert t.span == Span("<string>", 1, 1, 2, 6)
    left, right = t.left, t.right
    assert isinstance(left, Ref) and left.span == Span("<string>", 1, 1, 1, 2)
    assert isinstance(right, BinOp) and right.span == Span("<string>", 1, 4, 2, 6)
    bb = right.left
    assert isinstance(bb, Ref)
    assert bb.span == Span("<string>", 1, 4, 1, 10)  # the labels are part of the reference
    assert bb.name.span == Span("<string>", 1, 4, 1, 6)
    assert bb.labels[0].span == Span("<string>", 1, 7, 1, 9)


def test_spans_carry_the_file_name() -> None:
    t, _ = parse_term("a ; b", file="door.dca")
    assert t is not None and t.span.file == "door.dca"


def test_a_term_in_parentheses_has_the_span_of_its_inside() -> None:
    t = term("( a , b )")
    assert t.span == Span("<string>", 1, 3, 1, 8)


def test_parse_term_rejects_an_empty_text() -> None:
    t, diags = parse_term("   ")
    assert t is None and [d.code for d in diags] == ["E0102"]


def test_parse_term_rejects_a_whole_spec() -> None:
    t, diags = parse_term("process main() {}")
    assert t is None and diags[0].code == "E0101"
