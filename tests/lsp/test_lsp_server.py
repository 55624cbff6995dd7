"""``dca lsp`` end to end: a language-server client (pytest-lsp) drives the real server process.

One server serves the whole module (starting it costs about a second); each test opens
documents of its own in a temporary folder, so the tests do not see each other's state.
"""

from __future__ import annotations

import asyncio
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest
import pytest_lsp
from lsprotocol import types as lsp
from pygls.uris import from_fs_path
from pytest_lsp import ClientServerConfig, LanguageClient

from semantics.formatting import format_source

pytestmark = [pytest.mark.asyncio(loop_scope="module"), pytest.mark.timeout(60)]

DECLS = """\
controller Sensor(host) {
    outputs Out;
    terminates;
}
"""

MAIN = """\
import "decls.dca";

controller Actor(host) {
    inputs In;
    terminates;
}

process main() {
    host("h1")
    instantiated_processes {
        sense instof Sensor("h1");
        act   instof Actor("h1");
    }
    internal_connections(sense, wire) {
        sense, Out -> act, In;
    }
    internal_event_actions {
        sense[wire] ; act
    }
}
"""

CONFLICT = """\
controller Pick(host) {
    uses arm;
    terminates;
}

process main() {
    host("h1")
    instantiated_processes {
        a instof Pick("h1");
        b instof Pick("h1");
    }
    internal_event_actions {
        a, b
    }
}
"""


@pytest_lsp.fixture(
    scope="module",
    config=ClientServerConfig(server_command=[sys.executable, "-m", "dcacli", "lsp"]),
)
async def client(lsp_client: LanguageClient):  # type: ignore[no-untyped-def]
    await lsp_client.initialize_session(
        lsp.InitializeParams(capabilities=pytest_lsp.client_capabilities("visual-studio-code"))
    )
    yield
    await lsp_client.shutdown_session()


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("lsp")


_COUNT = iter(range(1_000_000))


def write(folder: Path, text: str, name: str | None = None) -> tuple[Path, str]:
    """A fresh file in its own subfolder (with ``decls.dca`` beside it); its path and uri."""
    sub = folder / f"case{next(_COUNT)}"
    sub.mkdir()
    (sub / "decls.dca").write_text(DECLS, encoding="utf-8")
    path = sub / (name or "main.dca")
    path.write_text(text, encoding="utf-8")
    return path, from_fs_path(str(path)) or ""


def open_doc(client: LanguageClient, uri: str, text: str) -> None:
    client.text_document_did_open(
        lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(uri=uri, language_id="dca", version=1, text=text))
    )


async def diagnostics(
    client: LanguageClient, uri: str, ready: Callable[[Sequence[lsp.Diagnostic]], bool], timeout: float = 30
) -> Sequence[lsp.Diagnostic]:
    """The diagnostics of ``uri`` once they satisfy ``ready``."""

    async def wait() -> Sequence[lsp.Diagnostic]:
        while uri not in client.diagnostics or not ready(client.diagnostics[uri]):
            await client.wait_for_notification(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        return client.diagnostics[uri]

    return await asyncio.wait_for(wait(), timeout)


async def opened(client: LanguageClient, folder: Path, text: str = MAIN) -> tuple[Path, str]:
    """A clean document, open, with its (empty) diagnostics published."""
    path, uri = write(folder, text)
    open_doc(client, uri, text)
    await diagnostics(client, uri, lambda ds: not ds)
    return path, uri


def pos(text: str, needle: str, nth: int = 0, offset: int = 0) -> lsp.Position:
    """The position of the ``nth`` occurrence of ``needle`` in ``text`` (plus ``offset`` characters)."""
    at = -1
    for _ in range(nth + 1):
        at = text.index(needle, at + 1)
    at += offset
    line = text.count("\n", 0, at)
    return lsp.Position(line, at - (text.rfind("\n", 0, at) + 1))


def doc(uri: str) -> lsp.TextDocumentIdentifier:
    return lsp.TextDocumentIdentifier(uri=uri)


async def test_errors_as_you_type_then_fixed(client: LanguageClient, folder: Path) -> None:
    broken = MAIN.replace("sense[wire] ; act", "sens[wire] ; act")
    _, uri = write(folder, broken)
    open_doc(client, uri, broken)
    diags = await diagnostics(client, uri, lambda ds: any(d.code == "E0201" for d in ds))
    bad = next(d for d in diags if d.code == "E0201")
    assert bad.severity == lsp.DiagnosticSeverity.Error
    assert bad.range.start == pos(broken, "sens[wire]") and bad.range.end == pos(
        broken, "sens[wire]", offset=4
    )
    assert "unknown instance `sens`" in bad.message and "hint: did you mean `sense`" in bad.message
    # The quick fix the hint names.
    actions = await client.text_document_code_action_async(
        lsp.CodeActionParams(doc(uri), bad.range, lsp.CodeActionContext(diagnostics=[bad]))
    )
    assert actions is not None
    fix = next(a for a in actions if isinstance(a, lsp.CodeAction))
    assert fix.kind == lsp.CodeActionKind.QuickFix and fix.edit is not None and fix.edit.changes is not None
    assert [(e.range, e.new_text) for e in fix.edit.changes[uri]] == [(bad.range, "sense")]
    # Typing the fix clears the diagnostic.
    client.text_document_did_change(
        lsp.DidChangeTextDocumentParams(
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=2),
            [lsp.TextDocumentContentChangePartial(range=bad.range, text="sense")],
        )
    )
    assert len(await diagnostics(client, uri, lambda ds: not ds)) == 0


