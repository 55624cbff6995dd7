"""Events that a supervisor's node runs on the Zenoh thread that received them
(:meth:`WallClock.run_or_post`; ``ZenohTransport(inline_events=True)`` and its
:class:`InlineEventsPlane`): at once when the clock is idle, never beside one of its
callbacks, never before what is due; an exception still ends :meth:`WallClock.run`; a node
that binds a controller cannot have them. The distributed runs of test_dist_loopback.py and
test_dist_faults.py run every supervisor's node this way (the default placement); the node
stats say which nodes did."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import SimpleNamespace
from typing import Any

import pytest

from dcagen.dist.acl import Placement
from dcagen.dist.control import ControlPlane
from dcagen.dist.link import Link
from dcagen.dist.wire import encode
from dcagen.dist.zenoh_transport import InlineEventsPlane, ZenohTransport
from dcagen.runtime.clock import WallClock
from dcagen.runtime.messages import Ready, Report

#: a wait this long ends only if what it waits for happened (the tests' own timeout is longer)
LONG = 5.0


@contextmanager
def running(clock: WallClock, stop: Callable[[], bool] | None = None) -> Iterator[None]:
    """``clock.run()`` on a thread of its own while the block runs (halted after it, and it
    must not have raised)."""
    raised: list[BaseException] = []
    up = threading.Event()
    clock.post(up.set)

    def body() -> None:
        try:
            clock.run(until=LONG * 4, stop=stop)
        except BaseException as e:  # the test looks at it
            raised.append(e)

    th = threading.Thread(target=body, daemon=True)
    th.start()
    assert up.wait(LONG)
    try:
        yield
    finally:
        clock.halt()
        th.join(LONG)
        assert not th.is_alive()
        assert not raised, raised


def test_an_idle_clock_lets_the_caller_run_it_at_once() -> None:
    clock = WallClock(keep_alive=True)
    ran: list[int] = []
    with running(clock):
        clock.run_or_post(lambda: ran.append(threading.get_ident()))
        assert ran == [threading.get_ident()]  # already run, here
    assert clock.ran_at_once == 1


def test_before_and_after_run_it_is_posted() -> None:
    clock = WallClock()
    ran: list[str] = []
    clock.run_or_post(lambda: ran.append("posted"))
    assert ran == []  # nobody runs the clock: queued for run()
    clock.run()
    assert ran == ["posted"] and clock.ran_at_once == 0


def test_what_comes_during_a_callback_waits_for_its_end_on_the_clocks_thread() -> None:
    clock = WallClock(keep_alive=True)
    inside, gate = threading.Event(), threading.Event()
    order: list[tuple[str, int]] = []

    def long_callback() -> None:
        order.append(("callback", threading.get_ident()))
        inside.set()
        assert gate.wait(LONG)

    with running(clock):
        clock.post(long_callback)
        assert inside.wait(LONG)
        clock.run_or_post(lambda: order.append(("event", threading.get_ident())))
        assert [w for w, _ in order] == ["callback"]  # not run beside it
        gate.set()
        done = threading.Event()
        clock.post(done.set)
        assert done.wait(LONG)
    clock_thread = order[0][1]
    assert order == [("callback", clock_thread), ("event", clock_thread)]
    assert clock.ran_at_once == 0


def test_what_is_due_is_not_overtaken() -> None:
    """The clock's thread is held in its ``stop`` test (outside any callback) while a callback
    is due: an event handed over then runs after it, on the clock's thread."""
    clock = WallClock(keep_alive=True)
    hold, held = threading.Event(), threading.Event()
    order: list[str] = []

    def stop() -> bool:
        if hold.is_set():
            held.set()
            hold.clear()
            assert release.wait(LONG)
        return False

    release = threading.Event()
    with running(clock, stop=stop):
        hold.set()
        clock.post(lambda: None)  # wakes the clock's thread into stop(), where it is held
        assert held.wait(LONG)
        clock.post(lambda: order.append("due"))
        clock.run_or_post(lambda: order.append("event"))
        assert order == []
        release.set()
        done = threading.Event()
        clock.post(done.set)
        assert done.wait(LONG)
    assert order == ["due", "event"] and clock.ran_at_once == 0


