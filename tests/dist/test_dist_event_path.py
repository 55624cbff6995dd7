"""The event hop's fast path (dcagen/dist/events.py, wire.EventCodec, node._cleaned_report):
it sends the same bytes and accepts exactly what the control plane accepts, checks the
parent as the control plane does, and a node still redacts every secret. No network."""

from __future__ import annotations

import dataclasses
import logging
import struct
import threading
import time
from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcagen.dist.acl import Placement
from dcagen.dist.events import EventPlane
from dcagen.dist.link import Link
from dcagen.dist.node import RedactingTransport, _cleaned_report, _RedactedEndpoint
from dcagen.dist.wire import MAX_AHEAD_US, EventCodec, Op, WireError, decode, encode
from dcagen.runtime.clock import SimClock
from dcagen.runtime.messages import Ready, Report, Started, Stop

I64 = st.integers(-(2**63), 2**63 - 1)
NOW_US = int(time.time() * 1e6)


def _far_ahead() -> int:
    """A clock value past the bound now (not at import: CI collects minutes before it runs)."""
    return time.time_ns() // 1000 + 2 * MAX_AHEAD_US

SOURCES = st.sampled_from(["a.x", "a.xy", "a", "é.ü", ""])
REPORTS = st.builds(Report, SOURCES, I64, I64, st.text(), st.text(), I64)


def _damaged(data: st.DataObject, rec: bytes) -> bytes:
    b = bytearray(rec)
    for _ in range(data.draw(st.integers(0, 3))):
        if b:
            b[data.draw(st.integers(0, len(b) - 1))] = data.draw(st.integers(0, 255))
    return bytes(b[: data.draw(st.integers(0, len(b) + 1))]) + data.draw(st.binary(max_size=3))


def _general(child: str, data: bytes) -> tuple[Report, int] | None:
    """What ControlPlane._check_event accepts as an event about ``child``."""
    try:
        msg, lc, op = decode(data)
    except WireError:
        return None
    return (msg, lc) if isinstance(msg, Report) and op is Op.NONE and msg.source == child else None


# ------------------------------------------------------------ the codec


@settings(max_examples=400, deadline=None)
@given(REPORTS, st.integers(0, NOW_US))
def test_the_codec_writes_the_bytes_encode_writes(msg: Report, lc: int) -> None:
    c = EventCodec(msg.source)
    assert c.encode(msg, lc) == encode(msg, lc)
    out = c.decode(c.encode(msg, lc))
    assert out == (msg, lc) and type(out[0]) is Report
    for f in dataclasses.fields(out[0]):  # each field keeps its type
        assert type(getattr(out[0], f.name)).__name__ == f.type


@settings(max_examples=800, deadline=None)
@given(SOURCES, REPORTS, st.sampled_from(list(Op)), st.data())
def test_the_codec_accepts_exactly_what_decode_accepts_as_an_event(
    child: str, msg: Report, op: Op, data: st.DataObject
) -> None:
    lc = data.draw(st.one_of(st.integers(0, NOW_US), st.builds(_far_ahead)))
    for rec in (encode(msg, lc, op), _damaged(data, encode(msg, lc, op)), data.draw(st.binary(max_size=80))):
        assert EventCodec(child).decode(rec) == _general(child, rec)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.sampled_from(
            [
                Report("a.x", 1, 1),
                Report("a.x", 2, 0, "", "null"),
                Report("a.x", 3, 1, "nu", "ll"),
                Report("a.x", 4, 1, "é"),
                Report("a.y", 5, 1),
            ]
        ),
        min_size=1,
        max_size=12,
    ),
    st.data(),
)
def test_one_codec_over_a_sequence_of_records_agrees_with_decode_on_each(
    msgs: list[Report], data: st.DataObject
) -> None:
    # The codec keeps the last strings each way: records that repeat them, or their bytes
    # with other lengths or damaged, are still taken or refused as decode takes them.
    c = EventCodec("a.x")
    for i, msg in enumerate(msgs):
        rec = encode(msg, NOW_US + i)
        rec = data.draw(
            st.sampled_from([rec, _damaged(data, rec), _relength(rec, 1, data.draw(st.integers(0, 6)))])
        )
        assert c.decode(rec) == _general("a.x", rec)
        if msg.source == "a.x":
            assert c.encode(msg, NOW_US + i) == encode(msg, NOW_US + i)


