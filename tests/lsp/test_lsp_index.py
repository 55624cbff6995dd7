"""The name index behind definition, references and rename: scopes, properties, parameters."""

from __future__ import annotations

from pathlib import Path

from dcacli.lsp.analysis import analyse
from dcacli.lsp.index import Index, Occurrence, SymbolKind, build_index

SPEC = """\
controller Sense(h) { outputs Out; terminates; }
process Inner(h) {
    host(h)
    instantiated_processes { s instof Sense(h); }
    internal_event_actions { s }
}
process main() {
    host("h1")
    instantiated_processes { inner instof Inner("h1"); s instof Sense("h1"); }
    internal_event_actions { inner ; s }
    properties { p: never running(inner.s) && running(s); }
}
"""


def _index(tmp_path: Path) -> tuple[str, Index]:
    path = str(tmp_path / "spec.dca")
    a = analyse(path, SPEC)
    assert a.result.ok and a.spec is not None
    return path, build_index(a.specs)


def _occ(index: Index, path: str, needle: str, offset: int = 0) -> Occurrence | None:
    """The occurrence ``offset`` characters into the first ``needle`` of :data:`SPEC`."""
    at = SPEC.index(needle) + offset
    line = SPEC.count("\n", 0, at) + 1
    return index.at(path, line, at - (SPEC.rfind("\n", 0, at) + 1) + 1)


def test_a_property_path_goes_through_the_instance_type(tmp_path: Path) -> None:
    path, index = _index(tmp_path)
    occ = _occ(index, path, "inner.s", 6)  # the `s` of `inner.s`
    assert occ is not None and occ.symbol.kind is SymbolKind.INSTANCE and occ.symbol.scope.endswith("::Inner")
    lines = sorted(o.span.line for o in index.of(occ.symbol))
    assert lines == [4, 5, 11]  # Inner's `s`: declared, in Inner's term, in main's property
    mains = _occ(index, path, "running(s)", 8)
    assert mains is not None and mains.symbol.scope.endswith("::main")
    assert sorted(o.span.line for o in index.of(mains.symbol)) == [9, 10, 11]


def test_parameters_are_local_to_their_declaration(tmp_path: Path) -> None:
    path, index = _index(tmp_path)
    occ = _occ(index, path, "host(h)", 5)
    assert occ is not None and occ.symbol.kind is SymbolKind.PARAMETER
    assert sorted((o.span.line, o.definition) for o in index.of(occ.symbol)) == [
        (2, True),
        (3, False),
        (4, False),
    ]


def test_an_unknown_type_has_uses_but_no_definition(tmp_path: Path) -> None:
    path = str(tmp_path / "x.dca")
    text = (
        'process main() { host("h") instantiated_processes { a instof Nowhere("h"); } '
        "internal_event_actions { a } }\n"
    )
    a = analyse(path, text)
    index = build_index(a.specs)
    occ = index.at(path, 1, text.index("Nowhere") + 2)
    assert occ is not None and occ.symbol.kind is SymbolKind.TYPE and occ.symbol.scope == ""
    assert index.definitions(occ.symbol) == [] and len(index.of(occ.symbol)) == 1


def test_a_document_that_does_not_parse_has_no_tree(tmp_path: Path) -> None:
    a = analyse(str(tmp_path / "bad.dca"), "process main( {\n")
    assert a.spec is None and not a.result.ok
    assert build_index(a.specs).occurrences == ()
