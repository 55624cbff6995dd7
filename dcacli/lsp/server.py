"""The DCA language server (pygls): diagnostics as you type, the checks' findings on save,
hover, definition, references, rename, document symbols, formatting and quick fixes.

State: one :class:`~dcacli.lsp.analysis.Analysis` per open document, redone on every change
(the front end takes milliseconds on a real spec). Definition, references and rename read one
:class:`~dcacli.lsp.index.Index` of every open document and what each imports, so renaming a
type declared in an imported file also renames its uses in the open files that import it.

Diagnostics are published per file, as the union of what each open document contributes to
it: its own front-end diagnostics (redone on every change) and the findings of its last save
(the verifier's checks, run in a worker thread; a newer save supersedes a run still going, and
the findings stay until the next save, as a compiler's do). A finding located in an imported
file is shown in that file; a diagnostic both documents report is shown once.

Positions: spans are 1-based lines and columns of code points; the client's positions are
converted with the position encoding negotiated at initialisation (UTF-16 by default).
"""

from __future__ import annotations

import asyncio
import re
from collections.abc import Callable, Iterable
from functools import partial

from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcInvalidParams
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path, to_fs_path
from pygls.workspace.position_codec import ServerTextPosition, ServerTextRange

from dcacli.guard import BUG_REPORT
from dcacli.lsp.analysis import Analysis, analyse, suggestion
from dcacli.lsp.findings import Finding, findings
from dcacli.lsp.formatting import formatted
from dcacli.lsp.hover import OutlineItem, OutlineKind, hover_markdown, outline
from dcacli.lsp.index import Index, Occurrence, SymbolKind, build_index, norm_path
from dcacli.options import version
from dcaverify.verdict import Status
from dcaverify.verify import run_checks
from semantics.diagnostics import Diagnostic, Severity
from semantics.parse import read_source
from semantics.span import Span

__all__ = ["DcaLanguageServer", "build_server"]

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

_SEVERITY = {
    Severity.ERROR: lsp.DiagnosticSeverity.Error,
    Severity.WARNING: lsp.DiagnosticSeverity.Warning,
    Severity.NOTE: lsp.DiagnosticSeverity.Information,
}
assert set(_SEVERITY) == set(Severity)

_SYMBOL_KIND = {
    OutlineKind.IMPORT: lsp.SymbolKind.File,
    OutlineKind.CONTROLLER: lsp.SymbolKind.Class,
    OutlineKind.PROCESS: lsp.SymbolKind.Module,
    OutlineKind.INSTANCE: lsp.SymbolKind.Object,
    OutlineKind.CONNECTION_SET: lsp.SymbolKind.Interface,
    OutlineKind.PROPERTY: lsp.SymbolKind.Property,
    OutlineKind.HOST: lsp.SymbolKind.Constant,
}
assert set(_SYMBOL_KIND) == set(OutlineKind)

#: owner document uri -> target file uri -> diagnostics
Contributions = dict[str, dict[str, list[lsp.Diagnostic]]]


