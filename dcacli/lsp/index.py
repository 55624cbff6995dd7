"""The names of a set of parsed specs: where each one is declared and where it is used.

What the language server's definition, references, rename and hover read. It is built
from syntax trees alone (:mod:`semantics.syntax`), so it works on a spec that does not
elaborate; a file that does not parse is simply not in it.

A :class:`Symbol` is one of the :class:`SymbolKind` s, named within a scope:

* a **type** (``controller`` or ``process``) is named by the file that declares it; a use
  (``x instof T(...)``) resolves to the declaration of ``T`` that the using file sees (its
  own, then those of what it imports, then any declaration at all), and to an undeclared
  type (scope ``""``) when there is none (W0001: the default behaviour);
* an **instance** is local to the process that declares it (scope ``file::Process``): its
  uses are the event-action terms, ``external_io`` aliases, connection endpoints and
  owners, and the paths of properties (``hit.force`` goes through ``hit``'s type);
* a **connection set** is named by its owner (scope ``file::Process::owner``): declared by
  every ``internal_connections(owner, label)`` section, used by ``owner[label]``;
* a **parameter** is local to its declaration (``host(h)`` and ``instof T(h)`` use it);
* an **import** names the file it resolves to (each ``import "…";`` uses it).

Terms are walked with an explicit stack (a chain ``a, a, a, …`` may be 100,000 long).
"""

from __future__ import annotations

import enum
import os
from collections import defaultdict
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import assert_never

from semantics.elab_imports import resolve_import_path
from semantics.span import Span
from semantics.syntax import (
    Always,
    BinOp,
    BoolBin,
    ConnectionsSection,
    ControllerDecl,
    EventActionsSection,
    ExternalIoSection,
    Formula,
    HostSection,
    Ident,
    Import,
    InstanceDecl,
    InstancesSection,
    Never,
    Not,
    PathRef,
    Precedence,
    ProcessDecl,
    PropertiesSection,
    Property,
    Response,
    Running,
    RunsForever,
    Spec,
    StateFormula,
    Term,
)

__all__ = ["Index", "Occurrence", "Symbol", "SymbolKind", "TypeDecl", "build_index", "norm_path"]

TypeDecl = ControllerDecl | ProcessDecl


class SymbolKind(enum.Enum):
    """What a name names."""

    TYPE = "type"
    """A ``controller`` or ``process`` type."""
    INSTANCE = "instance"
    """An instance declared in a process's ``instantiated_processes``."""
    CONNECTION_SET = "connection set"
    """A label of ``internal_connections(owner, label)``."""
    PARAMETER = "parameter"
    """A parameter of a ``controller`` or ``process`` declaration."""
    IMPORT = "import"
    """A file named by ``import "…";``."""


@dataclass(frozen=True)
class Symbol:
    """One named thing: ``name`` within ``scope`` (see the module docstring)."""

    kind: SymbolKind
    scope: str
    name: str


@dataclass(frozen=True)
class Occurrence:
    """A place where ``symbol`` is written: its declaration (``definition``) or a use."""

    symbol: Symbol
    span: Span
    definition: bool


def norm_path(path: str) -> str:
    """The identity of a file: its real path when it exists, else its normalised path."""
    try:
        if os.path.exists(path):
            return os.path.realpath(path)
    except (OSError, ValueError):
        pass
    return os.path.normpath(path)


def _contains(span: Span, line: int, column: int) -> bool:
    """Is the 1-based ``(line, column)`` inside ``span`` (its end included, for a cursor there)?"""
    if (line, column) < (span.line, span.column):
        return False
    return (line, column) <= (span.end_line, span.end_column)


