"""The operator table (:mod:`semantics.operators`) against everything that restates it.

The grammar writes precedence and associativity as rules, the language reference
(``docs/language.md``) as a table, the parse hints as words, the runtime keeps its own
copy of the operator set (it may not import the compiler), and the printer and the
configuration layout read the table. Each test here fails when one of them drifts.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

import dcagen.runtime.term as rt
from semantics.operators import OPERATORS, Assoc, Op, by_symbol
from semantics.parse import parse_term
from semantics.printer import format_term
from semantics.syntax import BinOp, Ident, Ref, Term


def _ref(name: str) -> Ref:
    return Ref(Ident(name))


def _parse(text: str) -> Term:
    term, diags = parse_term(text)
    assert term is not None and not diags, (text, diags)
    return term


def test_the_table_has_one_row_per_operator_in_order() -> None:
    assert list(OPERATORS) == list(Op)
    for op, row in OPERATORS.items():
        assert row.symbol == op.value == op.symbol
        assert by_symbol(row.symbol) is op
        assert op.precedence == row.precedence
        assert op.right_assoc == (row.assoc is Assoc.RIGHT)
    assert by_symbol("+") is None
    # Loosest first, as the docs and the enum's order promise.
    assert [OPERATORS[op].precedence for op in Op] == sorted(OPERATORS[op].precedence for op in Op)


def test_the_runtime_has_the_same_operators() -> None:
    # Same names, same symbols (the order of the runtime's enum is its own).
    assert {op.name: op.value for op in rt.Op} == {op.name: op.value for op in Op}


@pytest.mark.parametrize("op", list(Op), ids=lambda op: op.name)
def test_the_runtime_flattens_exactly_the_reassociable_operators(op: Op) -> None:
    # `a op (b op c)`: merged into one n-ary node iff the nesting changes no reaction.
    run_op = rt.Op[op.name]
    a, b, c = rt.Leaf("a"), rt.Leaf("b"), rt.Leaf("c")
    flat = rt.flatten(rt.Node(run_op, (a, rt.Node(run_op, (b, c)))))
    assert isinstance(flat, rt.Node)
    assert (len(flat.children) == 3) == OPERATORS[op].reassociable


@pytest.mark.parametrize(("first", "second"), list(itertools.product(Op, repeat=2)),
                         ids=lambda op: op.name)
def test_the_grammar_groups_as_the_table_says(first: Op, second: Op) -> None:
    a, b, c = _ref("a"), _ref("b"), _ref("c")
    tree = _parse(f"a {first.symbol} b {second.symbol} c")
    p1, p2 = OPERATORS[first].precedence, OPERATORS[second].precedence
    if p1 == p2:
        left_first = OPERATORS[first].assoc is Assoc.LEFT
    else:
        left_first = p1 > p2
    expected = BinOp(second, BinOp(first, a, b), c) if left_first else BinOp(first, a, BinOp(second, b, c))
    assert tree == expected


@pytest.mark.parametrize(("outer", "inner"), list(itertools.product(Op, repeat=2)),
                         ids=lambda op: op.name)
def test_the_printer_keeps_every_grouping(outer: Op, inner: Op) -> None:
    # Both groupings of every pair print to a text that parses back to the same tree,
    # with parentheses exactly where the table says the grammar would group otherwise.
    a, b, c = _ref("a"), _ref("b"), _ref("c")
    left = BinOp(outer, BinOp(inner, a, b), c)
    right = BinOp(outer, a, BinOp(inner, b, c))
    for tree in (left, right):
        assert _parse(format_term(tree)) == tree
    po, pi = OPERATORS[outer].precedence, OPERATORS[inner].precedence
    right_level = OPERATORS[outer].assoc is Assoc.RIGHT
    assert ("(" in format_term(left)) == (pi < po or (pi == po and right_level))
    assert ("(" in format_term(right)) == (pi < po or (pi == po and not right_level))


def test_the_missing_operator_hint_names_every_operator() -> None:
    # Two instances in a row: the message lists the operators and the hint says what each
    # does, in the table's words.
    term, diags = parse_term("a b")
    assert term is None and len(diags) == 1
    message, hint = diags[0].message, diags[0].hint or ""
    for op, row in OPERATORS.items():
        assert f"`{row.symbol}`" in message, op
        assert f"`{row.symbol}` ({row.word})" in hint, op


def test_the_language_reference_states_the_table() -> None:
    # docs/language.md's precedence table: one row per level, its operators in backticks,
    # the grouping as the first word of the last column.
    doc = (Path(__file__).resolve().parents[2] / "docs" / "language.md").read_text(encoding="utf-8")
    rows: dict[str, tuple[int, str]] = {}
    for line in doc.splitlines():
        m = re.match(r"\|\s*(\d+)[^|]*\|([^|]*)\|[^|]*\|\s*(left|right)\b", line)
        if m:
            for symbol in re.findall(r"`([^`]+)`", m.group(2)):
                rows[symbol] = (int(m.group(1)), m.group(3))
    assert rows == {row.symbol: (row.precedence, row.assoc.value) for row in OPERATORS.values()}
