"""``editors/dca.tmLanguage.json`` on every example: what the parser reads, the grammar colours.

The truth comes from the toolkit itself, not from the grammar: comments from
:func:`semantics.formatting.scan_comments`, strings, numbers and names from the parsed tree,
keywords from ``semantics/grammar.lark``. Each example is tokenised with
:mod:`tests.lsp.textmate` (Oniguruma, as editors run TextMate grammars) and every comment,
string, number, keyword and operator must carry its scope.
"""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from semantics.formatting import scan_comments
from semantics.parse import parse
from semantics.span import Span
from semantics.syntax import ConnDecl, EventActionsSection, Ident, NumberLit, PropertiesSection, StringLit
from tests.lsp.textmate import Grammar

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted(p for p in (ROOT / "examples").rglob("*.dca"))

#: Numbers, escapes, hyphenated keywords and every connective, which the examples lack.
SHOWCASE = """\
/* every kind of token */ controller Arm(host, gain) { needs In; inputs In; outputs Out; uses arm;
    may terminate; may fail; }
process main() {
    host("h\\"1\\n")
    instantiated-processes { a instof Arm("h", 0.25); b instof Arm("h", -3e2); }
    internal-connections(a, l) { a, Out -> b, In; }
    internal-event-actions { (a[l] : b) :; (a # b), a ; b }
    properties {
        safe: never running(a) && !running(b) || running(a) -> running(b);
        always running(a);
        after start(a) eventually done(a);
        fail(b) only after stop(a);
        runs forever;
        f: formula "[true*] <true* . done(main)> true";
    }
}
"""


@pytest.fixture(scope="module")
def grammar() -> Grammar:
    data = json.loads((ROOT / "editors" / "dca.tmLanguage.json").read_text(encoding="utf-8"))
    assert data["scopeName"] == "source.dca" and data["fileTypes"] == ["dca"]
    return Grammar(data)


def _keywords() -> set[str]:
    text = (ROOT / "semantics" / "grammar.lark").read_text(encoding="utf-8")
    return set(re.findall(r'"([a-z][a-z_-]*)"', text))


def _nodes(tree: Any) -> Iterator[Any]:
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, tuple):
            stack.extend(node)
        elif dataclasses.is_dataclass(node) and not isinstance(node, Span):
            yield node
            stack.extend(getattr(node, f.name) for f in dataclasses.fields(node))


def _chars(span: Span) -> Iterator[tuple[int, int]]:
    """The 0-based (line, column) of every character of a single-line span."""
    assert span.line == span.end_line
    for c in range(span.column, span.end_column):
        yield span.line - 1, c - 1


def _has(scopes: tuple[str, ...], prefix: str) -> bool:
    return any(s.startswith(prefix) for s in scopes)


