"""The binary wire format (dcagen/dist/wire.py): round trips, what is refused, and fuzzing of
the decoder and of the receiving callbacks (malformed bytes are refused and logged, never
raised out of a Zenoh callback). No network."""

from __future__ import annotations

import dataclasses
import logging
import struct
import time
from types import SimpleNamespace
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcagen.dist.acl import Placement
from dcagen.dist.control import ControlPlane
from dcagen.dist.link import Link
from dcagen.dist.wire import FORMAT, MAGIC, TYPES, Op, WireError, decode, encode
from dcagen.runtime.clock import SimClock
from dcagen.runtime.messages import Ended, Init, Message, Ready, Report, Start, Started, Stop, Stopped

I64 = st.integers(-(2**63), 2**63 - 1)
NOW_US = int(time.time() * 1e6)


def _message(cls: type[Any]) -> st.SearchStrategy[Message]:
    fields = {f.name: (st.text() if f.type == "str" else I64) for f in dataclasses.fields(cls)}
    return st.builds(cls, **fields)


MESSAGES = st.one_of(*(_message(c) for c in TYPES))


@settings(max_examples=300, deadline=None)
@given(MESSAGES, st.integers(0, NOW_US), st.sampled_from(list(Op)))
def test_every_message_round_trips(msg: Message, lc: int, op: Op) -> None:
    out, lc2, op2 = decode(encode(msg, lc, op))
    assert out == msg and type(out) is type(msg) and lc2 == lc and op2 is op
    for f in dataclasses.fields(out):  # each field keeps its type (no bool, no float)
        assert type(getattr(out, f.name)).__name__ == f.type


def test_the_layout_is_the_documented_one() -> None:
    data = encode(Report("a.b", 7, 1, "null", "é"), 17, Op.REP)
    head = struct.pack("<BBBBQqqqIII", MAGIC, FORMAT, TYPES.index(Report) + 1, 2, 17, 7, 1, 1, 3, 4, 1)
    assert data == head + "a.bnullé".encode()
    assert decode(data)[2] is Op.REP and encode(Init("x"), 1, "req") == encode(Init("x"), 1, Op.REQ)


@pytest.mark.parametrize(
    ("msg", "lc", "op"),
    [(Start("a", 2**63), 1, Op.NONE), (Init("\ud800"), 1, Op.NONE), (Init("a"), -1, Op.NONE),
     (Init("a"), 2**64, Op.NONE), (Init("a"), 1, "ask"), (Start("a", "1"), 1, Op.NONE)],  # type: ignore[arg-type]
)  # fmt: skip
def test_what_the_format_cannot_carry_is_refused_on_encode(msg: Message, lc: int, op: str) -> None:
    with pytest.raises(WireError, match="cannot be encoded"):
        encode(msg, lc, op)


GOOD = encode(Report("main.a", 3, 0, "null", "boom"), 42)


@pytest.mark.parametrize(
    ("data", "why"),
    [(b'{"t": "Report", "f": {}, "lc": 1}', "not a message of wire format 1: .*JSON"),
     (b"", "shorter than its head"), (GOOD[:11], "shorter than its head"),
     (GOOD[:20], "shorter than its fields"), (GOOD[:-1], "add up to"), (GOOD + b"x", "add up to"),
     (bytes([MAGIC, FORMAT + 1]) + GOOD[2:], "wire format"),
     (GOOD[:2] + b"\x00" + GOOD[3:], "unknown message type"),
     (GOOD[:2] + b"\x63" + GOOD[3:], "unknown message type"), (GOOD[:3] + b"\x07" + GOOD[4:], "unknown op"),
     (GOOD[:-2] + b"\xff\xfe", "not UTF-8"),
     (encode(Report("a", 1, 1), 9 * 10**18), "ahead"), (encode(Report("a", 1, 1), 2**64 - 1), "ahead")],
)  # fmt: skip
def test_what_is_not_exactly_a_record_is_refused_saying_why(data: bytes, why: str) -> None:
    with pytest.raises(WireError, match=why):
        decode(data)


def _decodes_or_refuses(data: bytes) -> None:
    try:
        msg, lc, op = decode(data)
    except WireError:
        return
    assert type(msg) in TYPES and isinstance(op, Op) and 0 <= lc <= time.time() * 1e6 + 60e6
    for f in dataclasses.fields(msg):
        assert type(getattr(msg, f.name)).__name__ == f.type


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_decode_or_are_refused(data: bytes) -> None:
    _decodes_or_refuses(data)


