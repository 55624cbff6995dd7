"""Hostile input: the parser and the printer never raise, never hang and never recurse on
the depth of the input (empty and binary files, 10 MB files, 10,000 nested parentheses,
100,000-long operator chains, missing files, directories)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

import pytest

from semantics.parse import MAX_NESTING, parse, parse_file, parse_term, read_source
from semantics.printer import format_spec, format_term
from semantics.syntax import BinOp, Op, Ref, Spec

T = TypeVar("T")


@contextmanager
def shallow_stack(limit: int = 400) -> Iterator[None]:
    """Run with a small recursion limit: code that recursed on the input's depth would fail."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, _depth() + 150))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def _depth() -> int:
    frame, n = sys._getframe(), 0
    while frame is not None:
        frame, n = frame.f_back, n + 1  # type: ignore[assignment]
    return n


def shallow(fn: Callable[[], T]) -> T:
    with shallow_stack():
        return fn()


def spine(t: object, side: str) -> tuple[int, list[object]]:
    """Walk the left (or right) spine iteratively: (number of BinOps, the other children)."""
    n, others = 0, []
    while isinstance(t, BinOp):
        n += 1
        others.append(t.right if side == "left" else t.left)
        t = t.left if side == "left" else t.right
    others.append(t)
    return n, others


def in_spec(term: str, more: str = "") -> str:
    insts = "instantiated_processes { a instof A(); }"
    return f"process main() {{ {insts} internal_event_actions {{ {term} }}{more} }}"


# ---------------------------------------------------------------- sizes and depths
def test_empty_text() -> None:
    assert parse("") == (Spec(()), [])
    assert format_spec(Spec(())) == ""


def test_ten_thousand_nested_parentheses_parse() -> None:
    n = 10_000
    assert MAX_NESTING >= n
    t, diags = shallow(lambda: parse_term("(" * n + "a" + ")" * n))
    assert diags == [] and isinstance(t, Ref)
    spec, diags = shallow(lambda: parse(in_spec("(" * n + "a" + ")" * n)))
    assert diags == [] and spec is not None


def test_one_more_level_is_a_clear_error() -> None:
    n = MAX_NESTING + 1
    t, diags = shallow(lambda: parse_term("(" * n + "a" + ")" * n))
    assert t is None and [d.code for d in diags] == ["E0105"]
    assert diags[0].span.column == n  # the first `(` too many
    assert str(MAX_NESTING) in diags[0].message


def test_a_hundred_thousand_long_chain_is_left_deep_and_prints_back() -> None:
    n = 100_000
    text = ", ".join(["a"] * n)
    t, diags = shallow(lambda: parse_term(text))
    assert diags == [] and t is not None
    count, others = spine(t, "left")
    assert count == n - 1 and all(isinstance(x, Ref) for x in others)
    assert isinstance(t, BinOp) and t.op is Op.PAR
    assert shallow(lambda: format_term(t)) == text


@pytest.mark.parametrize(("op", "n"), [(":", 100_000), (":;", 30_000)])
def test_a_long_right_chain(op: str, n: int) -> None:
    text = f" {op} ".join(["a"] * n)
    t, diags = shallow(lambda: parse_term(text))
    assert diags == [] and t is not None
    count, _ = spine(t, "right")
    assert count == n - 1
    assert shallow(lambda: format_term(t)) == text


def test_deep_right_nesting_through_parentheses_prints_back() -> None:
    n = 5_000
    text = "a, (" * n + "a, a" + ")" * n
    t, diags = shallow(lambda: parse_term(text))
    assert diags == [] and t is not None
    count, _ = spine(t, "right")
    assert count == n + 1
    assert shallow(lambda: format_term(t)) == text  # every parenthesis is needed, so all are kept


def test_long_state_formula_chains() -> None:
    n = 20_000
    chain = " && ".join(["running(a)"] * n)
    spec, diags = shallow(lambda: parse(in_spec("a", f" properties {{ never {chain}; }}")))
    assert diags == [] and spec is not None
    printed = shallow(lambda: format_spec(spec))
    assert chain in printed


def test_a_ten_megabyte_file(tmp_path: Path) -> None:
    body = "\n".join(f"        c{i} instof C(h, \"{i}\");" for i in range(2_000))
    pad = "// " + "x" * 1_000 + "\n"
    host = "h" * 2_000_000
    text = (
        "/*" + "padding " * 500_000 + "*/\n"
        f"process main() {{\n    host(\"{host}\")\n    instantiated_processes {{\n{body}\n    }}\n}}\n"
        + pad * 4_000
    )
    assert len(text) > 10_000_000
    path = tmp_path / "big.dca"
    path.write_text(text, encoding="utf-8")
    spec, diags, _ = parse_file(str(path))
    assert diags == [] and spec is not None