def test_a_record_that_ends_as_the_last_one_but_holds_more_is_refused() -> None:
    c = EventCodec("a.x")
    rec = encode(Report("a.x", 1, 1, "null", "ok"), NOW_US)
    assert c.decode(rec) == (Report("a.x", 1, 1, "null", "ok"), NOW_US)
    at = len(rec) - len(b"nullok")
    for longer in (rec[:at] + b"X" + rec[at:], rec[:at] + b"\xc3\xa9" + rec[at:]):
        assert _general("a.x", longer) is None and c.decode(longer) is None
    assert c.decode(rec) == (Report("a.x", 1, 1, "null", "ok"), NOW_US)  # and it still takes the same


def _relength(rec: bytes, field: int, n: int) -> bytes:
    """``rec`` with string length ``field`` (0: source, 1: value, 2: reason) set to ``n``."""
    at = 4 + 8 + 3 * 8 + 4 * field
    return rec[:at] + struct.pack("<I", n) + rec[at + 4 :]


@pytest.mark.parametrize(
    "rec",
    [
        _relength(
            encode(Report("a.x", 1, 1, "null", "ab"), NOW_US), 0, 5
        ),  # the text adds up, the source does not
        _relength(encode(Report("a.x", 1, 1, "null", "ab"), NOW_US), 0, 2),
        _relength(encode(Report("a.x", 1, 1, "null", "ab"), NOW_US), 1, 5),
        encode(Report("a.x", 1, 1, "null", "ab"), NOW_US)[:-1],
        encode(Report("a.x", 1, 1, "null", "ab"), NOW_US) + b"c",
        encode(Report("a.x", 1, 1, "é"), NOW_US)[:-1],  # cut inside a character
        encode(Report("a.xy", 1, 1), NOW_US),
        encode(Report("a.x", 1, 1), 2**64 - 1),
    ],
    # named, not by their bytes: those hold the clock, and pytest-xdist's workers must
    # collect the same ids
    ids=[
        "source-length-too-long",
        "source-length-too-short",
        "value-length-too-long",
        "cut-short",
        "one-byte-more",
        "cut-inside-a-character",
        "another-source",
        "clock-far-ahead",
    ],
)
def test_a_record_that_decode_refuses_as_an_event_the_codec_refuses(rec: bytes) -> None:
    assert _general("a.x", rec) is None
    assert EventCodec("a.x").decode(rec) is None


@pytest.mark.parametrize(
    "msg",
    [Report("a.x", 2**63, 1), Report("a.x", 1, 1, "\ud800"), Report("a.x", 1, "1")],  # type: ignore[arg-type]
)
def test_what_the_format_cannot_carry_is_refused_by_the_codec_too(msg: Report) -> None:
    with pytest.raises(WireError, match="cannot be encoded"):
        EventCodec("a.x").encode(msg, 1)
    with pytest.raises(WireError, match="cannot be encoded"):
        encode(msg, 1)


# ------------------------------------------------------------ the plane


class _Pub:
    def __init__(self, key: str, into: list[tuple[str, bytes]]) -> None:
        self.key, self.into = key, into

    def put(self, data: bytes) -> None:
        self.into.append((self.key, data))

    def undeclare(self) -> None:
        pass


