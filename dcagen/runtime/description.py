"""What a run is made of, as a frozen description: :class:`Deployment` and its declarations.

A :class:`Deployment` lists every instance with its host, every group type with its
term, every controller type with its ports, and every connection set with its
endpoints resolved to controller ports. Generated packages build one as a literal;
``dca run`` builds one from the elaborated model (:func:`dcagen.build.deployment_of`);
the embedded run of one is :class:`dcagen.runtime.deployment.Runtime`.
:func:`parameter_problems` checks a description's controller parameters against the
configuration repository without running anything.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

from dcagen.config.params import ConfigSource, ParameterProblem, declared, resolve
from dcagen.runtime.controller import Controller
from dcagen.runtime.term import Term

__all__ = [
    "ConfigurationError",
    "ConnectionSetDecl",
    "ControllerTypeDecl",
    "Deployment",
    "DeploymentError",
    "GroupTypeDecl",
    "InstanceDecl",
    "parameter_problems",
]


class DeploymentError(ValueError):
    """The deployment cannot be built: a missing controller class, a missing port, a bad name."""


class ConfigurationError(DeploymentError):
    """Some controller's declared parameters are missing from the configuration repository
    or stored with another type: every problem, found before anything started."""

    def __init__(self, problems: Sequence[ParameterProblem]) -> None:
        self.problems = tuple(problems)
        lines = "\n".join(f"  {p}" for p in self.problems)
        super().__init__(
            f"{len(self.problems)} controller parameter(s) cannot be provided, "
            f"nothing was started:\n{lines}\n"
            "set them with `dca config set KEY VALUE` (or give the Parameter a default)"
        )


def parameter_problems(
    deployment: Deployment,
    classes: Mapping[str, type[Controller]],
    config: ConfigSource | None,
    only: Collection[str] | None = None,
) -> list[ParameterProblem]:
    """Every declared parameter of ``deployment``'s controllers (of the instances ``only``
    names, when given) that ``config`` cannot provide (what ``dca config check`` reports,
    without running anything)."""
    problems: list[ParameterProblem] = []
    for inst in deployment.controllers():
        cls = classes.get(inst.type_name)
        if cls is not None and (only is None or inst.path in only):
            _, found = resolve(
                declared(cls), config, instance=inst.path, controller=inst.type_name, host=inst.host
            )
            problems.extend(found)
    return problems


# ---------------------------------------------------------------- description
@dataclass(frozen=True)
class ControllerTypeDecl:
    """A controller type of the spec: its parameters and ports."""

    name: str
    params: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()


@dataclass(frozen=True)
class GroupTypeDecl:
    """A process type: its children (local name, type name) and its term (``None``: empty)."""

    name: str
    params: tuple[str, ...]
    children: tuple[tuple[str, str], ...]
    term: Term | None


@dataclass(frozen=True)
class InstanceDecl:
    """One instance: its path, type, kind (``"controller"`` or ``"group"``), logical host, arguments."""

    path: str
    type_name: str
    kind: str
    host: str
    args: tuple[str, ...] = ()
    parent: str | None = None


@dataclass(frozen=True)
class ConnectionSetDecl:
    """Connection set ``label`` of instance ``owner`` (declared in group ``group``), resolved
    through ``external_io`` to ``(source output, destination input)`` controller ports."""

    group: str
    owner: str
    label: str
    routes: tuple[tuple[str, str], ...]

    @property
    def set_id(self) -> str:
        return f"{self.owner}[{self.label}]"


@dataclass(frozen=True)
class Deployment:
    """Everything a run needs to know about the spec, for one root."""

    root: str
    instances: tuple[InstanceDecl, ...]
    group_types: tuple[GroupTypeDecl, ...]
    controller_types: tuple[ControllerTypeDecl, ...]
    connection_sets: tuple[ConnectionSetDecl, ...] = ()
    spec: str = ""  #: the spec file it was generated from (informative)
    spec_sha256: str = ""

    @cached_property
    def by_path(self) -> Mapping[str, InstanceDecl]:
        return {i.path: i for i in self.instances}

    @cached_property
    def group_type(self) -> Mapping[str, GroupTypeDecl]:
        return {g.name: g for g in self.group_types}

    @cached_property
    def controller_type(self) -> Mapping[str, ControllerTypeDecl]:
        return {c.name: c for c in self.controller_types}

    def controllers(self) -> list[InstanceDecl]:
        return [i for i in self.instances if i.kind == "controller"]

    def groups(self) -> list[InstanceDecl]:
        return [i for i in self.instances if i.kind == "group"]
