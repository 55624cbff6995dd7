"""What the language server shows on hover, and the outline of a document (its symbols).

:func:`hover_markdown` describes the symbol of an occurrence in Markdown: an instance's type,
behaviour and host; a type's declaration as written; a connection set's connections; a
parameter's owner; an import's file. Hosts come from the elaborated model (an instance
declared in a process instantiated twice may run on two hosts); while the spec has errors
there is no model, and the hover says so.

:func:`outline` is the document's symbols as a tree of :class:`OutlineItem` s: each import,
controller and process; under a process its instances, connection sets and named properties.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import assert_never

from dcacli.lsp.index import Index, Occurrence, SymbolKind, TypeDecl
from semantics.model import Model
from semantics.oneline import format_arg, format_term, show_property
from semantics.span import Span
from semantics.syntax import (
    ConnectionsSection,
    ControllerDecl,
    EventActionsSection,
    HostSection,
    Import,
    InstancesSection,
    MayFailClause,
    PortsClause,
    ProcessDecl,
    PropertiesSection,
    Spec,
    TerminationClause,
)

__all__ = ["OutlineItem", "OutlineKind", "hover_markdown", "outline"]

#: ``text_of(file)``: the text of a file (open in the editor or on disk), or ``None``.
TextOf = Callable[[str], "str | None"]

#: A declaration longer than this many lines is shown cut, with its place.
MAX_DECL_LINES = 30


def _code(text: str) -> str:
    return f"```dca\n{text}\n```"


def _excerpt(span: Span, text_of: TextOf) -> str | None:
    text = text_of(span.file)
    if text is None:
        return None
    lines = text.splitlines()[span.line - 1 : span.end_line]
    if not lines:
        return None
    lines[-1] = lines[-1][: span.end_column - 1]  # the end first: its column is of the original line
    lines[0] = lines[0][span.column - 1 :]
    if len(lines) > MAX_DECL_LINES:
        lines = [*lines[:MAX_DECL_LINES], "    …"]
    return "\n".join(lines)


def behaviour(decl: TypeDecl) -> str:
    """One line on what a type does: a controller's clauses, a process's event actions."""
    if isinstance(decl, ControllerDecl):
        parts: list[str] = []
        termination = "terminates"
        for c in decl.clauses:
            if isinstance(c, PortsClause):
                parts.append(f"{c.keyword} {', '.join(n.name for n in c.names)}")
            elif isinstance(c, TerminationClause):
                termination = c.termination.value
            elif isinstance(c, MayFailClause):
                parts.append("may fail")
            else:
                assert_never(c)
        return "; ".join([*parts, termination])
    for sec in decl.sections:
        if isinstance(sec, EventActionsSection) and sec.term is not None:
            return "event actions: " + format_term(sec.term)
    return "event actions: none (it ends as soon as it starts)"


def _hosts(model: Model | None, occ_span: Span) -> str:
    if model is None:
        return "host: not known until the spec has no errors"
    rows = sorted({(i.path, i.host) for i in model.instances.values() if i.span == occ_span})
    if not rows:
        return "host: none (the process that declares it is not instantiated from a root)"
    if len({h for _, h in rows}) == 1:
        return f"host: `{rows[0][1]}`" + ("" if len(rows) == 1 else f" ({len(rows)} instances)")
    return "hosts: " + ", ".join(f"`{h}` (`{p}`)" for p, h in rows)


def hover_markdown(index: Index, occ: Occurrence, model: Model | None, text_of: TextOf) -> str:
    """The hover text of the symbol at ``occ``."""
    sym = occ.symbol
    if sym.kind is SymbolKind.TYPE:
        decl = index.types.get(sym)
        if decl is None:
            known = model.controller_types.get(sym.name) if model is not None else None
            ports = ""
            if known is not None:
                ins, outs = ", ".join(known.inputs) or "none", ", ".join(known.outputs) or "none"
                ports = f" (inputs: {ins}; outputs: {outs})"
            return (
                f"**undeclared controller type** `{sym.name}`: assumed to terminate and never fail, "
                f"with the ports its connections use{ports} (W0001)"
            )
        what = "controller" if isinstance(decl, ControllerDecl) else "process"
        body = _excerpt(decl.span, text_of) or f"{what} {sym.name}"
        return f"**{what}** `{sym.name}` — {behaviour(decl)}\n\n{_code(body)}\n\ndeclared at `{decl.span}`"
    if sym.kind is SymbolKind.INSTANCE:
        inst = index.instances.get(sym)
        if inst is None:
            return f"**unknown instance** `{sym.name}`"
        args = ", ".join(format_arg(a) for a in inst.args)
        head = f"**instance** `{inst.name.name}` instof `{inst.type_name.name}({args})`"
        tsym = next((o.symbol for o in index.occurrences if o.span == inst.type_name.span), None)
        decl = index.types.get(tsym) if tsym is not None else None
        kind = "undeclared controller (default behaviour)" if decl is None else behaviour(decl)
        return f"{head}\n\n{kind}\n\n{_hosts(model, inst.span)}"
    if sym.kind is SymbolKind.CONNECTION_SET:
        rows = [
            f"- `{c.src.name}.{c.src_port.name}` → `{c.dst.name}.{c.dst_port.name}`"
            for sec in index.sets.get(sym, ())
            for c in sec.connections
        ]
        owner = sym.scope.rsplit("::", 1)[-1]
        head = f"**connection set** `{sym.name}` of `{owner}`, active while `{owner}[{sym.name}]` runs"
        return head + ("\n\n" + "\n".join(rows) if rows else "\n\n(no connections)")
    if sym.kind is SymbolKind.PARAMETER:
        return f"**parameter** `{sym.name}` of `{index.owners.get(sym, sym.scope.rsplit('::', 1)[-1])}`"
    if sym.kind is SymbolKind.IMPORT:
        found = text_of(sym.name) is not None
        return f"**import** of `{sym.name}`" + ("" if found else " (not found)")
    assert_never(sym.kind)


# ------------------------------------------------------------ outline
class OutlineKind(enum.Enum):
    """What an outline item is (the server maps these to LSP symbol kinds)."""

    IMPORT = "import"
    CONTROLLER = "controller"
    PROCESS = "process"
    INSTANCE = "instance"
    CONNECTION_SET = "connection set"
    PROPERTY = "property"
    HOST = "host"


@dataclass(frozen=True)
class OutlineItem:
    """A symbol of the document: ``span`` is all of it, ``name_span`` its name."""

    name: str
    detail: str
    kind: OutlineKind
    span: Span
    name_span: Span
    children: tuple[OutlineItem, ...] = ()


def _process_children(p: ProcessDecl) -> list[OutlineItem]:
    out: list[OutlineItem] = []
    for sec in p.sections:
        if isinstance(sec, InstancesSection):
            for d in sec.instances:
                args = ", ".join(format_arg(a) for a in d.args)
                out.append(OutlineItem(d.name.name, f"{d.type_name.name}({args})", OutlineKind.INSTANCE,
                                       d.span, d.name.span))
        elif isinstance(sec, ConnectionsSection):
            n = len(sec.connections)
            out.append(OutlineItem(f"{sec.owner.name}[{sec.label.name}]", f"{n} connection{'s' * (n != 1)}",
                                   OutlineKind.CONNECTION_SET, sec.span, sec.label.span))
        elif isinstance(sec, PropertiesSection):
            for k, named in enumerate(sec.properties):
                name = named.name.name if named.name is not None else f"property {k + 1}"
                where = named.name.span if named.name is not None else named.span
                text = show_property(named.prop)
                out.append(OutlineItem(name, text, OutlineKind.PROPERTY, named.span, where))
        elif isinstance(sec, HostSection):
            out.append(OutlineItem("host", format_arg(sec.host), OutlineKind.HOST, sec.span, sec.span))
    return out


def outline(spec: Spec) -> list[OutlineItem]:
    """The symbols of a parsed document, in source order."""
    out: list[OutlineItem] = []
    for item in spec.items:
        if isinstance(item, Import):
            out.append(OutlineItem(item.path.value, "import", OutlineKind.IMPORT, item.span, item.path.span))
        elif isinstance(item, ControllerDecl):
            params = ", ".join(p.name for p in item.params)
            out.append(OutlineItem(item.name.name, f"controller({params}): {behaviour(item)}",
                                   OutlineKind.CONTROLLER, item.span, item.name.span))
        elif isinstance(item, ProcessDecl):
            params = ", ".join(p.name for p in item.params)
            out.append(OutlineItem(item.name.name, f"process({params})", OutlineKind.PROCESS, item.span,
                                   item.name.span, tuple(_process_children(item))))
        else:
            assert_never(item)
    return out
