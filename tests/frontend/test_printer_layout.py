"""The canonical layout of ``format_spec`` and the minimal parentheses of ``format_term``."""

from __future__ import annotations

import pytest

from semantics.parse import parse, parse_term
from semantics.printer import format_formula, format_spec, format_string, format_term
from semantics.syntax import BinOp, EventActionsSection, Ident, Op, ProcessDecl, Ref, Spec, StringLit, Term


def canon(text: str) -> str:
    spec, diags = parse(text)
    assert diags == [] and spec is not None
    return format_spec(spec)


def canon_term(text: str) -> str:
    t, diags = parse_term(text)
    assert diags == [] and t is not None
    return format_term(t)


def test_layout_of_a_whole_spec() -> None:
    messy = """
    import "a.dca"; import "b.dca";
    controller C(h) { inputs In1,In2; outputs Out; may   terminate; needs In1; may fail; uses arm; }
    controller E() {}
    process G(h1,h2) { host(h1) instantiated-processes { a instof C(h1, "x\\"y", 0.5); b instof C(h2); }
      external-io { In = a, In1; }
      internal-connections(a, l1) { a, Out -> b, In1; }
      internal-event-actions { a[l1] , (b ; a) # b }
      properties { p: never running(a) && running(b); after start(a) eventually done(b); }
      external_io {}
    }
    process main() { }
    """
    assert canon(messy) == (
        'import "a.dca";\n'
        'import "b.dca";\n'
        "\n"
        "controller C(h) {\n"
        "    inputs In1, In2;\n"
        "    outputs Out;\n"
        "    may terminate;\n"
        "    needs In1;\n"
        "    may fail;\n"
        "    uses arm;\n"
        "}\n"
        "\n"
        "controller E() {}\n"
        "\n"
        "process G(h1, h2) {\n"
        "    host(h1)\n"
        "    instantiated_processes {\n"
        '        a instof C(h1, "x\\"y", 0.5);\n'
        "        b instof C(h2);\n"
        "    }\n"
        "    external_io {\n"
        "        In = a, In1;\n"
        "    }\n"
        "    internal_connections(a, l1) {\n"
        "        a, Out -> b, In1;\n"
        "    }\n"
        "    internal_event_actions {\n"
        "        a[l1], ((b ; a) # b)\n"
        "    }\n"
        "    properties {\n"
        "        p: never running(a) && running(b);\n"
        "        after start(a) eventually done(b);\n"
        "    }\n"
        "    external_io {}\n"
        "}\n"
        "\n"
        "process main() {}\n"
    )


def test_empty_spec_prints_as_nothing() -> None:
    assert format_spec(Spec(())) == ""


def test_comments_are_not_kept() -> None:
    assert canon("// c\nprocess main() { /* x */ }\n") == "process main() {}\n"


@pytest.mark.parametrize(
    ("written", "printed"),
    [
        ("a, b ; c # d : e", "a, b ; c # d : e"),
        ("(a, b), c", "a, b, c"),
        ("a, (b, c)", "a, (b, c)"),
        ("(a ; b) ; c", "a ; b ; c"),
        ("a ; (b ; c)", "a ; (b ; c)"),
        ("a # (b # c)", "a # (b # c)"),
        ("a : (b : c)", "a : b : c"),
        ("(a : b) : c", "(a : b) : c"),
        ("(a :; b) : c", "(a :; b) : c"),
        ("a :; (b : c)", "a :; b : c"),
        ("(a, b) ; c", "(a, b) ; c"),
        ("a, (b ; c)", "a, b ; c"),
        ("(a # b) : c", "(a # b) : c"),
        ("a : (b # c)", "a : (b # c)"),
        ("((a))", "a"),
        ("x[l1,l2]:y", "x[l1, l2] : y"),
        ("hit # (forcedata[lbl1], compliant[lbl1], puma)", "hit # (forcedata[lbl1], compliant[lbl1], puma)"),
    ],
)
def test_minimal_parentheses(written: str, printed: str) -> None:
    assert canon_term(written) == printed
    assert canon_term(printed) == printed


def test_printing_keeps_the_tree_shape() -> None:
    a, b, c = Ref(Ident("a")), Ref(Ident("b")), Ref(Ident("c"))
    shapes: list[Term] = [
        BinOp(Op.PAR, BinOp(Op.PAR, a, b), c),
        BinOp(Op.PAR, a, BinOp(Op.PAR, b, c)),
        BinOp(Op.COND, BinOp(Op.COND, a, b), c),
        BinOp(Op.COND, a, BinOp(Op.COND, b, c)),
    ]
    printed = [format_term(t) for t in shapes]
    assert len(set(printed)) == 4
    for t, text in zip(shapes, printed, strict=True):
        assert parse_term(text)[0] == t


@pytest.mark.parametrize(
    ("written", "printed"),
    [
        ("running(a) && running(b) || running(c)", "running(a) && running(b) || running(c)"),
        ("running(a) && (running(b) || running(c))", "running(a) && (running(b) || running(c))"),
        ("(running(a) -> running(b)) -> running(c)", "(running(a) -> running(b)) -> running(c)"),
        ("running(a) -> (running(b) -> running(c))", "running(a) -> running(b) -> running(c)"),
        ("!(running(a) && running(b))", "!(running(a) && running(b))"),
        ("!!running(x.y.z)", "!!running(x.y.z)"),
        ("(running(a) && running(b)) && running(c)", "running(a) && running(b) && running(c)"),
        ("running(a) || (running(b) || running(c))", "running(a) || (running(b) || running(c))"),
    ],
)
def test_state_formulas_print_with_minimal_parentheses(written: str, printed: str) -> None:
    spec, diags = parse(f"process P() {{ properties {{ never {written}; }} }}")
    assert diags == [] and spec is not None
    got = format_spec(spec)
    assert f"never {printed};" in got


