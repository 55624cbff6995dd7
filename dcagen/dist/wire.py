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

:class:`EventCodec` is the same format for the one message of an event hop (a report about
one source, op :attr:`Op.NONE`), its constant parts prepared once: the same bytes out, the
same records accepted, about half the time each way (the refused ones go to :func:`decode`).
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
_HEAD_SIZE = _HEAD.size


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
    size: int  #: ``fixed.size``: where the strings start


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
    return _Codec(cls, tag, _getter(ints), _getter(strs), len(ints), fixed, (*ints, *strs), fixed.size)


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
    # Every event and reply crosses this on the hop's path: a record that is well formed
    # takes one test of its head, one unpack, one UTF-8 decode and one pass over its strings;
    # any test that fails sends it to _refusal, which finds the first reason in the order the
    # module docs give (and raises it).
    n = len(data)
    if n >= _HEAD_SIZE and data[0] == MAGIC and data[1] == FORMAT:
        c = _BY_TAG.get(data[2])
        op = _OPS.get(data[3])
        if c is not None and op is not None and n >= c.size:
            vals = c.fixed.unpack_from(data)
            try:
                text = data[c.size :].decode()
            except UnicodeDecodeError as e:
                raise WireError(f"{c.cls.__name__}: its strings are not UTF-8 ({e.reason})") from None
            k = 5 + c.n_ints
            slots = list(vals[5:k])
            end = 0
            for length in vals[k:]:
                slots.append(text[end : end + length])
                end += length
            lc = vals[4]  # a u64: whole and not negative, the bound is left
            if end == len(text) and lc <= time.time_ns() // 1000 + MAX_AHEAD_US:
                # The fields have their types by construction: fill the frozen dataclass as
                # pickle does, without its __init__ (a third of the decoding time).
                msg = object.__new__(c.cls)
                msg.__dict__.update(zip(c.names, slots, strict=False))
                return msg, lc, op
    raise _refusal(data)


def _refusal(data: bytes) -> WireError:
    """Why :func:`decode` refuses ``data`` (the first reason, in the module docs' order)."""
    if len(data) < _HEAD_SIZE:
        return WireError(f"a record of {len(data)} bytes is shorter than its head")
    magic, fmt, tag, op, lc = _HEAD.unpack_from(data)
    if magic != MAGIC or fmt != FORMAT:
        old = " (JSON: a toolkit from before the binary format?)" if data[:1] == b"{" else ""
        return WireError(f"not a message of wire format {FORMAT}: it starts {bytes(data[:2])!r}{old}")
    c = _BY_TAG.get(tag)
    if c is None:
        return WireError(f"unknown message type {tag}")
    if op not in _OPS:
        return WireError(f"unknown op {op}")
    if len(data) < c.size:
        return WireError(f"a {c.cls.__name__} of {len(data)} bytes is shorter than its fields")
    lengths = c.fixed.unpack_from(data)[5 + c.n_ints :]
    text = data[c.size :].decode()  # decode has found it UTF-8
    if sum(lengths) != len(text):
        return WireError(
            f"a {c.cls.__name__}'s string lengths add up to {sum(lengths)}, its text holds {len(text)}"
        )
    try:
        check_lc(lc)
    except WireError as e:
        return e
    return WireError(f"a {c.cls.__name__} that decode refused for no reason it knows")  # pragma: no cover


def key_chunk(path: str) -> str:
    """An instance path as Zenoh key chunks: ``main.task.a`` -> ``main/task/a``; ``""`` (the
    runtime, the root's parent) -> ``_runtime``."""
    return path.replace(".", "/") if path else "_runtime"


def path_of_chunk(chunk: str) -> str:
    return "" if chunk == "_runtime" else chunk.replace("/", ".")


