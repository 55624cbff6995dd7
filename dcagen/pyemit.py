"""Safe Python source from data: literals only through ``repr``/``ascii``, names validated.

Nothing a spec says ever becomes code: strings are emitted with :func:`ascii` (a
valid, one-line Python literal whatever they contain — quotes, backslashes, newlines,
``\"\"\"``, code); identifiers pass :func:`py_name`, which accepts only ASCII
identifiers that are not keywords. :func:`fmt` lays a value out over several lines,
black-style, when it does not fit in the line width.
"""

from __future__ import annotations

import dataclasses
import enum
import keyword
import re

WIDTH = 88  #: lines stay within ruff's default width, whatever config checks the output

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class UnsafeName(ValueError):
    """A name from the spec cannot be a Python identifier."""


def is_py_name(name: str) -> bool:
    return bool(_IDENT.match(name)) and not keyword.iskeyword(name) and not keyword.issoftkeyword(name)


def py_name(name: str, *, what: str = "name") -> str:
    """``name`` itself if it is a safe ASCII identifier; raises :class:`UnsafeName` otherwise."""
    if not is_py_name(name):
        raise UnsafeName(f"{what} {name!r} cannot be used as a Python identifier")
    return name


def class_name(name: str, taken: set[str]) -> str:
    """A class name for a spec type name: the name itself, or ``Name_`` / ``Name_2`` … when it
    is a keyword or already taken. Raises :class:`UnsafeName` for non-identifiers."""
    if not _IDENT.match(name):
        raise UnsafeName(f"type name {name!r} cannot be used as a Python identifier")
    cand = name if is_py_name(name) else name + "_"
    n = 2
    base = cand
    while cand in taken:
        cand = f"{base}_{n}"
        n += 1
    taken.add(cand)
    return cand


def module_name(name: str, taken: set[str]) -> str:
    """A module name for a type name: ``DoorOpenSystem`` -> ``door_open_system`` (unique, safe)."""
    if not _IDENT.match(name):
        raise UnsafeName(f"type name {name!r} cannot be used as a module name")
    snake = re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", name).lower()
    snake = re.sub(r"_+", "_", snake).strip("_") or "group"
    if snake[0].isdigit():
        snake = "g_" + snake
    cand = snake if is_py_name(snake) else snake + "_"
    base, n = cand, 2
    while cand in taken:
        cand = f"{base}_{n}"
        n += 1
    taken.add(cand)
    return cand


def comment_text(text: str) -> str:
    """Text safe inside a ``#`` comment: one line, printable ASCII (via ``ascii``)."""
    s = ascii(text)[1:-1]
    return s


def str_lit(s: str, indent: int) -> str:
    """A string literal; long ones split into implicitly concatenated pieces in parentheses."""
    whole = ascii(s)
    if indent + len(whole) + 1 <= WIDTH or len(s) <= 20:
        return whole
    room = max(20, WIDTH - indent - 8)
    pieces: list[str] = []
    cur = ""
    for ch in s:
        if len(ascii(cur + ch)) > room:
            pieces.append(ascii(cur))
            cur = ""
        cur += ch
    pieces.append(ascii(cur))
    pad = " " * (indent + 4)
    return "(\n" + "".join(f"{pad}{p}\n" for p in pieces) + " " * indent + ")"


@dataclasses.dataclass(frozen=True)
class Code:
    """An expression the generator wrote itself from validated names (emitted verbatim)."""

    text: str


@dataclasses.dataclass(frozen=True)
class Call:
    """``name(key=value, ...)`` for a callable the generator names itself."""

    name: str
    kwargs: tuple[tuple[str, object], ...]


def _oneline(v: object) -> str:
    if isinstance(v, Code):
        return v.text
    if isinstance(v, Call):
        return f"{v.name}(" + ", ".join(f"{k}={_oneline(x)}" for k, x in v.kwargs) + ")"
    if isinstance(v, enum.Enum):
        return f"{type(v).__name__}.{py_name(v.name)}"
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return ascii(v)
    if isinstance(v, tuple):
        if len(v) == 1:
            return f"({_oneline(v[0])},)"
        return "(" + ", ".join(_oneline(x) for x in v) + ")"
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        args = ", ".join(f"{f.name}={_oneline(getattr(v, f.name))}" for f in _fields(v))
        return f"{type(v).__name__}({args})"
    raise TypeError(f"cannot emit a {type(v).__name__} as a literal")


def _fields(v: object) -> list[dataclasses.Field[object]]:
    """The dataclass fields worth writing: those that differ from their defaults."""
    out = []
    for f in dataclasses.fields(v):  # type: ignore[arg-type]
        if not f.init:
            continue
        val = getattr(v, f.name)
        if f.default is not dataclasses.MISSING and val == f.default:
            continue
        out.append(f)
    return out


def fmt(v: object, indent: int = 0, prefix_len: int = 0) -> str:
    """``v`` as a Python expression, on one line if it fits, else one element per line."""
    one = _oneline(v)
    if indent + prefix_len + len(one) <= WIDTH:
        return one
    pad = " " * (indent + 4)
    end = " " * indent
    if isinstance(v, str):
        return str_lit(v, indent + prefix_len)
    if isinstance(v, tuple):
        body = "".join(f"{pad}{fmt(x, indent + 4)},\n" for x in v)
        return "(\n" + body + end + ")"
    if isinstance(v, Call):
        body = "".join(f"{pad}{k}={fmt(x, indent + 4, len(k) + 1)},\n" for k, x in v.kwargs)
        return f"{v.name}(\n" + body + end + ")"
    if dataclasses.is_dataclass(v) and not isinstance(v, type) and not isinstance(v, Code | Call):
        body = ""
        for f in _fields(v):
            head = f"{f.name}="
            body += f"{pad}{head}{fmt(getattr(v, f.name), indent + 4, len(head))},\n"
        return f"{type(v).__name__}(\n" + body + end + ")"
    return one


def import_line(module: str, names: list[str]) -> str:
    """``from module import a, b`` (names sorted), wrapped in parentheses when too long (isort style)."""
    names = sorted(set(names))
    one = f"from {module} import {', '.join(names)}"
    if len(one) <= WIDTH:
        return one + "\n"
    return f"from {module} import (\n" + "".join(f"    {n},\n" for n in names) + ")\n"