def cases() -> list[tuple[str, str]]:
    return [(str(p.relative_to(ROOT)), p.read_text(encoding="utf-8")) for p in EXAMPLES] + [
        ("showcase", SHOWCASE)
    ]


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("name", "text"), cases(), ids=[n for n, _ in cases()])
def test_every_token_gets_its_scope(grammar: Grammar, name: str, text: str) -> None:
    spec, diags = parse(text, name)
    assert spec is not None, diags
    rows = grammar.tokenize(text)
    lines = text.split("\n")
    nodes = list(_nodes(spec))
    problems: list[str] = []

    def expect(line: int, col: int, prefix: str, what: str) -> None:
        if not _has(rows[line][col], prefix):
            problems.append(f"{name}:{line + 1}:{col + 1}: {what} {lines[line][col]!r} has {rows[line][col]}")

    # Comments, whole.
    in_comment: set[tuple[int, int]] = set()
    for c in scan_comments(text):
        for line in range(c.line, c.end_line + 1):
            first = c.column if line == c.line else 1
            last = c.end_column if line == c.end_line else len(lines[line - 1]) + 1
            for col in range(first, last):
                in_comment.add((line - 1, col - 1))
                expect(line - 1, col - 1, "comment.", "comment")
    # Strings, numbers.
    for node in nodes:
        if isinstance(node, StringLit):
            for lc in _chars(node.span):
                expect(*lc, "string.quoted.double.dca", "string")
        elif isinstance(node, NumberLit):
            for lc in _chars(node.span):
                expect(*lc, "constant.numeric.dca", "number")
    # Keywords: every word of the grammar's keywords that the parser did not read as a name.
    names = {(n.span.line - 1, n.span.column - 1) for n in nodes if isinstance(n, Ident)}
    strings = {lc for n in nodes if isinstance(n, StringLit) for lc in _chars(n.span)}
    keywords = _keywords()
    for k, line_text in enumerate(lines):
        for m in re.finditer(r"[A-Za-z_][A-Za-z0-9_]*(?:-[A-Za-z_][A-Za-z0-9_]*)*", line_text):
            word = m.group(0) if m.group(0) in keywords else m.group(0).split("-")[0]
            at = (k, m.start())
            if word in keywords and at not in names and at not in in_comment and at not in strings:
                for col in range(m.start(), m.start() + len(word)):
                    if not any(
                        _has(rows[k][col], p) for p in ("keyword.", "storage.type", "support.function")
                    ):
                        problems.append(f"{name}:{k + 1}:{col + 1}: keyword {word!r} has {rows[k][col]}")
    # Operators: the composition operators of event actions, the connectives of properties, `->`.
    for node in nodes:
        if isinstance(node, (EventActionsSection, PropertiesSection)):
            ops = r":;|[:#;,]" if isinstance(node, EventActionsSection) else r"&&|\|\||!|->"
            sp = node.span
            for k in range(sp.line - 1, sp.end_line):
                start = sp.column - 1 if k == sp.line - 1 else 0
                end = sp.end_column - 1 if k == sp.end_line - 1 else len(lines[k])
                labels = {c for b in re.finditer(r"\[[^\]]*\]", lines[k]) for c in range(*b.span())}
                for m in re.finditer(ops, lines[k][start:end]):
                    col = start + m.start()
                    if (k, col) in in_comment or (k, col) in strings or col in labels:
                        continue
                    if isinstance(node, PropertiesSection) and lines[k][col] in ":;":
                        continue
                    expect(k, col, "keyword.operator.", "operator")
        elif isinstance(node, ConnDecl):
            k = node.span.line - 1
            col = lines[k].index("->", node.src_port.span.end_column - 1)
            expect(k, col, "keyword.operator.arrow.dca", "arrow")
    assert not problems, "\n".join(problems[:20])


def test_every_keyword_of_the_language_is_a_keyword(grammar: Grammar) -> None:
    for word in sorted(_keywords()):
        scopes = grammar.tokenize(word)[0]
        assert all(
            any(_has(s, p) for p in ("keyword.", "storage.type", "support.function")) for s in scopes
        ), (word, scopes)


def test_labels_are_not_operators(grammar: Grammar) -> None:
    line = "    internal_event_actions { a[l1, l2] , b }"
    row = grammar.tokenize(line)[0]
    assert "variable.other.label.dca" in row[line.index("l2")]
    assert "punctuation.separator.dca" in row[line.index(", l2")]
    assert "keyword.operator.composition.dca" in row[line.index("] ,") + 2]


def test_names_and_plain_punctuation_are_not_operators(grammar: Grammar) -> None:
    rows = grammar.tokenize("process p() {\n    instantiated_processes { a instof T(x, y); }\n}\n")
    line = "    instantiated_processes { a instof T(x, y); }"
    assert "entity.name.type.dca" in rows[1][line.index("T")]
    assert not _has(rows[1][line.index(",")], "keyword.operator")
    assert not _has(rows[1][line.index(";")], "keyword.operator")
    assert rows[1][line.index("a ")] == ("source.dca",)


def test_vscode_manifest_points_at_the_grammar_and_configuration() -> None:
    manifest = json.loads((ROOT / "editors" / "package.json").read_text(encoding="utf-8"))
    (language,) = manifest["contributes"]["languages"]
    (tm,) = manifest["contributes"]["grammars"]
    assert language["id"] == tm["language"] == "dca" and language["extensions"] == [".dca"]
    assert tm["scopeName"] == "source.dca"
    assert (ROOT / "editors" / tm["path"]).is_file()
    config = json.loads((ROOT / "editors" / language["configuration"]).read_text(encoding="utf-8"))
    assert config["comments"] == {"lineComment": "//", "blockComment": ["/*", "*/"]}
