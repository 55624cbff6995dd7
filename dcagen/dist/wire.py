"""The wire format of the runtime's messages: a compact binary record per message.

A message is the bytes ::

    0xDC  format (1)  type tag  op  lc (u64)  int fields (i64 each)  str lengths (u32 each)  strs

all little-endian; the int fields, then the str fields, each group in the order the
message's dataclass declares them; the strings one after the other as one UTF-8 text, each
string's length counted in characters. The type tag is the message's index in
:data:`TYPES` (1-based); ``op`` is :class:`Op`: whether a query carries a request or a group
report (a put or a reply carries neither). ``lc`` is the sender's clock value (it orders the
trace of a run that spans processes, see :mod:`dcagen.dist.zenoh_transport`).

:func:`decode` refuses, with a :class:`WireError` that says why, anything that is not
exactly such a record: another first byte or format, an unknown type tag or op, a record
too short or too long for its string lengths, a string that is not UTF-8, an invalid clock.
It never raises anything else, whatever the bytes.

A clock value is an integer count of microseconds (a hybrid logical clock that follows real
time): :func:`check_lc` refuses one that is not, is negative, or is more than
:data:`MAX_AHEAD_US` ahead of this host's real time. Without that bound one message with
``lc = 9e18`` would push every node's clock to the end of time and put the sender's labels
wherever it liked in the merged trace.

Why not JSON (the format before): encoding a message took ~27 µs and decoding and
type-checking it ~26 µs, a sixth of an event hop; this format takes a few µs each way and
leaves nothing to type-check after decoding (a field's position gives its type).
``docs/distributed.md`` ("Latency and the wire format") shows a record.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import operator
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dcagen.runtime.messages import Ended, Init, Message, Ready, Report, Start, Started, Stop, Stopped

#: how far a clock value may be ahead of this host's real time (hosts' clocks must agree this well)
MAX_AHEAD_US = 60_000_000
#: the first byte of every record (a JSON text never starts with it)
MAGIC = 0xDC
#: the version of the layout above; a record of another version is refused
FORMAT = 1
#: the message types, by tag - 1; the order is the wire's: append only
TYPES: tuple[type[Any], ...] = (Init, Ready, Start, Started, Ended, Stop, Stopped, Report)

_HEAD = struct.Struct("<BBBBQ")


class WireError(ValueError):
    """A message that does not decode (see the module docs for what is refused)."""


class Op(enum.StrEnum):
    """What a record is for: the receiver checks it against the key it came on."""

    NONE = ""  #: a put (a controller's event) or a reply
    REQ = "req"  #: a query carrying a request (Init/Start/Stop) to its target
    REP = "rep"  #: a query carrying a group's report to its parent


#: an op's byte on the wire, and back
_OP_BYTE: dict[str, int] = {Op.NONE: 0, Op.REQ: 1, Op.REP: 2}
_OPS: dict[int, Op] = {b: Op(o) for o, b in _OP_BYTE.items()}


@dataclass(frozen=True)
class _Codec:
    """How one message type is laid out: its tag, its fixed part, where each field goes."""

    cls: type[Any]
    tag: int
    ints: Callable[[Any], tuple[int, ...]]  #: a message's int fields
    strs: Callable[[Any], tuple[str, ...]]  #: its str fields
    n_ints: int
    fixed: struct.Struct  #: the head, the int fields and the string lengths
    names: tuple[str, ...]  #: the int fields' names, then the str fields'


def _codec(tag: int, cls: type[Any]) -> _Codec:
    fields = dataclasses.fields(cls)
    kinds = {f.name: str(f.type) for f in fields}
    bad = {n: k for n, k in kinds.items() if k not in ("int", "str")}
    if bad:
        raise TypeError(f"{cls.__name__}: the wire carries int and str fields only, not {bad}")
    ints = tuple(n for n, k in kinds.items() if k == "int")
    strs = tuple(n for n, k in kinds.items() if k == "str")
    fixed = struct.Struct(_HEAD.format + "q" * len(ints) + "I" * len(strs))
    if hasattr(cls, "__slots__"):
        raise TypeError(f"{cls.__name__}: decode fills a message's __dict__, it must have one")
    return _Codec(cls, tag, _getter(ints), _getter(strs), len(ints), fixed, (*ints, *strs))


def _getter(names: tuple[str, ...]) -> Callable[[Any], tuple[Any, ...]]:
    """The fields ``names`` of an object as a tuple (``attrgetter`` gives a bare value for one)."""
    if len(names) == 1:
        one = names[0]
        return lambda m: (getattr(m, one),)
    return operator.attrgetter(*names) if names else lambda m: ()


_BY_TAG: dict[int, _Codec] = {i + 1: _codec(i + 1, c) for i, c in enumerate(TYPES)}
_BY_TYPE: dict[type[Any], _Codec] = {c.cls: c for c in _BY_TAG.values()}


def check_lc(v: object) -> int:
    """``v`` as a clock value, or :class:`WireError` (see the module docs)."""
    whole = isinstance(v, int) or (isinstance(v, float) and math.isfinite(v) and v.is_integer())
    if isinstance(v, bool) or not whole:
        raise WireError(f"the clock value {v!r} is not an integer")
    assert isinstance(v, int | float)
    lc = int(v)
    if lc < 0:
        raise WireError(f"the clock value {lc} is negative")
    ahead = lc - int(time.time() * 1e6)
    if ahead > MAX_AHEAD_US:
        raise WireError(
            f"the clock value {lc} is {ahead / 1e6:.0f} s ahead of this host's clock "
            f"(at most {MAX_AHEAD_US / 1e6:.0f} s: are the hosts' clocks synchronised?)"
        )
    return lc


def encode(msg: Message, lc: int, op: Op | str = Op.NONE) -> bytes:
    """``msg`` as a record; :class:`WireError` for a field the format cannot carry (an int
    beyond 64 bits, a clock value outside ``[0, 2**64)``, a string that is not UTF-8)."""
    c = _BY_TYPE[type(msg)]
    try:
        texts = c.strs(msg)
        head = c.fixed.pack(MAGIC, FORMAT, c.tag, _OP_BYTE[op], lc, *c.ints(msg), *map(len, texts))
        return head + "".join(texts).encode()
    except (struct.error, UnicodeEncodeError, TypeError, KeyError) as e:
        raise WireError(f"{msg!r} cannot be encoded: {e}") from None


def decode(data: bytes) -> tuple[Message, int, Op]:
    """``(message, clock value, op)`` of a record, or :class:`WireError` (see the module docs)."""
    if len(data) < _HEAD.size:
        raise WireError(f"a record of {len(data)} bytes is shorter than its head")
    magic, fmt, tag, op, lc = _HEAD.unpack_from(data)
    if magic != MAGIC or fmt != FORMAT:
        old = " (JSON: a toolkit from before the binary format?)" if data[:1] == b"{" else ""
        raise WireError(f"not a message of wire format {FORMAT}: it starts {bytes(data[:2])!r}{old}")
    c = _BY_TAG.get(tag)
    if c is None:
        raise WireError(f"unknown message type {tag}")
    if op not in _OPS:
        raise WireError(f"unknown op {op}")
    size = c.fixed.size
    if len(data) < size:
        raise WireError(f"a {c.cls.__name__} of {len(data)} bytes is shorter than its fields")
    vals = c.fixed.unpack_from(data)
    try:
        text = str(data[size:], "utf-8")
    except UnicodeDecodeError as e:
        raise WireError(f"{c.cls.__name__}: its strings are not UTF-8 ({e.reason})") from None
    n = c.n_ints
    slots = list(vals[5 : 5 + n])
    end = 0
    for length in vals[5 + n :]:
        slots.append(text[end : end + length])
        end += length
    if end != len(text):
        raise WireError(f"a {c.cls.__name__}'s string lengths add up to {end}, its text holds {len(text)}")
    if lc > time.time_ns() // 1000 + MAX_AHEAD_US:  # a u64 is whole and not negative: the bound is left
        check_lc(lc)  # raises, saying why
    # The fields have their types by construction: fill the frozen dataclass as pickle does,
    # without its __init__ (a third of the decoding time).
    msg = object.__new__(c.cls)
    msg.__dict__.update(zip(c.names, slots, strict=False))
    return msg, lc, _OPS[op]


def key_chunk(path: str) -> str:
    """An instance path as Zenoh key chunks: ``main.task.a`` -> ``main/task/a``; ``""`` (the
    runtime, the root's parent) -> ``_runtime``."""
    return path.replace(".", "/") if path else "_runtime"


def path_of_chunk(chunk: str) -> str:
    return "" if chunk == "_runtime" else chunk.replace("/", ".")
