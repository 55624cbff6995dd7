"""The abstract syntax of DCA specs (``docs/language.md`` §2), as frozen dataclasses.

Every node carries the :class:`~semantics.span.Span` it was parsed from. Spans are
excluded from equality and hashing, so ``parse(print(ast)) == ast`` compares structure
only. Lists are tuples so that every node is immutable and hashable.

The composition operators (:class:`Op`) and the facts about them live in
:mod:`semantics.operators`; ``Op`` is re-exported here, where the terms use it.

Spellings that the language accepts in two forms (``instantiated_processes`` and
``instantiated-processes``) are not recorded: the canonical printer writes underscores.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Union

from semantics.operators import Op
from semantics.span import Span

_NOWHERE = Span.unknown()


def _span() -> Span:
    """A span field: excluded from equality, hashing and repr (see the module docs)."""
    return field(default=_NOWHERE, compare=False, hash=False, repr=False)  # type: ignore[no-any-return]


class Termination(enum.Enum):
    """A controller's termination clause."""

    TERMINATES = "terminates"
    MAY_TERMINATE = "may terminate"
    RUNS_FOREVER = "runs forever"


@dataclass(frozen=True)
class Ident:
    """A name as written, with its place."""

    name: str
    span: Span = _span()


@dataclass(frozen=True)
class StringLit:
    """A string literal; ``value`` is the decoded text (escapes resolved)."""

    value: str
    span: Span = _span()


@dataclass(frozen=True)
class NumberLit:
    """An integer or decimal literal, kept as written (``"3"``, ``"0.25"``)."""

    text: str
    span: Span = _span()


Arg = Union[Ident, StringLit, NumberLit]  # noqa: UP007 (a runtime alias, usable with isinstance)