@settings(max_examples=500, deadline=None)
@given(MESSAGES, st.data())
def test_damaged_records_decode_or_are_refused(msg: Message, data: st.DataObject) -> None:
    rec = bytearray(encode(msg, NOW_US))
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(rec) - 1))
        rec[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(rec) + 2))
    _decodes_or_refuses(bytes(rec[:cut]) + data.draw(st.binary(max_size=3)))


# ------------------------------------------------------------ the receiving callbacks


def _plane() -> tuple[ControlPlane, SimClock, list[Report]]:
    """A control plane of hostB with supervisor ``b`` bound (no session: nothing is sent)."""
    hosts = {"": "hostA", "a": "hostA", "a.x": "hostA", "b": "hostB"}
    parents = {"a": "", "a.x": "b", "b": ""}
    clock = SimClock()
    link = Link(None, "s", "b", clock, 1.0, Placement("hostB", "hostA", hosts, parents))  # type: ignore[arg-type]
    plane = ControlPlane(link, parents=parents, groups=frozenset(), trace=lambda *a, **k: None)
    got: list[Report] = []
    sup = SimpleNamespace(handle=lambda m: Ready(m.target), on_report=got.append)
    plane._endpoints["b"] = sup  # what bind() records, without declaring on a session
    return plane, clock, got


def _sample(data: bytes) -> Any:
    return SimpleNamespace(payload=SimpleNamespace(to_bytes=lambda: data))


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=120), MESSAGES.map(lambda m: encode(m, NOW_US))))
def test_an_event_callback_delivers_only_a_checked_report(data: bytes) -> None:
    plane, clock, got = _plane()
    plane._event_callback("a.x")(_sample(data))  # never raises
    clock.run()
    try:
        msg, _, op = decode(data)
        ok = isinstance(msg, Report) and msg.source == "a.x" and op is Op.NONE
    except WireError:
        ok = False
    assert got == ([msg] if ok else [])


def test_a_refused_event_is_logged_and_the_clock_follows_an_accepted_one(
    caplog: pytest.LogCaptureFixture,
) -> None:
    plane, clock, got = _plane()
    cb = plane._event_callback("a.x")
    with caplog.at_level(logging.WARNING, logger="dca.dist"):
        for bad in (b"{}", encode(Report("a", 1, 1), NOW_US), encode(Report("a.x", 1, 1), NOW_US, Op.REP),
                    encode(Started("a.x"), NOW_US)):  # fmt: skip
            cb(_sample(bad))
    assert len(caplog.records) == 4 and all("refused an event from a.x" in r.message for r in caplog.records)
    cb(_sample(encode(Report("a.x", 1, 1), NOW_US + 5)))
    clock.run()
    assert got == [Report("a.x", 1, 1)] and plane.link.tick() > NOW_US + 5


class _Query:
    def __init__(self, key: str, data: bytes) -> None:
        self.key_expr, self.payload = key, SimpleNamespace(to_bytes=lambda: data)
        self.replies: list[bytes] = []
        self.errors: list[bytes] = []
        self.dropped = False

    def reply(self, key: str, data: bytes) -> None:
        self.replies.append(data)

    def reply_err(self, data: bytes) -> None:
        self.errors.append(data)

    def drop(self) -> None:
        self.dropped = True


REQUESTS = [Init("b"), Start("b", 1), Stop("b"), Report("b", 1, 1), Ready("b"), Ended("b", 1), Stopped("b")]


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=120),
                 st.tuples(st.sampled_from(REQUESTS), st.sampled_from(list(Op))).map(
                     lambda mo: encode(mo[0], NOW_US, mo[1]))))  # fmt: skip
def test_a_query_is_answered_once_and_only_a_checked_request_is_handled(data: bytes) -> None:
    plane, _, _ = _plane()
    q = _Query("dca/s/ep/hostA/hostB/b", data)
    plane._serve(q)  # type: ignore[arg-type]
    assert q.dropped and len(q.replies) + len(q.errors) == 1
    try:
        msg, _, op = decode(data)
        ok = op is Op.REQ and isinstance(msg, Init | Start | Stop) and msg.target == "b"
    except WireError:
        ok = False
    assert bool(q.replies) == ok
    if ok:
        assert decode(q.replies[0])[0] == Ready("b")