@dataclass(frozen=True)
class Index:
    """Every occurrence of every symbol in ``specs`` (file -> tree), with the declarations."""

    specs: Mapping[str, Spec]
    occurrences: tuple[Occurrence, ...]
    types: Mapping[Symbol, TypeDecl] = field(default_factory=dict)
    instances: Mapping[Symbol, InstanceDecl] = field(default_factory=dict)
    sets: Mapping[Symbol, tuple[ConnectionsSection, ...]] = field(default_factory=dict)
    owners: Mapping[Symbol, str] = field(default_factory=dict)  # instance/set/parameter -> its declaration

    def at(self, file: str, line: int, column: int) -> Occurrence | None:
        """The occurrence under the 1-based ``(line, column)`` of ``file``, the narrowest one."""
        key = norm_path(file)
        best: Occurrence | None = None
        for occ in self.occurrences:
            if norm_path(occ.span.file) == key and _contains(occ.span, line, column):
                width = occ.span.end_column - occ.span.column
                if best is None or width < best.span.end_column - best.span.column:
                    best = occ
        return best

    def of(self, symbol: Symbol) -> list[Occurrence]:
        """Every occurrence of ``symbol``, declarations first, then in file order."""
        found = [o for o in self.occurrences if o.symbol == symbol]
        return sorted(found, key=lambda o: (not o.definition, o.span))

    def definitions(self, symbol: Symbol) -> list[Occurrence]:
        return [o for o in self.of(symbol) if o.definition]