def _plane(host: str = "hostA") -> tuple[EventPlane, SimClock, list[tuple[str, bytes]], list[Report]]:
    """hostA's plane (controllers a.x, a.y of supervisor b on hostB) or hostB's (b bound);
    a fake session records what is put, bind() is not called (it would declare)."""
    hosts = {"": "hostA", "a": "hostA", "a.x": "hostA", "a.y": "hostA", "b": "hostB"}
    parents = {"a": "", "a.x": "b", "a.y": "b", "b": ""}
    clock = SimClock()
    sent: list[tuple[str, bytes]] = []
    session = SimpleNamespace(declare_publisher=lambda key: _Pub(key, sent))
    link = Link(session, "s", "n", clock, 1.0, Placement(host, "hostA", hosts, parents))  # type: ignore[arg-type]
    plane = EventPlane(link, parents=parents, groups=frozenset({"a", "b"}), trace=lambda *a, **k: None)
    got: list[Report] = []
    if host == "hostB":
        plane._endpoints["b"] = SimpleNamespace(handle=lambda m: Ready(m.target), on_report=got.append)
    return plane, clock, sent, got


def test_an_event_is_put_on_its_sources_key_with_a_fresh_clock_value() -> None:
    plane, _, sent, _ = _plane()
    for i in range(3):
        plane.event("b", Report("a.x", i, 1))
    plane.event("b", Report("a.y", 9, 0, reason="r"))
    assert [k for k, _ in sent] == ["dca/s/ev/hostA/a/x"] * 3 + ["dca/s/ev/hostA/a/y"]
    decoded = [decode(d) for _, d in sent]
    assert [m for m, _, _ in decoded] == [Report("a.x", i, 1) for i in range(3)] + [
        Report("a.y", 9, 0, reason="r")
    ]
    lcs = [lc for _, lc, _ in decoded]
    assert lcs == sorted(set(lcs)) and lcs[0] >= NOW_US and plane.messages == 4


def test_an_event_to_another_than_its_parent_is_refused_every_time(caplog: pytest.LogCaptureFixture) -> None:
    plane, _, sent, _ = _plane()
    with caplog.at_level(logging.WARNING, logger="dca.dist"):
        plane.event("b", Report("a.x", 1, 1))  # builds a.x's sender
        plane.event("a", Report("a.x", 2, 1))  # a is not a.x's parent
        plane.event("b", Report("a", 3, 1))  # b is not a's parent
    assert len(sent) == 1 and plane.messages == 1
    assert [r.message.split(": ", 1)[1] for r in caplog.records] == [
        f"not sending {Report('a.x', 2, 1)!r}: a is not its parent",
        f"not sending {Report('a', 3, 1)!r}: b is not its parent",
    ]


def test_an_event_to_an_endpoint_bound_here_is_queued_on_the_clock_even_after_a_remote_one() -> None:
    plane, clock, sent, _ = _plane()
    plane.event("b", Report("a.x", 1, 1))
    got: list[Report] = []
    ep = SimpleNamespace(handle=lambda m: Ready(m.target), on_report=got.append)
    plane.link.session.declare_queryable = lambda *a: _Pub("q", [])
    plane.link.session.declare_subscriber = lambda *a: _Pub("s", [])
    plane.bind("b", ep)  # b is bound here from now on
    plane.event("b", Report("a.x", 2, 1))
    assert len(sent) == 1 and got == []  # not put, not delivered during the reaction
    clock.run()
    assert got == [Report("a.x", 2, 1)]


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=120), REPORTS.map(lambda m: encode(m, NOW_US))), st.data())
def test_the_callback_delivers_exactly_what_the_control_plane_accepts(data: bytes, d: st.DataObject) -> None:
    plane, clock, _, got = _plane("hostB")
    rec = d.draw(st.sampled_from([data, _damaged(d, data)]))
    plane._event_callback("a.x")(
        SimpleNamespace(payload=SimpleNamespace(to_bytes=lambda: rec))
    )  # never raises
    clock.run()
    want = _general("a.x", rec)
    assert got == ([want[0]] if want is not None else [])
    if want is not None:
        assert plane.link.tick() > want[1]  # the clock followed the event's


