"""The shared state of one elaboration, and the working data its passes exchange.

:class:`Elaboration` holds what the passes of :mod:`semantics.elaborate` read and extend:
the declarations gathered so far, the diagnostics, memoised port resolutions, the model's
positions. Each pass is a function of it in one of ``semantics/elab_*.py``; the order of
the passes is :func:`semantics.elaborate.elaborate`'s. Nothing here outlives one call.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from semantics.diagnostics import Diagnostic, error, warning
from semantics.formula.syntax import Formula as LogicFormula
from semantics.model import (
    ControllerType,
    Position,
    TermNode,
)
from semantics.span import Span
from semantics.syntax import (
    Arg,
    ConnectionsSection,
    ControllerDecl,
    Ident,
    InstanceDecl,
    NamedProperty,
    NumberLit,
    ProcessDecl,
    Spec,
    StringLit,
    Term,
)

__all__ = [
    "BROKEN",
    "AliasInfo",
    "Broken",
    "Conn",
    "Elaboration",
    "PortInfo",
    "ProcInfo",
    "Undeclared",
    "arg_value",
    "keyword_span",
    "location",
]


@dataclass
class ProcInfo:
    """A process declaration with its sections gathered (first declaration of each name wins)."""

    decl: ProcessDecl
    params: list[str] = field(default_factory=list)
    host: Arg | None = None
    instances: dict[str, InstanceDecl] = field(default_factory=dict)
    aliases: dict[str, AliasInfo] = field(default_factory=dict)
    conn_sections: list[ConnectionsSection] = field(default_factory=list)
    term: Term | None = None
    has_term_section: bool = False
    props: list[NamedProperty] = field(default_factory=list)
    runs_forever: bool = False
    # filled by later passes
    sets: dict[tuple[str, str], list[Conn]] = field(default_factory=dict)
    set_spans: dict[tuple[str, str], Span] = field(default_factory=dict)
    model_term: TermNode | None = None
    wiring_errors: bool = False  # a connection could not be resolved: W0005 would guess

    @property
    def name(self) -> str:
        return self.decl.name.name


@dataclass(frozen=True)
class AliasInfo:
    decl: object  # the syntax Alias (kept for its spans)
    name: Ident
    instance: Ident
    port: Ident


@dataclass(frozen=True)
class PortInfo:
    """A port of a type resolved down to a controller: ``rel`` is the path below the instance."""

    rel: tuple[str, ...]
    ctrl_type: str
    port: str
    direction: str | None  # "in", "out", or None (undeclared controller)


@dataclass(frozen=True)
class Conn:
    src_rel: tuple[str, ...]
    src_port: str
    dst_rel: tuple[str, ...]
    dst_port: str
    span: Span


@dataclass
class Undeclared:
    name: str
    span: Span
    arity: int
    inputs: dict[str, None] = field(default_factory=dict)  # ordered sets
    outputs: dict[str, None] = field(default_factory=dict)


class Broken:
    """A port whose resolution failed for a reason already reported."""


BROKEN = Broken()


def arg_value(arg: Arg) -> str:
    if isinstance(arg, StringLit):
        return arg.value
    if isinstance(arg, NumberLit):
        return arg.text
    return arg.name


def keyword_span(section: Span, keyword: str) -> Span:
    """The span of the keyword a section starts with (both spellings have its length)."""
    return Span(section.file, section.line, section.column, section.line, section.column + len(keyword))


def location(span: Span) -> str:
    return f"{span.file}:{span.line}:{span.column}"


class Elaboration:
    """The state of one elaboration (see the module docstring)."""

    def __init__(self, specs: list[Spec], sources: dict[str, str], root_file: str) -> None:
        self.specs = specs
        self.sources = sources
        self.root_file = root_file
        self.diags: list[Diagnostic] = []
        self.procs: dict[str, ProcInfo] = {}
        self.ctrl_decls: dict[str, ControllerDecl] = {}
        self.ctrls: dict[str, ControllerType] = {}
        self.undeclared: dict[str, Undeclared] = {}
        self.decl_spans: dict[str, Span] = {}
        self.port_memo: dict[tuple[str, str], PortInfo | Broken | None] = {}
        self.cyclic: set[str] = set()
        self.positions: list[Position] = []
        # (process, instance) pairs that a hint suggested: a misspelt use is still a use,
        # so W0003 ("never used") is not reported for them on top of the error.
        self.suggested: set[tuple[str, str]] = set()
        self.suggested_types: set[str] = set()  # likewise for W0004 after an E0202 hint
        self.formulas: dict[int, LogicFormula] = {}  # id(NamedProperty) -> its parsed formula

    def err(self, code: str, message: str, span: Span, hint: str | None = None) -> None:
        self.diags.append(error(code, message, span, hint))

    def warn(self, code: str, message: str, span: Span, hint: str | None = None) -> None:
        self.diags.append(warning(code, message, span, hint))

    def type_kind(self, name: str) -> str | None:
        """``"process"``, ``"controller"``, ``"undeclared"`` or ``None`` (unknown / misspelt)."""
        if name in self.procs:
            return "process"
        if name in self.ctrls:
            return "controller"
        if name in self.undeclared:
            return "undeclared"
        return None