class _Builder:
    """Walks the trees of every file once, recording what each name means."""

    def __init__(self, specs: Mapping[str, Spec]) -> None:
        self.specs = specs
        self.by_norm = {norm_path(f): f for f in specs}
        self.out: list[Occurrence] = []
        self.types: dict[Symbol, TypeDecl] = {}
        self.instances: dict[Symbol, InstanceDecl] = {}
        self.sets: dict[Symbol, list[ConnectionsSection]] = defaultdict(list)
        self.owners: dict[Symbol, str] = {}
        # file -> name -> declaration, and every declaration by name (the last resort)
        self.declared: dict[str, dict[str, TypeDecl]] = defaultdict(dict)
        self.anywhere: dict[str, str] = {}
        for file, spec in specs.items():
            for item in spec.items:
                if isinstance(item, (ControllerDecl, ProcessDecl)):
                    self.declared[file].setdefault(item.name.name, item)
                    self.anywhere.setdefault(item.name.name, file)

    # ------------------------------------------------------------ resolution
    def imports_of(self, file: str) -> list[str]:
        """The files of ``specs`` that ``file`` imports directly."""
        out = []
        for item in self.specs[file].items:
            if isinstance(item, Import):
                target = self.by_norm.get(norm_path(resolve_import_path(file, item.path.value)))
                if target is not None:
                    out.append(target)
        return out

    def visible(self, file: str) -> Iterator[str]:
        """``file``, then what it imports, breadth first (each once)."""
        seen = {file}
        queue = [file]
        while queue:
            f = queue.pop(0)
            yield f
            for g in self.imports_of(f):
                if g not in seen:
                    seen.add(g)
                    queue.append(g)

    def type_symbol(self, file: str, name: str) -> Symbol:
        for f in self.visible(file):
            if name in self.declared[f]:
                return Symbol(SymbolKind.TYPE, f, name)
        if name in self.anywhere:
            return Symbol(SymbolKind.TYPE, self.anywhere[name], name)
        return Symbol(SymbolKind.TYPE, "", name)

    # ------------------------------------------------------------ recording
    def add(self, symbol: Symbol, span: Span, definition: bool = False) -> None:
        if span != Span.unknown():
            self.out.append(Occurrence(symbol, span, definition))

    def build(self) -> Index:
        for file, spec in self.specs.items():
            for item in spec.items:
                if isinstance(item, Import):
                    target = norm_path(resolve_import_path(file, item.path.value))
                    self.add(Symbol(SymbolKind.IMPORT, "", target), item.path.span)
                elif isinstance(item, ControllerDecl):
                    sym = Symbol(SymbolKind.TYPE, file, item.name.name)
                    self.types.setdefault(sym, item)
                    self.add(sym, item.name.span, True)
                    self.params(file, item)
                elif isinstance(item, ProcessDecl):
                    sym = Symbol(SymbolKind.TYPE, file, item.name.name)
                    self.types.setdefault(sym, item)
                    self.add(sym, item.name.span, True)
                    self.params(file, item)
                    self.process(file, item)
                else:
                    assert_never(item)
        return Index(
            self.specs,
            tuple(self.out),
            self.types,
            self.instances,
            {k: tuple(v) for k, v in self.sets.items()},
            self.owners,
        )

    def params(self, file: str, decl: TypeDecl) -> None:
        for p in decl.params:
            sym = Symbol(SymbolKind.PARAMETER, f"{file}::{decl.name.name}", p.name)
            self.owners[sym] = decl.name.name
            self.add(sym, p.span, True)

    def param_use(self, file: str, proc: ProcessDecl, ident: Ident) -> None:
        self.add(Symbol(SymbolKind.PARAMETER, f"{file}::{proc.name.name}", ident.name), ident.span)

    def instance(self, scope: str, ident: Ident) -> None:
        self.add(Symbol(SymbolKind.INSTANCE, scope, ident.name), ident.span)

    def process(self, file: str, proc: ProcessDecl) -> None:
        scope = f"{file}::{proc.name.name}"
        for sec in proc.sections:
            if isinstance(sec, HostSection):
                if isinstance(sec.host, Ident):
                    self.param_use(file, proc, sec.host)
            elif isinstance(sec, InstancesSection):
                for d in sec.instances:
                    sym = Symbol(SymbolKind.INSTANCE, scope, d.name.name)
                    self.instances.setdefault(sym, d)
                    self.owners[sym] = proc.name.name
                    self.add(sym, d.name.span, True)
                    self.add(self.type_symbol(file, d.type_name.name), d.type_name.span)
                    for a in d.args:
                        if isinstance(a, Ident):
                            self.param_use(file, proc, a)
            elif isinstance(sec, ExternalIoSection):
                for alias in sec.aliases:
                    self.instance(scope, alias.instance)
            elif isinstance(sec, ConnectionsSection):
                self.instance(scope, sec.owner)
                sym = Symbol(SymbolKind.CONNECTION_SET, f"{scope}::{sec.owner.name}", sec.label.name)
                self.sets[sym].append(sec)
                self.owners[sym] = proc.name.name
                self.add(sym, sec.label.span, True)
                for c in sec.connections:
                    self.instance(scope, c.src)
                    self.instance(scope, c.dst)
            elif isinstance(sec, EventActionsSection):
                if sec.term is not None:
                    self.term(scope, sec.term)
            elif isinstance(sec, PropertiesSection):
                for named in sec.properties:
                    self.property(file, proc, named.prop)

    def term(self, scope: str, term: Term) -> None:
        stack: list[Term] = [term]
        while stack:
            t = stack.pop()
            if isinstance(t, BinOp):
                stack.append(t.right)
                stack.append(t.left)
            else:
                self.instance(scope, t.name)
                owner = f"{scope}::{t.name.name}"
                for label in t.labels:
                    self.add(Symbol(SymbolKind.CONNECTION_SET, owner, label.name), label.span)

    def property(self, file: str, proc: ProcessDecl, prop: Property) -> None:
        paths: list[PathRef] = []
        formulas: list[StateFormula] = []
        if isinstance(prop, (Never, Always)):
            formulas.append(prop.formula)
        elif isinstance(prop, Response):
            paths += [prop.trigger.path, prop.response.path]
        elif isinstance(prop, Precedence):
            paths += [prop.event.path, prop.after.path]
        elif isinstance(prop, (RunsForever, Formula)):
            pass  # `runs forever` names nothing; a formula keeps its names inside a string
        else:
            assert_never(prop)
        while formulas:
            f = formulas.pop()
            if isinstance(f, Running):
                paths.append(f.path)
            elif isinstance(f, Not):
                formulas.append(f.operand)
            elif isinstance(f, BoolBin):
                formulas += [f.left, f.right]
            else:
                assert_never(f)
        for path in paths:
            self.path(file, proc, path)

    def path(self, file: str, proc: ProcessDecl, path: PathRef) -> None:
        """``a.b.c``: ``a`` in ``proc``, ``b`` in ``a``'s type, … as far as the types are processes."""
        where: tuple[str, ProcessDecl] | None = (file, proc)
        for part in path.parts:
            if where is None:
                return
            f, p = where
            sym = Symbol(SymbolKind.INSTANCE, f"{f}::{p.name.name}", part.name)
            self.add(sym, part.span)
            where = None
            decl = next(
                (d for s in p.sections if isinstance(s, InstancesSection) for d in s.instances
                 if d.name.name == part.name),
                None,
            )
            if decl is not None:
                tsym = self.type_symbol(f, decl.type_name.name)
                target = self.declared[tsym.scope].get(tsym.name) if tsym.scope else None
                if isinstance(target, ProcessDecl):
                    where = (tsym.scope, target)


def build_index(specs: Mapping[str, Spec]) -> Index:
    """The index of ``specs`` (file path -> parsed tree; imports among them are followed)."""
    return _Builder(specs).build()