class DcaLanguageServer(LanguageServer):
    """The server's state (see the module docstring); the features are registered by
    :func:`build_server`."""

    def __init__(self, max_states: int) -> None:
        super().__init__("dca-lsp", version())
        self.max_states = max_states
        self.analyses: dict[str, Analysis] = {}
        self.front: Contributions = {}
        self.checks: Contributions = {}
        self.saves: dict[str, int] = {}
        self._index: Index | None = None

    # ------------------------------------------------------------ files and positions
    def path_of(self, uri: str) -> str:
        return to_fs_path(uri) or uri

    def uri_of(self, path: str) -> str:
        key = norm_path(path)
        for uri, a in self.analyses.items():
            if norm_path(a.path) == key:
                return uri
        return from_fs_path(path) or path

    def open_texts(self) -> dict[str, str]:
        return {a.path: a.text for a in self.analyses.values()}

    def text_of(self, path: str) -> str | None:
        """A file's text: an open document's, one the front end read, else from disk."""
        key = norm_path(path)
        for a in self.analyses.values():
            if norm_path(a.path) == key:
                return a.text
            if path in a.result.sources:
                return a.result.sources[path]
        text, _ = read_source(path)
        return text

    def range_of(self, span: Span) -> lsp.Range:
        """A span as a range in the client's position encoding."""
        start = ServerTextPosition(max(span.line - 1, 0), max(span.column - 1, 0))
        end = ServerTextPosition(max(span.end_line - 1, 0), max(span.end_column - 1, 0))
        lines = (self.text_of(span.file) or "").splitlines(True)
        return self.workspace.position_codec.range_to_client_units(lines, ServerTextRange(start, end))

    def location(self, span: Span) -> lsp.Location:
        return lsp.Location(self.uri_of(span.file), self.range_of(span))

    def occurrence_at(self, uri: str, position: lsp.Position) -> Occurrence | None:
        doc = self.workspace.get_text_document(uri)
        pos = doc.position_from_client_units(position)
        return self.index().at(self.path_of(uri), pos.line + 1, pos.character + 1)

    def index(self) -> Index:
        if self._index is None:
            specs = {f: s for a in self.analyses.values() for f, s in a.specs.items()}
            self._index = build_index(specs)
        return self._index

    # ------------------------------------------------------------ diagnostics
    def diagnostic(self, d: Diagnostic, text: str | None) -> lsp.Diagnostic:
        message = d.message if not d.hint else f"{d.message}\nhint: {d.hint}"
        new = suggestion(d, text)
        return lsp.Diagnostic(
            range=self.range_of(d.span),
            message=message,
            severity=_SEVERITY[d.severity],
            code=d.code,
            source="dca",
            data={"replacement": new} if new is not None else None,
        )

    def finding(self, f: Finding, fallback: str) -> tuple[str, lsp.Diagnostic]:
        span = f.span or Span(fallback, 1, 1, 1, 1)
        related = [lsp.DiagnosticRelatedInformation(self.location(s), "also here") for s in f.also]
        for step in f.steps:
            if step.span is not None:
                related.append(lsp.DiagnosticRelatedInformation(self.location(step.span), step.text))
        r = f.result
        severity = lsp.DiagnosticSeverity.Error if r.status is Status.FAIL else lsp.DiagnosticSeverity.Warning
        if r.intended:
            severity = lsp.DiagnosticSeverity.Information
        diag = lsp.Diagnostic(
            range=self.range_of(span),
            message=f.message,
            severity=severity,
            code=r.check.value,
            source="dca-check",
            related_information=related or None,
        )
        return self.uri_of(span.file), diag

    def publish(self, targets: Iterable[str]) -> None:
        for target in sorted(set(targets)):
            seen: set[tuple[object, ...]] = set()
            out: list[lsp.Diagnostic] = []
            for store in (self.front, self.checks):
                for contributed in store.values():
                    for d in contributed.get(target, []):
                        start, end = d.range.start, d.range.end
                        key = (start.line, start.character, end.line, end.character, d.code, d.message)
                        if key not in seen:
                            seen.add(key)
                            out.append(d)
            self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=target, diagnostics=out))

    def contribute(self, store: Contributions, owner: str, new: dict[str, list[lsp.Diagnostic]]) -> None:
        """Replace what ``owner`` contributes to ``store`` and republish every file it touches."""
        old = store.get(owner, {})
        store[owner] = new
        self.publish([*old, *new, owner])

    def refresh(self, uri: str) -> None:
        """Analyse the document again and publish its front-end diagnostics."""
        doc = self.workspace.get_text_document(uri)
        path = self.path_of(uri)
        others = {p: t for p, t in self.open_texts().items() if norm_path(p) != norm_path(path)}
        a = analyse(path, doc.source, others)
        self.analyses[uri] = a
        self._index = None
        grouped: dict[str, list[lsp.Diagnostic]] = {uri: []}
        for d in a.result.diagnostics:
            file = d.span.file if d.span.file not in ("", "<unknown>") else path
            grouped.setdefault(self.uri_of(file), []).append(self.diagnostic(d, self.text_of(file)))
        self.contribute(self.front, uri, grouped)

    def close(self, uri: str) -> None:
        self.analyses.pop(uri, None)
        self.saves.pop(uri, None)
        self._index = None
        touched = [*self.front.pop(uri, {}), *self.checks.pop(uri, {}), uri]
        self.publish(touched)

    async def check(self, uri: str) -> None:
        """Run the verifier's checks on the saved document and publish its findings."""
        a = self.analyses.get(uri)
        number = self.saves[uri] = self.saves.get(uri, 0) + 1
        if a is None or a.result.model is None:
            self.contribute(self.checks, uri, {})
            return
        model = a.result.model
        loop = asyncio.get_running_loop()
        try:
            report = await loop.run_in_executor(None, partial(run_checks, model, max_states=self.max_states))
        except Exception as e:  # the server must survive a bug in a check: say so, keep serving
            text = f"dca-check: {type(e).__name__}: {e}; {BUG_REPORT}"
            self.window_show_message(lsp.ShowMessageParams(lsp.MessageType.Error, text))
            return
        if self.saves.get(uri) != number or uri not in self.analyses:
            return  # a later save (or a close) superseded this run
        grouped: dict[str, list[lsp.Diagnostic]] = {}
        for f in findings(model, report):
            target, diag = self.finding(f, a.path)
            grouped.setdefault(target, []).append(diag)
        self.contribute(self.checks, uri, grouped)