async def test_syntax_error_is_located(client: LanguageClient, folder: Path) -> None:
    broken = MAIN.replace("internal_event_actions", "internal_event_action")
    _, uri = write(folder, broken)
    open_doc(client, uri, broken)
    diags = await diagnostics(client, uri, lambda ds: bool(ds))
    assert diags[0].code == "E0101" and diags[0].range.start == pos(broken, "internal_event_action")
    actions = await client.text_document_code_action_async(
        lsp.CodeActionParams(doc(uri), diags[0].range, lsp.CodeActionContext(diagnostics=list(diags)))
    )
    assert actions and any(
        isinstance(a, lsp.CodeAction)
        and a.edit
        and a.edit.changes
        and a.edit.changes[uri][0].new_text == "internal_event_actions"
        for a in actions
    )


async def test_hover_instance_and_type(client: LanguageClient, folder: Path) -> None:
    path, uri = await opened(client, folder)
    h = await client.text_document_hover_async(lsp.HoverParams(doc(uri), pos(MAIN, "; act", offset=3)))
    assert h is not None and isinstance(h.contents, lsp.MarkupContent)
    text = h.contents.value
    assert "**instance** `act`" in text and "Actor" in text and "inputs In" in text and "host: `h1`" in text
    h = await client.text_document_hover_async(lsp.HoverParams(doc(uri), pos(MAIN, "Sensor(")))
    assert h is not None and isinstance(h.contents, lsp.MarkupContent)
    assert "**controller** `Sensor`" in h.contents.value and "outputs Out" in h.contents.value
    assert str(path.parent / "decls.dca") in h.contents.value


async def test_definition_across_files_and_of_imports(client: LanguageClient, folder: Path) -> None:
    path, uri = await opened(client, folder)
    decls_uri = from_fs_path(str(path.parent / "decls.dca"))
    found = await client.text_document_definition_async(
        lsp.DefinitionParams(doc(uri), pos(MAIN, "Sensor(", offset=2))
    )
    assert isinstance(found, list) and len(found) == 1
    assert found[0].uri == decls_uri and found[0].range.start == lsp.Position(0, 11)
    found = await client.text_document_definition_async(
        lsp.DefinitionParams(doc(uri), pos(MAIN, "decls.dca"))
    )
    assert isinstance(found, list) and found[0].uri == decls_uri
    found = await client.text_document_definition_async(
        lsp.DefinitionParams(doc(uri), pos(MAIN, "wire", nth=1))
    )
    assert isinstance(found, list) and found[0].range.start == pos(MAIN, "wire")


