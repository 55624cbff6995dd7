"""What a controller needs from the repository, and the check that it is all there.

A controller class declares its parameters::

    class Door(Controller):
        PARAMETERS = (
            Parameter("door.force_limit", float, unit="N", default=60.0),
            Parameter("door.api_token", Secret),
        )

        def init(self) -> None:
            self.limit = self.config["door.force_limit"]

:func:`resolve` finds each declared key for an instance placed on ``host``: first
``<host>.<key>`` (a value for that robot only), then ``<key>``, then the default. A
key that nothing provides, or a stored value of another type, is a
:class:`ParameterProblem`; the runtime collects them for every instance and refuses to
start (phase one of the start-up) listing them all. A secret is decrypted only here, for
an instance that declares it, and handed over as a :class:`~dcagen.config.secrets.Secret`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from dcagen.config.secrets import Secret
from dcagen.config.store import Record
from dcagen.config.values import ConfigError, ValueType, check_key, check_value

__all__ = ["MISSING", "ConfigSource", "ControllerConfig", "Parameter", "ParameterProblem", "resolve"]


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


#: The default of a parameter without one: the repository must provide it.
MISSING: Any = _Missing()


@dataclass(frozen=True)
class Parameter:
    """One parameter a controller class reads: its key, type, unit, default and meaning."""

    key: str
    type: type = float
    unit: str = ""
    default: Any = field(default=MISSING)
    doc: str = ""

    def __post_init__(self) -> None:
        check_key(self.key)
        vtype = self.value_type
        if self.default is not MISSING:
            if vtype is ValueType.SECRET:
                raise ConfigError(f"Parameter {self.key}: a secret has no default (it would sit in the code)")
            object.__setattr__(self, "default", check_value(self.key, vtype, self.default))

    @property
    def value_type(self) -> ValueType:
        return ValueType.SECRET if self.type is Secret else ValueType.of_python(self.type)

    def describe(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        default = "" if self.default is MISSING else f" = {self.default!r}"
        return f"{self.key}: {self.value_type.value}{unit}{default}"


@dataclass(frozen=True)
class ParameterProblem:
    """A declared parameter the start-up cannot give its controller."""

    instance: str
    controller: str
    parameter: Parameter
    reason: str

    def __str__(self) -> str:
        return f"{self.instance} ({self.controller}) needs {self.parameter.describe()}: {self.reason}"


class ConfigSource(Protocol):
    """What the runtime reads parameters from (a :class:`~dcagen.config.store.ConfigStore`)."""

    def lookup(self, key: str) -> Record | None: ...

    def reveal(self, entry: Record) -> Any: ...


class ControllerConfig(Mapping[str, Any]):
    """``self.config`` of a controller: its declared parameters, resolved before the start."""

    def __init__(self, owner: str, values: Mapping[str, Any]) -> None:
        self._owner = owner
        self._values = dict(values)

    def __getitem__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            declared = ", ".join(sorted(self._values)) or "none"
            raise KeyError(
                f"{self._owner} reads {key!r}, which its class does not declare in PARAMETERS "
                f"(declared: {declared})"
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"ControllerConfig({self._values!r})"


def declared(cls: type) -> tuple[Parameter, ...]:
    """The ``PARAMETERS`` of a controller class (and its bases), each key once."""
    out: dict[str, Parameter] = {}
    for klass in reversed(cls.__mro__):
        for p in vars(klass).get("PARAMETERS", ()):
            if not isinstance(p, Parameter):
                raise ConfigError(f"{cls.__name__}.PARAMETERS holds {p!r}, not a Parameter")
            out[p.key] = p
    return tuple(out.values())


def resolve(
    params: Sequence[Parameter],
    source: ConfigSource | None,
    *,
    instance: str,
    controller: str,
    host: str = "",
) -> tuple[dict[str, Any], list[ParameterProblem]]:
    """The values of ``params`` for one instance, and the problems (see the module docs)."""
    values: dict[str, Any] = {}
    problems: list[ParameterProblem] = []
    for p in params:
        entry = None
        if source is not None:
            if host:
                entry = source.lookup(f"{host}.{p.key}")
            if entry is None:
                entry = source.lookup(p.key)
        if entry is None:
            if p.default is MISSING:
                problems.append(ParameterProblem(instance, controller, p, "nothing provides it (no default)"))
            else:
                values[p.key] = p.default
            continue
        want = p.value_type
        if entry.type is not want:
            problems.append(ParameterProblem(instance, controller, p, f"{entry.key} holds {entry.type.a}"))
            continue
        try:
            value = source.reveal(entry) if source is not None else entry.value()
            value = check_value(entry.key, want, value)
        except ConfigError as e:
            problems.append(ParameterProblem(instance, controller, p, str(e)))
            continue
        values[p.key] = Secret(value) if want is ValueType.SECRET else value
    return values, problems