def _whole_document(text: str) -> lsp.Range:
    lines = text.splitlines(True)
    if not lines or lines[-1].endswith(("\n", "\r")):
        end = lsp.Position(len(lines), 0)
    else:
        end = lsp.Position(len(lines) - 1, len(lines[-1].encode("utf-16-le")) // 2)
    return lsp.Range(lsp.Position(0, 0), end)


def _symbol(ls: DcaLanguageServer, item: OutlineItem) -> lsp.DocumentSymbol:
    return lsp.DocumentSymbol(
        name=item.name,
        detail=item.detail,
        kind=_SYMBOL_KIND[item.kind],
        range=ls.range_of(item.span),
        selection_range=ls.range_of(item.name_span),
        children=[_symbol(ls, c) for c in item.children] or None,
    )


def _overlaps(a: lsp.Range, b: lsp.Range) -> bool:
    return (a.start.line, a.start.character) <= (b.end.line, b.end.character) and (
        b.start.line,
        b.start.character,
    ) <= (a.end.line, a.end.character)


def build_server(max_states: int = 1_000_000) -> DcaLanguageServer:
    """A server with every feature registered (``max_states``: per root, for the checks on save)."""
    server = DcaLanguageServer(max_states)
    feature: Callable[..., Callable[[Callable[..., object]], object]] = server.feature

    @feature(lsp.INITIALIZE)
    def initialize(ls: DcaLanguageServer, params: lsp.InitializeParams) -> None:
        options = params.initialization_options
        limit = options.get("maxStates") if isinstance(options, dict) else None
        if isinstance(limit, int) and limit > 0:
            ls.max_states = limit

    @feature(lsp.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls: DcaLanguageServer, params: lsp.DidOpenTextDocumentParams) -> None:
        ls.refresh(params.text_document.uri)

    @feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(ls: DcaLanguageServer, params: lsp.DidChangeTextDocumentParams) -> None:
        ls.refresh(params.text_document.uri)

    @feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls: DcaLanguageServer, params: lsp.DidCloseTextDocumentParams) -> None:
        ls.close(params.text_document.uri)

    @feature(lsp.TEXT_DOCUMENT_DID_SAVE, lsp.SaveOptions(include_text=False))
    async def did_save(ls: DcaLanguageServer, params: lsp.DidSaveTextDocumentParams) -> None:
        await ls.check(params.text_document.uri)

    @feature(lsp.TEXT_DOCUMENT_HOVER)
    def hover(ls: DcaLanguageServer, params: lsp.HoverParams) -> lsp.Hover | None:
        occ = ls.occurrence_at(params.text_document.uri, params.position)
        if occ is None:
            return None
        a = ls.analyses.get(params.text_document.uri)
        model = a.result.model if a is not None else None
        text = hover_markdown(ls.index(), occ, model, ls.text_of)
        return lsp.Hover(lsp.MarkupContent(lsp.MarkupKind.Markdown, text), ls.range_of(occ.span))

    @feature(lsp.TEXT_DOCUMENT_DEFINITION)
    def definition(ls: DcaLanguageServer, params: lsp.DefinitionParams) -> list[lsp.Location] | None:
        occ = ls.occurrence_at(params.text_document.uri, params.position)
        if occ is None:
            return None
        if occ.symbol.kind is SymbolKind.IMPORT:
            if ls.text_of(occ.symbol.name) is None:
                return None
            start = lsp.Position(0, 0)
            return [lsp.Location(ls.uri_of(occ.symbol.name), lsp.Range(start, start))]
        found = [ls.location(o.span) for o in ls.index().definitions(occ.symbol)]
        return found or None

    @feature(lsp.TEXT_DOCUMENT_REFERENCES)
    def references(ls: DcaLanguageServer, params: lsp.ReferenceParams) -> list[lsp.Location] | None:
        occ = ls.occurrence_at(params.text_document.uri, params.position)
        if occ is None:
            return None
        keep = params.context.include_declaration
        return [ls.location(o.span) for o in ls.index().of(occ.symbol) if keep or not o.definition]

    @feature(lsp.TEXT_DOCUMENT_PREPARE_RENAME)
    def prepare_rename(ls: DcaLanguageServer, params: lsp.PrepareRenameParams) -> lsp.Range | None:
        occ = ls.occurrence_at(params.text_document.uri, params.position)
        if occ is None or occ.symbol.kind is SymbolKind.IMPORT:
            return None
        return ls.range_of(occ.span)

    @feature(lsp.TEXT_DOCUMENT_RENAME, lsp.RenameOptions(prepare_provider=True))
    def rename(ls: DcaLanguageServer, params: lsp.RenameParams) -> lsp.WorkspaceEdit | None:
        occ = ls.occurrence_at(params.text_document.uri, params.position)
        if occ is None:
            return None
        if occ.symbol.kind is SymbolKind.IMPORT:
            raise JsonRpcInvalidParams("an import is renamed by moving its file, not here")
        if not _NAME.fullmatch(params.new_name):
            raise JsonRpcInvalidParams(
                f"`{params.new_name}` is not a DCA name (a letter or `_`, then letters, digits or `_`)"
            )
        changes: dict[str, list[lsp.TextEdit]] = {}
        for o in ls.index().of(occ.symbol):
            edit = lsp.TextEdit(ls.range_of(o.span), params.new_name)
            changes.setdefault(ls.uri_of(o.span.file), []).append(edit)
        return lsp.WorkspaceEdit(changes=changes)

    @feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def document_symbol(ls: DcaLanguageServer, params: lsp.DocumentSymbolParams) -> list[lsp.DocumentSymbol]:
        a = ls.analyses.get(params.text_document.uri)
        if a is None or a.spec is None:
            return []
        return [_symbol(ls, item) for item in outline(a.spec)]

    @feature(lsp.TEXT_DOCUMENT_FORMATTING)
    def formatting(ls: DcaLanguageServer, params: lsp.DocumentFormattingParams) -> list[lsp.TextEdit] | None:
        uri = params.text_document.uri
        text = ls.workspace.get_text_document(uri).source
        new = formatted(text, ls.path_of(uri))
        if new is None:
            return None
        if new == text:
            return []
        return [lsp.TextEdit(_whole_document(text), new)]

    @feature(
        lsp.TEXT_DOCUMENT_CODE_ACTION,
        lsp.CodeActionOptions(code_action_kinds=[lsp.CodeActionKind.QuickFix]),
    )
    def code_action(ls: DcaLanguageServer, params: lsp.CodeActionParams) -> list[lsp.CodeAction] | None:
        uri = params.text_document.uri
        a = ls.analyses.get(uri)
        if a is None:
            return None
        actions: list[lsp.CodeAction] = []
        for d in a.result.diagnostics:
            if norm_path(d.span.file) != norm_path(a.path):
                continue
            new = suggestion(d, a.text)
            diag = ls.diagnostic(d, a.text)
            if new is None or not _overlaps(diag.range, params.range):
                continue
            edit = lsp.WorkspaceEdit(changes={uri: [lsp.TextEdit(diag.range, new)]})
            actions.append(
                lsp.CodeAction(
                    title=f"Change to `{new}`",
                    kind=lsp.CodeActionKind.QuickFix,
                    diagnostics=[diag],
                    edit=edit,
                    is_preferred=True,
                )
            )
        return actions

    return server


def serve(max_states: int) -> None:
    """Serve on stdin/stdout until the client says ``exit``."""
    build_server(max_states).start_io()
