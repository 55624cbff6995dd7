"""``dca fmt`` keeps comments: a hypothesis round trip over specs with comments put between
any two tokens (comments preserved in order, tree unchanged, formatting idempotent), and
the placement of leading, trailing and closing comments on hand-written cases."""

from __future__ import annotations

import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semantics.formatting import format_source, scan_comments
from semantics.parse import parse
from semantics.printer import format_spec
from semantics.syntax import Spec
from tests.frontend.test_printer_roundtrip import long_terms, specs

_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_GLUED = (":;", "->", "&&", "||")
_WORD = re.compile(r"[A-Za-z0-9_.+\-\"]")


def _gaps(text: str) -> list[int]:
    """Indexes of ``text`` where a comment may go: between two tokens, outside strings."""
    inside = set()
    for m in _STRING.finditer(text):
        inside.update(range(m.start() + 1, m.end()))
    out = []
    for i in range(len(text) + 1):
        if i in inside or text[i - 1 : i + 1] in _GLUED:
            continue
        before, after = text[i - 1 : i], text[i : i + 1]
        if before and after and _WORD.match(before) and _WORD.match(after):
            continue  # inside a name, number or keyword (or `-` of a hyphen keyword)
        out.append(i)
    return out


@st.composite
def commented(draw: st.DrawFn, spec_strategy: st.SearchStrategy[Spec]) -> tuple[Spec, str, list[str]]:
    spec = draw(spec_strategy)
    text = format_spec(spec)
    gaps = _gaps(text)
    chosen = sorted(draw(st.lists(st.sampled_from(gaps), max_size=8)), reverse=True) if gaps else []
    kinds = draw(st.lists(st.sampled_from(["line", "block", "own", "multi"]), min_size=len(chosen),
                          max_size=len(chosen)))
    texts: list[str] = []
    for n, (i, kind) in enumerate(zip(chosen, kinds, strict=True)):
        name = f"c{len(chosen) - n}"
        piece = {
            "line": f" // {name}\n",
            "block": f" /* {name} */ ",
            "own": f"\n// {name}\n",
            "multi": f"\n/* {name}\n   more */\n",
        }[kind]
        text = text[:i] + piece + text[i:]
        texts.append(piece.strip())
    return spec, text, list(reversed(texts))


SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _check(spec: Spec, text: str, comments: list[str]) -> None:
    again, diags = parse(text)
    assert diags == [] and again == spec, text
    out, diags = format_source(text)
    assert out is not None and diags == []
    reparsed, diags = parse(out)
    assert diags == [] and reparsed == spec, out  # the tree is unchanged
    assert [c.text for c in scan_comments(out)] == comments, out  # every comment, in order
    assert format_source(out)[0] == out, (text, out)  # idempotent


@SETTINGS
@given(commented(specs))
def test_comments_survive_formatting_in_order(case: tuple[Spec, str, list[str]]) -> None:
    _check(*case)


def _spec_of(term: object) -> Spec:
    from semantics.syntax import EventActionsSection, Ident, ProcessDecl

    return Spec((ProcessDecl(Ident("P"), (), (EventActionsSection(term),)),))  # type: ignore[arg-type]


@SETTINGS
@given(commented(long_terms.map(_spec_of)))
def test_comments_inside_broken_terms_survive(case: tuple[Spec, str, list[str]]) -> None:
    _check(*case)


def _fmt(text: str) -> str:
    out, diags = format_source(text)
    assert out is not None, diags
    assert format_source(out)[0] == out
    return out


def test_leading_trailing_and_closing_comments_stay_in_place() -> None:
    text = (
        "// title\n"
        "\n"
        "import \"a.dca\";  // the declarations\n"
        "\n\n"
        "/* a controller */\n"
        "controller C(h) {   inputs  In;   // the input\n"
        "    may fail;\n"
        "\n"
        "    // nothing else\n"
        "}\n"
        "process main() {\n"
        "    instantiated_processes { a instof C(h); /* first */ b instof C(h); }\n"
        "    internal_event_actions {\n"
        "        // both\n"
        "        a, b\n"
        "    }\n"
        "} // end\n"
        "// the end\n"
    )
    assert _fmt(text) == (
        "// title\n"
        "\n"
        "import \"a.dca\"; // the declarations\n"
        "\n"
        "/* a controller */\n"
        "controller C(h) {\n"
        "    inputs In; // the input\n"
        "    may fail;\n"
        "\n"
        "    // nothing else\n"
        "}\n"
        "\n"
        "process main() {\n"
        "    instantiated_processes {\n"
        "        a instof C(h); /* first */\n"
        "        b instof C(h);\n"
        "    }\n"
        "    internal_event_actions {\n"
        "        // both\n"
        "        a, b\n"
        "    }\n"
        "} // end\n"
        "// the end\n"
    )


def test_a_comment_between_operands_breaks_the_chain() -> None:
    text = "process P() { internal_event_actions { a, // first\n b, c } }\n"
    assert _fmt(text) == (
        "process P() {\n"
        "    internal_event_actions {\n"
        "        a, // first\n"
        "        b,\n"
        "        c\n"
        "    }\n"
        "}\n"
    )


def test_two_line_comments_on_one_line_of_output_do_not_merge() -> None:
    # `a` and its labels print on one line: the second `//` goes on the line below.
    text = "process P() { internal_event_actions { a[l, // one\n m // two\n ] } }\n"
    out = _fmt(text)
    assert [c.text for c in scan_comments(out)] == ["// one", "// two"]
    assert "a[l, m] // one\n        // two\n" in out


def test_an_all_comment_file_is_kept() -> None:
    assert _fmt("// only a comment\n\n/* and another */\n") == "// only a comment\n\n/* and another */\n"
    assert _fmt("") == ""


def test_comment_markers_inside_strings_are_not_comments() -> None:
    text = 'process P() { host("http://h/*x*/") }\n'
    assert scan_comments(text) == []
    assert _fmt(text) == 'process P() {\n    host("http://h/*x*/")\n}\n'


def test_mixed_operators_are_bracketed_by_fmt() -> None:
    # Issue 13: `a, b ; c # d` is `a, (b ; (c # d))`; fmt writes the grouping out.
    text = "process P() { internal_event_actions { a, b ; c # d } }\n"
    assert "        a, (b ; (c # d))\n" in _fmt(text)
    assert "        a, b, c\n" in _fmt("process P() { internal_event_actions { a, b, c } }\n")
