"""The public surface of the parser and the printer (other phases and the CLI build on it)."""

from __future__ import annotations

import inspect

import semantics.parse as parse_module
import semantics.printer as printer_module
from semantics.parse import parse, parse_file, parse_term, read_source


def test_parse_exports() -> None:
    assert set(parse_module.__all__) == {
        "MAX_NESTING", "MAX_SYNTAX_ERRORS", "parse", "parse_file", "parse_term", "read_source"}
    for name in parse_module.__all__:
        assert hasattr(parse_module, name)


def test_printer_exports() -> None:
    assert {"format_spec", "format_term", "format_formula", "term_lines"} <= set(printer_module.__all__)
    for name in printer_module.__all__:
        assert hasattr(printer_module, name)


def test_signatures() -> None:
    assert list(inspect.signature(parse).parameters) == ["text", "file"]
    assert list(inspect.signature(parse_term).parameters) == ["text", "file"]
    assert list(inspect.signature(read_source).parameters) == ["path"]
    assert list(inspect.signature(parse_file).parameters) == ["path"]
    assert inspect.signature(parse).parameters["file"].default == "<string>"


def test_the_grammar_file_ships_with_the_package() -> None:
    text = parse_module.grammar_text()
    assert "?term: seq" in text and "properties" in text


def test_parsing_restores_the_garbage_collector() -> None:
    import gc

    assert gc.isenabled()
    parse("process main() {}")
    parse("process main( {}")
    assert gc.isenabled()
    gc.disable()
    try:
        parse("process main() {}")
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_parsing_is_thread_safe() -> None:
    from concurrent.futures import ThreadPoolExecutor

    texts = [f"process P{i}() {{ instantiated_processes {{ a{i} instof A(); }} }}" for i in range(40)]
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda t: parse(t, t[8:12]), texts))
    for text, (spec, diags) in zip(texts, results, strict=True):
        assert diags == [] and spec is not None
        assert spec.items[0].span.file == text[8:12]  # type: ignore[union-attr]
