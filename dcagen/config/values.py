"""Keys, value types and the errors of the configuration repository (``docs/config.md``).

A key is hierarchical: segments of letters, digits, ``_`` and ``-`` (starting with a letter
or ``_``) joined by dots, e.g. ``door.force_limit`` or ``robot1.camera.exposure``. A value
has one :class:`ValueType`; :func:`check_value` is the one place that decides whether a
Python value fits a type (``int`` is no ``bool``, a ``float`` accepts an ``int``), and
:func:`parse_text` the one place that reads a value from the command line. Values are
stored as JSON text (:func:`encode` / :func:`decode`); a secret's stored text is its
ciphertext (:mod:`dcagen.config.secrets`), never the plain value.
"""

from __future__ import annotations

import enum
import json
import math
import re
from typing import Any, assert_never

__all__ = [
    "KEY_RE",
    "ConfigError",
    "ValueType",
    "check_key",
    "check_value",
    "decode",
    "encode",
    "infer_type",
    "parse_text",
]

#: One key: dot-separated segments.
KEY_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z_][A-Za-z0-9_-]*)*")


class ConfigError(ValueError):
    """Bad input to the repository: a malformed key, an unknown key, a value of the wrong
    type, an unreadable or corrupted database file, a key file with loose permissions. The
    message names the thing and, where there is one, the fix."""


class ValueType(enum.Enum):
    """The type of a stored value."""

    INT = "int"  #: a whole number (never a bool)
    FLOAT = "float"  #: a real number (an int is accepted and kept as float)
    BOOL = "bool"  #: ``true`` / ``false``
    STR = "str"  #: text
    LIST = "list"  #: a JSON array
    DICT = "dict"  #: a JSON object
    SECRET = "secret"  #: text encrypted at rest, revealed only to the runtime that declares it

    @property
    def a(self) -> str:
        """``"a float"``, ``"an int"``: the type in a sentence."""
        return f"an {self.value}" if self is ValueType.INT else f"a {self.value}"

    @classmethod
    def named(cls, name: str) -> ValueType:
        try:
            return cls(name)
        except ValueError:
            names = ", ".join(t.value for t in cls)
            raise ConfigError(f"unknown type {name!r} (one of: {names})") from None

    @classmethod
    def of_python(cls, py: type) -> ValueType:
        """The type a :class:`~dcagen.config.params.Parameter` declares with a Python type."""
        table = {int: cls.INT, float: cls.FLOAT, bool: cls.BOOL, str: cls.STR, list: cls.LIST, dict: cls.DICT}
        if py in table:
            return table[py]
        raise ConfigError(f"a parameter type must be int, float, bool, str, list, dict or Secret, not {py!r}")


def check_key(key: object) -> str:
    """``key`` if it is a well-formed key, else a :class:`ConfigError` saying why."""
    if not isinstance(key, str) or not KEY_RE.fullmatch(key):
        raise ConfigError(
            f"{key!r} is not a valid key: use dot-separated names of letters, digits, '_' and '-' "
            "(each starting with a letter or '_'), e.g. door.force_limit"
        )
    return key


def _json_ok(value: object) -> bool:
    if value is None or isinstance(value, (bool, int, str)):
        return True
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, list):
        return all(_json_ok(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _json_ok(v) for k, v in value.items())
    return False


def check_value(key: str, vtype: ValueType, value: object) -> Any:
    """``value`` as a value of ``vtype`` (an int becomes a float for FLOAT), or a
    :class:`ConfigError` naming the key, the type and what was given."""
    ok: bool
    match vtype:
        case ValueType.INT:
            ok = isinstance(value, int) and not isinstance(value, bool)
        case ValueType.FLOAT:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if ok:
                value = float(value)  # type: ignore[arg-type]
        case ValueType.BOOL:
            ok = isinstance(value, bool)
        case ValueType.STR | ValueType.SECRET:
            ok = isinstance(value, str)
        case ValueType.LIST:
            ok = isinstance(value, list) and _json_ok(value)
        case ValueType.DICT:
            ok = isinstance(value, dict) and _json_ok(value)
        case _:
            assert_never(vtype)
    if not ok:
        raise ConfigError(f"wrong type for {key}: it is {vtype.a}, got {_shown(vtype, value)}")
    return value


def _shown(vtype: ValueType, value: object) -> str:
    if vtype is ValueType.SECRET:
        return f"a {type(value).__name__}"
    return f"{type(value).__name__} {value!r}"


def infer_type(value: object) -> ValueType:
    """The type of a new key from the Python value given for it."""
    if isinstance(value, bool):
        return ValueType.BOOL
    if isinstance(value, int):
        return ValueType.INT
    if isinstance(value, float):
        return ValueType.FLOAT
    if isinstance(value, str):
        return ValueType.STR
    if isinstance(value, list):
        return ValueType.LIST
    if isinstance(value, dict):
        return ValueType.DICT
    raise ConfigError(f"cannot store a {type(value).__name__}: use int, float, bool, str, list or dict")


def parse_text(key: str, text: str, vtype: ValueType | None) -> tuple[ValueType, Any]:
    """A value typed on the command line: as ``vtype`` when known (the key's type, or
    ``--type``), else inferred (a number, ``true``/``false``, a JSON array or object, else text)."""
    if vtype is None:
        try:
            guess = json.loads(text)
        except ValueError:
            return ValueType.STR, text
        if guess is None or (isinstance(guess, float) and not math.isfinite(guess)):
            return ValueType.STR, text
        return infer_type(guess), guess
    match vtype:
        case ValueType.STR | ValueType.SECRET:
            return vtype, text
        case ValueType.INT | ValueType.FLOAT | ValueType.BOOL | ValueType.LIST | ValueType.DICT:
            try:
                parsed = json.loads(text)
            except ValueError:
                raise ConfigError(f"wrong type for {key}: it is {vtype.a}, got {text!r}") from None
            return vtype, check_value(key, vtype, parsed)
        case _:
            assert_never(vtype)


def encode(value: object) -> str:
    """The stored text of a checked value."""
    return json.dumps(value, sort_keys=True, ensure_ascii=False, allow_nan=False)


def decode(text: str) -> Any:
    return json.loads(text)