def test_a_megabyte_of_declarations() -> None:
    body = "\n".join(f"    instantiated_processes {{ c{i} instof C(h); }}" for i in range(25_000))
    text = f"process main() {{\n{body}\n}}\n"
    assert len(text) > 1_000_000
    spec, diags = parse(text)
    assert diags == [] and spec is not None


@pytest.mark.slow
def test_ten_megabytes_of_declarations() -> None:
    body = "\n".join(f"        c{i} instof C(h1, \"host-{i}\");" for i in range(300_000))
    text = f"process main() {{\n    instantiated_processes {{\n{body}\n    }}\n}}\n"
    assert len(text) > 10_000_000
    spec, diags = parse(text)
    assert diags == [] and spec is not None


@pytest.mark.parametrize(
    "text",
    [
        "(" * 10_000_000,
        "process main() { internal_event_actions { " + "(" * 10_000_000,
        "process main() { " + "x" * 10_000_000,
        "process main() { host(\"" + "x" * 10_000_000,
        "/*" + "x" * 10_000_000,
        "\x00" * 10_000_000,
    ],
    ids=["parens", "parens-in-term", "long-word", "long-string", "long-comment", "nul"],
)
def test_ten_megabytes_of_garbage_fail_fast(text: str) -> None:
    spec, diags = parse(text)
    assert spec is None and len(diags) == 1 and diags[0].is_error
    assert len(diags[0].message) < 400


# ---------------------------------------------------------------- files
def test_missing_file(tmp_path: Path) -> None:
    spec, diags, text = parse_file(str(tmp_path / "nope.dca"))
    assert spec is None and text is None
    assert [d.code for d in diags] == ["E0001"] and "no such file" in diags[0].message


@pytest.mark.parametrize("name", ["a\x00b.dca", "\ud800.dca"])
def test_invalid_file_names(name: str) -> None:
    text, diags = read_source(name)
    assert text is None and [d.code for d in diags] == ["E0001"]


def test_directory(tmp_path: Path) -> None:
    text, diags = read_source(str(tmp_path))
    assert text is None and [d.code for d in diags] == ["E0001"] and "directory" in diags[0].message


def test_binary_file(tmp_path: Path) -> None:
    path = tmp_path / "a.dca"
    path.write_bytes(b"process main() {}\n\x00\x01\x02")
    text, diags = read_source(str(path))
    assert text is None and [d.code for d in diags] == ["E0002"]
    assert (diags[0].span.line, diags[0].span.column) == (2, 1)


def test_non_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "a.dca"
    path.write_bytes("process main() {\n  host(\"é\")".encode() + b"\xff\xfe }")
    text, diags = read_source(str(path))
    assert text is None and [d.code for d in diags] == ["E0002"]
    assert (diags[0].span.line, diags[0].span.column) == (2, 12)
    assert "0xff" in diags[0].message


def test_latin1_file(tmp_path: Path) -> None:
    path = tmp_path / "a.dca"
    path.write_bytes('process main() { host("caf\xe9") }'.encode("latin-1"))
    spec, diags, _ = parse_file(str(path))
    assert spec is None and diags[0].code == "E0002"


def test_byte_order_mark_is_ignored(tmp_path: Path) -> None:
    path = tmp_path / "a.dca"
    path.write_bytes(b"\xef\xbb\xbfprocess main() {}\n")
    spec, diags, text = parse_file(str(path))
    assert diags == [] and spec is not None and text == "process main() {}\n"


def test_parse_file_returns_the_text(tmp_path: Path) -> None:
    path = tmp_path / "a.dca"
    path.write_text("process main() { host( }", encoding="utf-8")
    spec, diags, text = parse_file(str(path))
    assert spec is None and text == "process main() { host( }"
    assert diags[0].span.file == str(path)


def test_lone_surrogates_and_odd_unicode_do_not_crash() -> None:
    for text in ["process \ud800 main", "process main() { host(\"\ud800\") }", "\u2028\u2029", "\ufeff"]:
        spec, diags = parse(text)
        assert spec is not None or diags


def test_formatting_a_spec_with_a_hundred_thousand_long_chain() -> None:
    spec, diags = shallow(lambda: parse(in_spec(", ".join(["a"] * 100_000))))
    assert diags == [] and spec is not None
    out = shallow(lambda: format_spec(spec))
    assert out.count("\n") > 100_000  # broken one operand a line


def test_formatting_deeply_nested_long_groups() -> None:
    n = 2_000
    text = "a, (" * n + "b, c" + ")" * n
    spec, diags = shallow(lambda: parse(in_spec(text)))
    assert diags == [] and spec is not None
    out = shallow(lambda: format_spec(spec))
    again, diags = shallow(lambda: parse(out))
    assert diags == [] and again is not None
    assert shallow(lambda: format_spec(again)) == out  # (`==` on trees this deep would recurse)
