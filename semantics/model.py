"""The elaborated model: what a spec means once every name is resolved.

Produced by :func:`semantics.elaborate.elaborate` and trusted by every later phase:
an elaborated model has no unresolved name, no bad connection and no instantiation
cycle (elaboration rejects those with located diagnostics).

Conventions
-----------
* Instances are named by their dotted path from the root, root included
  (``main.dooropensyst.hit.force``). The root's path is its process type name.
* Terms are the group *type's* term; a leaf names a **local** child instance, so the
  child's path is ``f"{group_path}.{leaf.child}"``. Each term node has a ``pos``, an
  index into :attr:`Model.positions`, unique across the model, so that every LTS
  transition can be traced back to the source.
* Connections are resolved through ``external_io`` down to controller ports.
* A group whose ``internal_event_actions`` is empty has ``term is None``; it ends ✓
  as soon as it starts.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Union

from semantics.formula.syntax import Formula
from semantics.span import Span
from semantics.syntax import NamedProperty, Op, Termination

_NOWHERE = Span.unknown()


class Kind(enum.Enum):
    """What an instance is: a leaf controller or a process group with a supervisor."""

    CONTROLLER = "controller"
    GROUP = "group"


@dataclass(frozen=True)
class ControllerType:
    """A leaf type, declared with ``controller`` or inferred (``declared=False``, warning W0001)."""

    name: str
    params: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    termination: Termination = Termination.TERMINATES
    needs: tuple[str, ...] = ()
    may_fail: bool = False
    uses: tuple[str, ...] = ()
    declared: bool = True
    span: Span = field(default=_NOWHERE, compare=False)

    @property
    def can_terminate(self) -> bool:
        return self.termination is not Termination.RUNS_FOREVER


# ------------------------------------------------------------ elaborated terms
@dataclass(frozen=True)
class Leaf:
    """A child instance in a term, with the labels of the connection sets it activates."""

    pos: int
    child: str
    labels: tuple[str, ...] = ()


@dataclass(frozen=True)
class Bin:
    """``left op right``."""

    pos: int
    op: Op
    left: TermNode
    right: TermNode


TermNode = Union[Leaf, Bin]  # noqa: UP007 (a runtime alias, usable with isinstance)


@dataclass(frozen=True)
class Position:
    """A term node's place: the process type it belongs to, its span, and its text."""

    pos: int
    group_type: str
    span: Span
    text: str


@dataclass(frozen=True)
class Alias:
    """``external_io``: the group's port ``name`` is its child's ``instance.port``."""

    name: str
    instance: str
    port: str
    span: Span = field(default=_NOWHERE, compare=False)


@dataclass(frozen=True)
class GroupType:
    """A ``process`` declaration, elaborated."""

    name: str
    params: tuple[str, ...]
    instances: tuple[tuple[str, str], ...]  # (local name, type name) in declaration order
    aliases: tuple[Alias, ...]
    term: TermNode | None
    host: str | None  # as written: a parameter name or a literal; None = inherit
    span: Span = field(default=_NOWHERE, compare=False)


@dataclass(frozen=True)
class Instance:
    """A node of the instance tree."""

    path: str
    name: str
    type_name: str
    kind: Kind
    host: str  # resolved logical host (a literal, or a root parameter's name kept symbolic)
    args: tuple[str, ...]  # resolved argument values
    parent: str | None
    children: tuple[str, ...] = ()  # child paths in declaration order (groups only)
    span: Span = field(default=_NOWHERE, compare=False)  # the `instof` (root: the process)


@dataclass(frozen=True, order=True)
class PortRef:
    """A controller port: ``instance`` is the controller's path."""

    instance: str
    port: str

    def __str__(self) -> str:
        return f"{self.instance}.{self.port}"


@dataclass(frozen=True)
class Connection:
    """One connection, resolved to controller ports (output → input)."""

    src: PortRef
    dst: PortRef
    span: Span = field(default=_NOWHERE, compare=False)


@dataclass(frozen=True)
class ConnectionSet:
    """The set ``label`` owned by instance ``owner``, declared in group ``group``.

    Active while ``owner`` runs, if the leaf that started it named ``label``.
    Several ``internal_connections`` sections for the same owner and label are merged.
    """

    group: str
    owner: str
    label: str
    connections: tuple[Connection, ...]
    span: Span = field(default=_NOWHERE, compare=False)


@dataclass(frozen=True)
class PropertyDecl:
    """A property of a group instance, as written; its paths are relative to ``group``.

    Elaboration has checked that every path names an instance below ``group``. For a
    ``formula "…"`` property, ``formula`` is the parsed formula with its instance patterns
    made absolute (each matches some instance); ``None`` for the other properties.
    """

    group: str
    decl: NamedProperty
    formula: Formula | None = None

    def resolve(self, parts: tuple[str, ...]) -> str:
        return ".".join((self.group, *parts))


@dataclass(frozen=True)
class Model:
    """An elaborated spec."""

    roots: tuple[str, ...]
    instances: Mapping[str, Instance]
    controller_types: Mapping[str, ControllerType]
    group_types: Mapping[str, GroupType]
    connection_sets: tuple[ConnectionSet, ...]
    positions: tuple[Position, ...]
    properties: tuple[PropertyDecl, ...] = ()
    runs_forever: frozenset[str] = frozenset()  # group instances declared `runs forever`
    sources: Mapping[str, str] = field(default_factory=dict, compare=False)  # file -> text

    # ------------------------------------------------------------ queries
    def instance(self, path: str) -> Instance:
        return self.instances[path]

    def group_type_of(self, path: str) -> GroupType:
        return self.group_types[self.instances[path].type_name]

    def controller_type_of(self, path: str) -> ControllerType:
        return self.controller_types[self.instances[path].type_name]

    def term_of(self, group_path: str) -> TermNode | None:
        return self.group_type_of(group_path).term

    @cached_property
    def sets_by_owner(self) -> Mapping[tuple[str, str], ConnectionSet]:
        """``(owner path, label) -> ConnectionSet``."""
        return {(cs.owner, cs.label): cs for cs in self.connection_sets}

    def descendants(self, path: str) -> list[str]:
        """``path`` and every instance below it, in pre-order."""
        out = [path]
        for child in self.instances[path].children:
            out.extend(self.descendants(child))
        return out