def test_nothing_is_nested_in_what_runs_at_once() -> None:
    clock = WallClock(keep_alive=True)
    order: list[str] = []

    def event() -> None:
        order.append("event")
        clock.run_or_post(lambda: order.append("nested"))  # queued: this one holds the turn
        order.append("event ends")

    with running(clock):
        clock.run_or_post(event)
        done = threading.Event()
        clock.post(done.set)
        assert done.wait(LONG)
    assert order == ["event", "event ends", "nested"]


def test_an_exception_is_raised_by_run_as_if_it_had_run_there() -> None:
    clock = WallClock(keep_alive=True)

    def broken() -> None:
        raise RuntimeError("a broken reaction")

    raised: list[BaseException] = []
    th = threading.Thread(target=lambda: _run_catching(clock, raised), daemon=True)
    up = threading.Event()
    clock.post(up.set)
    th.start()
    assert up.wait(LONG)
    clock.run_or_post(broken)  # raises nothing here
    th.join(LONG)
    assert not th.is_alive()  # run() ended with it
    assert len(raised) == 1 and str(raised[0]) == "a broken reaction"


def _run_catching(clock: WallClock, into: list[BaseException]) -> None:
    try:
        clock.run(until=LONG * 4)
    except RuntimeError as e:
        into.append(e)


def test_run_returns_only_when_what_runs_at_once_has_ended() -> None:
    clock = WallClock(keep_alive=True)
    inside, gate = threading.Event(), threading.Event()
    ended = threading.Event()

    def event() -> None:
        inside.set()
        assert gate.wait(LONG)

    def body() -> None:
        clock.run(until=LONG * 4)
        ended.set()

    up = threading.Event()
    clock.post(up.set)
    th = threading.Thread(target=body, daemon=True)
    th.start()
    assert up.wait(LONG)
    worker = threading.Thread(target=clock.run_or_post, args=(event,), daemon=True)
    worker.start()
    assert inside.wait(LONG)
    clock.halt()
    assert not ended.wait(0.2)  # halted, but the event still runs
    gate.set()
    assert ended.wait(LONG)
    worker.join(LONG)


# ------------------------------------------------------------ the control plane and the transport


def _plane(clock: WallClock) -> tuple[ControlPlane, list[tuple[Report, int]]]:
    """hostB's control plane with supervisor ``b`` bound, events handed over at once."""
    hosts = {"": "hostA", "a": "hostA", "a.x": "hostA", "b": "hostB"}
    parents = {"a": "", "a.x": "b", "b": ""}
    link = Link(None, "s", "b", clock, 1.0, Placement("hostB", "hostA", hosts, parents))  # type: ignore[arg-type]
    groups = frozenset({"a", "b"})
    plane = InlineEventsPlane(link, clock, parents=parents, groups=groups, trace=lambda *a, **k: None)
    got: list[tuple[Report, int]] = []
    sup = SimpleNamespace(
        handle=lambda m: Ready(m.target), on_report=lambda r: got.append((r, threading.get_ident()))
    )
    plane._endpoints["b"] = sup  # what bind() records, without declaring on a session
    return plane, got


def _sample(data: bytes) -> Any:
    return SimpleNamespace(payload=SimpleNamespace(to_bytes=lambda: data))


def test_a_checked_event_reaches_an_idle_supervisor_on_the_receiving_thread() -> None:
    clock = WallClock(keep_alive=True)
    plane, got = _plane(clock)
    cb = plane._event_callback("a.x")
    lc = plane.link.tick() + 1_000
    with running(clock):
        cb(_sample(encode(Report("a.x", 3, 1), lc)))
        cb(_sample(encode(Report("a.y", 3, 1), lc)))  # about another child: refused
        cb(_sample(b"\xdc\x01garbage"))  # refused
    assert got == [(Report("a.x", 3, 1), threading.get_ident())]
    assert plane.link.tick() > lc  # the clock followed the event's


def test_a_node_that_lets_supervisors_react_on_zenohs_threads_binds_no_controller() -> None:
    t = object.__new__(ZenohTransport)  # only bind's test: no session
    t.node, t.local, t.groups, t.inline_events = "n", frozenset({"b", "b.c"}), frozenset({"b"}), True
    with pytest.raises(ValueError, match=r"b\.c is no supervisor.*without inline_events"):
        t.bind("b.c", SimpleNamespace())