# ---------------------------------------------------------------- terms
@dataclass(frozen=True)
class Ref:
    """An instance in a term, with the connection sets it activates: ``name[l1, l2]``."""

    name: Ident
    labels: tuple[Ident, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class BinOp:
    """``left op right``. Parentheses are not kept: the tree shape records grouping."""

    op: Op
    left: Term
    right: Term
    span: Span = _span()


Term = Union[Ref, BinOp]  # noqa: UP007 (a runtime alias, usable with isinstance)


# ---------------------------------------------------------------- sections
@dataclass(frozen=True)
class HostSection:
    """``host(arg)``: where the group's supervisor runs."""

    host: Arg
    span: Span = _span()


@dataclass(frozen=True)
class InstanceDecl:
    """``name instof Type(args);``"""

    name: Ident
    type_name: Ident
    args: tuple[Arg, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class InstancesSection:
    """``instantiated_processes { ... }``"""

    instances: tuple[InstanceDecl, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class Alias:
    """``Name = instance, Port;`` in ``external_io``."""

    name: Ident
    instance: Ident
    port: Ident
    span: Span = _span()


@dataclass(frozen=True)
class ExternalIoSection:
    """``external_io { ... }``"""

    aliases: tuple[Alias, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class ConnDecl:
    """``src, OutPort -> dst, InPort;``"""

    src: Ident
    src_port: Ident
    dst: Ident
    dst_port: Ident
    span: Span = _span()


@dataclass(frozen=True)
class ConnectionsSection:
    """``internal_connections(owner, label) { ... }``: the connection set ``label`` of ``owner``."""

    owner: Ident
    label: Ident
    connections: tuple[ConnDecl, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class EventActionsSection:
    """``internal_event_actions { term? }``"""

    term: Term | None = None
    span: Span = _span()


# ------------------------------------------------- properties (extension)
class EventKind(enum.Enum):
    """The observable event kinds of ``docs/language.md`` §3 (``tau`` excluded)."""

    START = "start"
    STOP = "stop"
    DONE = "done"
    FAIL = "fail"


@dataclass(frozen=True)
class PathRef:
    """A dotted instance path relative to the enclosing group: ``hit.force``."""

    parts: tuple[Ident, ...]
    span: Span = _span()


@dataclass(frozen=True)
class EventPat:
    """``start(x)`` / ``stop(x)`` / ``done(x)`` / ``fail(x)`` in a property."""

    kind: EventKind
    path: PathRef
    span: Span = _span()


class BoolOp(enum.Enum):
    AND = "&&"
    OR = "||"
    IMPLIES = "->"


@dataclass(frozen=True)
class Running:
    """``running(x)``: instance x is running."""

    path: PathRef
    span: Span = _span()


@dataclass(frozen=True)
class Not:
    operand: StateFormula
    span: Span = _span()


@dataclass(frozen=True)
class BoolBin:
    op: BoolOp
    left: StateFormula
    right: StateFormula
    span: Span = _span()


StateFormula = Union[Running, Not, BoolBin]  # noqa: UP007 (a runtime alias, usable with isinstance)


@dataclass(frozen=True)
class RunsForever:
    """``runs forever;``: the author states that this group running for ever is intended."""

    span: Span = _span()


@dataclass(frozen=True)
class Never:
    """``never F;``: no reachable stable configuration satisfies F (absence)."""

    formula: StateFormula
    span: Span = _span()


@dataclass(frozen=True)
class Always:
    """``always F;``: every reachable stable configuration satisfies F (invariant)."""

    formula: StateFormula
    span: Span = _span()


@dataclass(frozen=True)
class Response:
    """``after E1 eventually E2;``: every E1 is followed by an E2 on every (weakly fair) run."""

    trigger: EventPat
    response: EventPat
    span: Span = _span()


@dataclass(frozen=True)
class Precedence:
    """``E2 only after E1;``: E2 never happens before the first E1."""

    event: EventPat
    after: EventPat
    span: Span = _span()


@dataclass(frozen=True)
class Formula:
    """``formula "...";``: a formula of the verifier's temporal logic, parsed by ``dcaverify``."""

    text: StringLit
    span: Span = _span()


Property = Union[RunsForever, Never, Always, Response, Precedence, Formula]  # noqa: UP007 (a runtime alias, usable with isinstance)


@dataclass(frozen=True)
class NamedProperty:
    """A property with an optional name: ``name: never running(a) && running(b);``"""

    name: Ident | None
    prop: Property
    span: Span = _span()


@dataclass(frozen=True)
class PropertiesSection:
    """``properties { ... }`` (an extension; see the project's docs)."""

    properties: tuple[NamedProperty, ...] = ()
    span: Span = _span()


Section = Union[  # noqa: UP007 (a runtime alias, usable with isinstance)
    HostSection,
    InstancesSection,
    ExternalIoSection,
    ConnectionsSection,
    EventActionsSection,
    PropertiesSection,
]


# ---------------------------------------------------------------- items
@dataclass(frozen=True)
class Import:
    """``import "path";`` (relative to the importing file)."""

    path: StringLit
    span: Span = _span()


@dataclass(frozen=True)
class ProcessDecl:
    """``process Name(params) { sections }``"""

    name: Ident
    params: tuple[Ident, ...] = ()
    sections: tuple[Section, ...] = ()
    span: Span = _span()


@dataclass(frozen=True)
class PortsClause:
    """``inputs a, b;`` / ``outputs a;`` / ``needs a;`` / ``uses r;`` (``keyword`` says which)."""

    keyword: str  # one of "inputs", "outputs", "needs", "uses"
    names: tuple[Ident, ...]
    span: Span = _span()


@dataclass(frozen=True)
class TerminationClause:
    """``terminates;`` / ``may terminate;`` / ``runs forever;``"""

    termination: Termination
    span: Span = _span()


@dataclass(frozen=True)
class MayFailClause:
    """``may fail;``"""

    span: Span = _span()


ControllerClause = Union[PortsClause, TerminationClause, MayFailClause]  # noqa: UP007 (a runtime alias, usable with isinstance)


@dataclass(frozen=True)
class ControllerDecl:
    """``controller Name(params) { clauses }``. Clauses are kept in order, duplicates included,
    so that elaboration can report a clause written twice."""

    name: Ident
    params: tuple[Ident, ...] = ()
    clauses: tuple[ControllerClause, ...] = ()
    span: Span = _span()


Item = Union[Import, ProcessDecl, ControllerDecl]  # noqa: UP007 (a runtime alias, usable with isinstance)


@dataclass(frozen=True)
class Spec:
    """A parsed file: its items in order. ``file`` is the path it was read from."""

    items: tuple[Item, ...] = ()
    file: str = field(default="<string>", compare=False, hash=False)