async def test_references(client: LanguageClient, folder: Path) -> None:
    _, uri = await opened(client, folder)
    where = pos(MAIN, "sense")
    refs = await client.text_document_references_async(
        lsp.ReferenceParams(
            text_document=doc(uri), position=where, context=lsp.ReferenceContext(include_declaration=True)
        )
    )
    assert refs is not None
    assert sorted(r.range.start.line for r in refs) == [10, 13, 14, 17]
    refs = await client.text_document_references_async(
        lsp.ReferenceParams(
            text_document=doc(uri), position=where, context=lsp.ReferenceContext(include_declaration=False)
        )
    )
    assert refs is not None and len(refs) == 3


async def test_rename(client: LanguageClient, folder: Path) -> None:
    _, uri = await opened(client, folder)
    at = pos(MAIN, "-> act", offset=3)  # in `sense, Out -> act, In`
    prepared = await client.text_document_prepare_rename_async(lsp.PrepareRenameParams(doc(uri), at))
    assert isinstance(prepared, lsp.Range) and prepared.start == at
    edit = await client.text_document_rename_async(lsp.RenameParams(doc(uri), at, "actor"))
    assert edit is not None and edit.changes is not None
    edits = edit.changes[uri]
    assert sorted(e.range.start.line for e in edits) == [11, 14, 17] and {e.new_text for e in edits} == {
        "actor"
    }
    with pytest.raises(Exception, match="not a DCA name"):
        await client.text_document_rename_async(lsp.RenameParams(doc(uri), at, "9lives"))


async def test_document_symbols(client: LanguageClient, folder: Path) -> None:
    _, uri = await opened(client, folder)
    symbols = await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(doc(uri)))
    assert symbols is not None
    tops = [s for s in symbols if isinstance(s, lsp.DocumentSymbol)]
    assert [s.name for s in tops] == ["decls.dca", "Actor", "main"]
    main = tops[2]
    assert main.kind == lsp.SymbolKind.Module and main.children is not None
    assert [c.name for c in main.children] == ["host", "sense", "act", "sense[wire]"]
    assert main.children[1].detail == 'Sensor("h1")'


async def test_formatting_keeps_comments(client: LanguageClient, folder: Path) -> None:
    messy = MAIN.replace("act   instof", "act instof").replace(
        "    internal_event_actions {", "    // the order of events\n    internal_event_actions   {"
    )
    path, uri = write(folder, messy)
    open_doc(client, uri, messy)
    await diagnostics(client, uri, lambda ds: not ds)
    edits = await client.text_document_formatting_async(
        lsp.DocumentFormattingParams(doc(uri), lsp.FormattingOptions(tab_size=4, insert_spaces=True))
    )
    expected, _ = format_source(messy, str(path))
    assert expected is not None and "// the order of events" in expected
    assert edits is not None and len(edits) == 1 and edits[0].new_text == expected
    assert edits[0].range.start == lsp.Position(0, 0) and edits[0].range.end == lsp.Position(
        messy.count("\n"), 0
    )


async def test_save_shows_findings_with_their_witness(client: LanguageClient, folder: Path) -> None:
    _, uri = write(folder, CONFLICT)
    open_doc(client, uri, CONFLICT)
    await diagnostics(client, uri, lambda ds: not ds)
    client.text_document_did_save(lsp.DidSaveTextDocumentParams(doc(uri)))
    diags = await diagnostics(client, uri, lambda ds: any(d.source == "dca-check" for d in ds))
    found = [d for d in diags if d.code == "resource-conflict"]
    assert len(found) == 1 and found[0].severity == lsp.DiagnosticSeverity.Error
    assert "`main.a` and `main.b` both use `arm`" in found[0].message
    related = found[0].related_information or []
    steps = [r for r in related if r.message.startswith("step ")]
    assert [s.message for s in steps] == [
        "step 1: start(main)",
        "step 2: start(main.a)",
        "step 3: start(main.b)",
    ]
    assert steps[1].location.uri == uri and steps[1].location.range.start == pos(CONFLICT, "a, b")
    assert steps[2].location.range.start == pos(CONFLICT, "a, b", offset=3)