class EventCodec:
    """:func:`encode` and :func:`decode` of the events about one source: the records of
    :class:`Report` with op :attr:`Op.NONE` and ``source`` = :attr:`source`, the one kind
    of message that crosses an event hop, whose head and source never change.

    :meth:`encode` gives the bytes :func:`encode` gives (``encode(msg, lc)`` of a report
    about :attr:`source`), in one pack. :meth:`decode` gives ``(report, lc)`` for exactly the
    records that :func:`decode` accepts as such an event, and ``None`` for every other input
    (the caller then asks :func:`decode` why: this fast path refuses, it never explains).
    Both run on every event hop: the constant head and the source's bytes are compared as
    bytes, and nothing is looked up per record."""

    def __init__(self, source: str) -> None:
        c = _BY_TYPE[Report]
        # The layout the codec reads and writes is Report's own: its int fields, then its str
        # fields with source first (a reordered Report would need another codec).
        assert c.names == ("activation", "ok", "walk", "source", "value", "reason"), c.names
        self.source = source
        self._src = source.encode()
        self._n_src = len(source)
        self._head = bytes((MAGIC, FORMAT, c.tag, _OP_BYTE[Op.NONE]))
        fields = c.fixed.format.removeprefix("<BBBB")  # the clock, the ints, the lengths
        #: the record's fixed part with the head as 4 bytes (packed) or skipped (unpacked)
        self._pack = struct.Struct("<4s" + fields).pack
        self._unpack = struct.Struct("<4x" + fields).unpack_from
        assert struct.calcsize("<4s" + fields) == c.size
        self._size = c.size
        self._text_at = c.size + len(self._src)  #: where the value and the reason start
        # The last strings each way, as a source's events mostly repeat them (``done`` with
        # ``value = "null"``): what is sent, (value, reason, the bytes of the source, the
        # value and the reason); what came, (those bytes, the value's length, the whole
        # text's, value, reason). Each is one tuple, read and replaced whole: any thread may.
        self._sent: tuple[str, str, bytes] = ("", "", self._src)
        self._seen: tuple[bytes, int, int, str, str] = (b"", -1, -1, "", "")

    def encode(self, msg: Report, lc: int) -> bytes:
        """``encode(msg, lc)`` of a report about :attr:`source` (the caller picked the codec
        by ``msg.source``); :class:`WireError` for what :func:`encode` refuses."""
        v, r = msg.value, msg.reason
        sent = self._sent
        try:
            if sent[0] is v and sent[1] is r:  # the very strings of the last record
                tail = sent[2]
            else:
                tail = self._src + (v + r).encode()
                if type(v) is str and type(r) is str:
                    self._sent = (v, r, tail)
            fixed = self._pack(self._head, lc, msg.activation, msg.ok, msg.walk, self._n_src, len(v), len(r))
            return fixed + tail
        except (struct.error, UnicodeEncodeError, TypeError) as e:
            raise WireError(f"{msg!r} cannot be encoded: {e}") from None

    def decode(self, data: bytes) -> tuple[Report, int] | None:
        """``(report, clock value)`` of an event about :attr:`source`, or None (see the class)."""
        # The source's characters are its bytes' (UTF-8 decodes a prefix on its own), so
        # comparing bytes and the character count is comparing the decoded source.
        if not data.startswith(self._head) or not data.startswith(self._src, self._size):
            return None
        lc, act, ok, walk, n_src, n_value, n_reason = self._unpack(data)
        if n_src != self._n_src or lc > time.time_ns() // 1000 + MAX_AHEAD_US:
            return None
        seen = self._seen
        tail = seen[0]
        if (
            n_value == seen[1]
            and n_value + n_reason == seen[2]
            and len(data) == self._text_at + len(tail)
            and data.endswith(tail)
        ):
            value, reason = seen[3], seen[4]  # the same bytes as the last record's: its strings
        else:
            try:
                text = data[self._text_at :].decode()
            except UnicodeDecodeError:
                return None
            if len(text) != n_value + n_reason:
                return None
            value, reason = text[:n_value], text[n_value:]
            self._seen = (data[self._text_at :], n_value, len(text), value, reason)
        # Filled as decode fills a message, one key at a time in the order __init__ sets them
        # (the instance dict then shares the class's keys: the cheapest way to make one).
        msg = object.__new__(Report)
        d = msg.__dict__
        d["source"] = self.source
        d["activation"] = act
        d["ok"] = ok
        d["value"] = value
        d["reason"] = reason
        d["walk"] = walk
        return msg, lc