def test_a_refused_event_is_logged_with_its_reason(caplog: pytest.LogCaptureFixture) -> None:
    plane, clock, _, got = _plane("hostB")
    cb = plane._event_callback("a.x")
    ahead = _far_ahead()
    bad = [b"{}", encode(Report("a.y", 1, 1), NOW_US), encode(Report("a.x", 1, 1), NOW_US, Op.REP),
           encode(Started("a.x"), NOW_US), encode(Report("a.x", 1, 1), ahead)]  # fmt: skip
    with caplog.at_level(logging.WARNING, logger="dca.dist"):
        for rec in bad:
            cb(SimpleNamespace(payload=SimpleNamespace(to_bytes=lambda rec=rec: rec)))
    clock.run()
    assert got == []
    reasons = [r.message for r in caplog.records]
    assert len(reasons) == 5 and all("refused an event from a.x to b" in m for m in reasons)
    assert "about a.y on a.x's key" in reasons[1] and "ahead of this host's clock" in reasons[4]


# ------------------------------------------------------------ the node's redaction and the clock


def _redact(text: str) -> str:
    return text.replace("s3cret", "***")


def test_a_report_is_redacted_field_by_field_and_sent_as_it_is_without_a_secret() -> None:
    msg = Report("main.c", 2, 0, value='"s3cret"', reason="token s3cret refused", walk=3)
    assert _cleaned_report(msg, _redact) == Report("main.c", 2, 0, '"***"', "token *** refused", 3)
    plain = Report("main.c", 1, 1, '{"x": 1}', "fine")
    assert _cleaned_report(plain, _redact) is plain


def test_a_node_sends_its_events_and_reports_redacted() -> None:
    t = object.__new__(RedactingTransport)  # only event()/report(): no session
    seen: list[tuple[str, str, Report]] = []
    t.control = SimpleNamespace(  # type: ignore[assignment]
        event=lambda target, m: seen.append(("event", target, m)),
        report=lambda target, m: seen.append(("report", target, m)),
    )
    plain = Report("a.x", 1, 1, value='"s3cret"')
    t.event("b", plain)  # a node with nothing to redact sends the very message
    assert seen == [("event", "b", plain)] and seen[0][2] is plain
    seen.clear()
    t.redact = _redact  # type: ignore[method-assign]
    t.event("b", Report("a.x", 1, 1, value='"s3cret"'))
    t.report("b", Report("a", 1, 0, reason="s3cret"))
    assert seen == [
        ("event", "b", Report("a.x", 1, 1, value='"***"')),
        ("report", "b", Report("a", 1, 0, reason="***")),
    ]


def test_a_redacted_endpoint_redacts_its_replies_and_takes_reports_as_they_are() -> None:
    got: list[Report] = []
    inner = SimpleNamespace(handle=lambda m: Ready(m.target, 0, "no s3cret"), on_report=got.append)
    t = SimpleNamespace(redact=_redact)
    ep = _RedactedEndpoint(inner, t)  # type: ignore[arg-type]
    assert ep.handle(Stop("b")) == Ready("b", 0, "no ***")
    ep.on_report(Report("a.x", 1, 1, value='"s3cret"'))  # incoming: the supervisor's own business
    assert got == [Report("a.x", 1, 1, value='"s3cret"')]


def test_the_hybrid_clock_follows_real_time_and_what_it_has_seen_from_every_thread() -> None:
    link = Link(None, "s", "n", SimClock(), 1.0, Placement("h", "h", {}, {}))  # type: ignore[arg-type]
    first = link.tick()
    assert first >= NOW_US
    assert link.tick(first + 10**9) == first + 10**9 + 1  # a message from a clock ahead
    assert link.tick() == first + 10**9 + 2  # strictly increasing, even behind real time
    out: list[int] = []

    def many() -> None:
        out.extend(link.tick() for _ in range(2000))

    threads = [threading.Thread(target=many) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(set(out)) == len(out) == 8000  # no value given twice