def test_strings_are_re_escaped() -> None:
    assert format_string('say "hi"\n\tback\\slash') == r'"say \"hi\"\n\tback\\slash"'
    spec, _ = parse(r'process P() { host("a\"b\\c\nd\te") }')
    assert spec is not None
    out = format_spec(spec)
    assert r'host("a\"b\\c\nd\te")' in out
    again, _ = parse(out)
    assert again == spec


def test_format_formula_alone() -> None:
    spec, _ = parse("process P() { properties { never running(a) || !running(b); } }")
    assert spec is not None
    sect = spec.items[0].sections[0]  # type: ignore[union-attr]
    assert format_formula(sect.properties[0].prop.formula) == "running(a) || !running(b)"  # type: ignore[union-attr]


def test_string_literal_values_of_any_text_survive() -> None:
    for value in ["", "plain", 'q"q', "b\\s", "n\nn", "t\tt", "ünï ✓", "\r", "/* not a comment */"]:
        text = format_spec(Spec((_import(value),)))
        spec, diags = parse(text)
        assert diags == [] and spec == Spec((_import(value),)), (value, text)


def _import(path: str) -> object:
    from semantics.syntax import Import

    return Import(StringLit(path))


def test_formatting_the_paper_listing_is_idempotent() -> None:
    from pathlib import Path

    corpus = Path(__file__).resolve().parents[1] / "corpus" / "parse" / "should_pass"
    text = (corpus / "paper_door_system_as_printed.dca").read_text(encoding="utf-8")
    once = canon(text)
    assert canon(once) == once
    assert "instantiated-processes" not in once and "internal_event_actions {" in once


def test_a_long_term_is_broken_one_operand_a_line() -> None:
    text = (
        "process P() { internal_event_actions { motionctrl, ((visualserv[lbl1] # distdetect) ; "
        "((opengrip, approach[lbl1]) # hit) ; closegrip ; presshandle[lbl1] ; dooropen[lbl1]) } }"
    )
    assert canon(text) == (
        "process P() {\n"
        "    internal_event_actions {\n"
        "        motionctrl,\n"
        "        (\n"
        "            (visualserv[lbl1] # distdetect) ;\n"
        "            ((opengrip, approach[lbl1]) # hit) ;\n"
        "            closegrip ;\n"
        "            presshandle[lbl1] ;\n"
        "            dooropen[lbl1]\n"
        "        )\n"
        "    }\n"
        "}\n"
    )


@pytest.mark.parametrize("op", [",", ";", "#", ":", ":;"])
def test_broken_chains_keep_their_tree(op: str) -> None:
    names = [f"instance_with_a_long_name_{i}" for i in range(12)]
    chain = f" {op} ".join(names)
    for written in (chain, f"({chain}) {op} tail", f"head {op} ({chain})"):
        spec, _ = parse(f"process P() {{ internal_event_actions {{ {written} }} }}")
        assert spec is not None
        out = format_spec(spec)
        assert max(len(line) for line in out.splitlines()) <= 100
        again, diags = parse(out)
        assert diags == [] and again == spec
        assert again is not None and format_spec(again) == out


def test_a_broken_conditional_keeps_the_parentheses_of_its_last_operand() -> None:
    # Regression (found by hypothesis): when `a : (b, (c, d))` was broken at the `:`, the
    # last operand lost its parentheses, so the output parsed as `(a : b), (c, d)` and a
    # second formatting laid that other tree out differently.
    def ref(name: str, *labels: str) -> Ref:
        return Ref(Ident(name), tuple(Ident(x) for x in labels))

    term = BinOp(
        Op.COND,
        ref("controller", "A00000000", "import"),
        BinOp(
            Op.PAR,
            ref("A0000000", "A", "A00000", "controller"),
            BinOp(Op.PAR, ref("import", "A", "A"), ref("import", "A", "A", "A")),
        ),
    )
    spec = Spec((ProcessDecl(Ident("import"), (), (EventActionsSection(term),)),))
    out = format_spec(spec)
    assert out == (
        "process import() {\n"
        "    internal_event_actions {\n"
        "        controller[A00000000, import] :\n"
        "        (A0000000[A, A00000, controller], (import[A, A], import[A, A, A]))\n"
        "    }\n"
        "}\n"
    )
    again, diags = parse(out)
    assert diags == [] and again == spec
    assert format_spec(again) == out


@pytest.mark.parametrize("outer", [":", ":;"])
@pytest.mark.parametrize("inner", [",", ";", "#"])
@pytest.mark.parametrize("count", [3, 12])
def test_a_looser_chain_ending_a_broken_conditional_keeps_its_tree(
    outer: str, inner: str, count: int
) -> None:
    # `count` 3: the last operand fits on its line, in parentheses; 12: it is broken too.
    names = [f"instance_with_a_long_name_{i}" for i in range(count)]
    written = f"head_with_a_long_name_a {outer} head_with_a_long_name_b {outer} ({f' {inner} '.join(names)})"
    spec, _ = parse(f"process P() {{ internal_event_actions {{ {written} }} }}")
    assert spec is not None
    out = format_spec(spec)
    assert max(len(line) for line in out.splitlines()) <= 100
    again, diags = parse(out)
    assert diags == [] and again == spec, out
    assert again is not None and format_spec(again) == out
