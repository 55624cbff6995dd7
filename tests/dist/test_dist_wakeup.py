"""The handoffs of an event hop: the clock's :class:`Doorbell` and the link's :class:`Inbox`.

A clock's thread sleeps on a doorbell that other threads ring (a Zenoh callback posting an
event); a waiting :meth:`Link.call` sleeps on the inbox that Zenoh's reply callbacks fill.
These tests check what each promises: no ring and no item is ever lost, whichever thread
rings and whenever; a wait without a ring ends at its timeout; order is kept.
"""

from __future__ import annotations

import gc
import os
import signal
import threading
import time

import pytest

from dcagen.dist.link import Inbox
from dcagen.runtime.clock import Doorbell, WallClock

#: a wait this long ends only if the ring reached it (the tests' own timeout is longer)
LONG = 5.0


def test_a_ring_before_the_wait_counts() -> None:
    bell = Doorbell()
    bell.ring()
    t0 = time.monotonic()
    bell.wait(LONG)
    assert time.monotonic() - t0 < LONG  # it did not sleep: the ring was kept


def test_a_wait_uses_up_every_ring_so_far() -> None:
    bell = Doorbell()
    for _ in range(3):
        bell.ring()
    bell.wait(LONG)
    t0 = time.monotonic()
    bell.wait(0.05)  # nothing rang since: this one times out
    assert time.monotonic() - t0 >= 0.04


def test_a_wait_of_zero_or_less_never_sleeps() -> None:
    bell = Doorbell()
    bell.wait(0.0)
    bell.wait(-1.0)
    bell.ring()
    bell.wait(0.0)  # uses the ring up
    t0 = time.monotonic()
    bell.wait(0.05)
    assert time.monotonic() - t0 >= 0.04


def test_a_ring_from_another_thread_wakes_the_sleeper() -> None:
    bell = Doorbell()
    woke: list[float] = []

    def sleeper() -> None:
        t0 = time.monotonic()
        bell.wait(LONG)
        woke.append(time.monotonic() - t0)

    th = threading.Thread(target=sleeper)
    th.start()
    time.sleep(0.05)  # it is asleep by now (if not, the ring counts before its wait)
    bell.ring()
    th.join(LONG + 1)
    assert woke and woke[0] < LONG


def test_no_ring_is_lost_under_many_ringers() -> None:
    """Four threads ring 300 times each, a little apart, every ring after queuing one item
    (so that the sleeper is often asleep when one comes); the sleeper
    takes items until it has them all, waiting only while more must come: a lost ring would
    leave it asleep with items queued until the wait times out."""
    bell = Doorbell()
    items: list[int] = []
    lock = threading.Lock()
    n, ringers = 300, 4

    def ringer(k: int) -> None:
        for i in range(n):
            with lock:
                items.append(k * n + i)
            bell.ring()
            time.sleep(0.0002)

    threads = [threading.Thread(target=ringer, args=(k,)) for k in range(ringers)]
    taken, timed_out = 0, 0
    for th in threads:
        th.start()
    while taken < n * ringers:
        with lock:
            got, items[:] = len(items), []
        taken += got
        if taken < n * ringers and not got:
            t0 = time.monotonic()
            bell.wait(LONG)
            timed_out += time.monotonic() - t0 >= LONG
    for th in threads:
        th.join()
    assert taken == n * ringers
    assert timed_out == 0


def test_the_descriptor_is_closed_with_the_bell() -> None:
    bell = Doorbell()
    fd = bell._rfd
    os.fstat(fd)
    del bell
    gc.collect()
    with pytest.raises(OSError):
        os.fstat(fd)


def test_a_wall_clock_runs_what_another_thread_posts() -> None:
    clock = WallClock(keep_alive=True)
    ran: list[str] = []

    def later() -> None:
        time.sleep(0.05)
        clock.post(lambda: ran.append("posted"))
        clock.post(clock.halt)

    threading.Thread(target=later).start()
    clock.call_later(0.01, lambda: ran.append("timer"))
    clock.run(until=LONG)
    assert ran == ["timer", "posted"]
    assert clock.now() < LONG  # halted by the post, not by the end of time


def test_the_inbox_keeps_order_and_times_out_empty() -> None:
    box = Inbox()
    assert box.get_nowait() is None
    t0 = time.monotonic()
    assert box.get(0.05) is None
    assert time.monotonic() - t0 >= 0.04
    for i in range(5):
        box.put(("run", i))
    assert [box.get(LONG) for _ in range(3)] == [("run", 0), ("run", 1), ("run", 2)]
    assert box.get_nowait() == ("run", 3)
    assert box.get(0.0) == ("run", 4)
    assert box.get(0.0) is None


def test_the_inbox_wakes_a_taker_waiting_for_another_thread() -> None:
    box = Inbox()
    got: list[tuple[object, ...] | None] = []
    th = threading.Thread(target=lambda: got.append(box.get(LONG)))
    th.start()
    time.sleep(0.05)
    t0 = time.monotonic()
    box.put(("reply", 1, b"x"))
    th.join(LONG + 1)
    assert got == [("reply", 1, b"x")]
    assert time.monotonic() - t0 < LONG


def test_what_the_clock_thread_schedules_for_itself_runs_without_a_ring() -> None:
    clock = WallClock()
    ran: list[int] = []

    def first() -> None:
        ran.append(1)
        clock.post(lambda: ran.append(2))  # from the clock's own thread, awake: no ring
        clock.call_later(0.02, lambda: ran.append(3))

    clock.post(first)
    clock.run()
    assert ran == [1, 2, 3]


def test_a_signal_handler_that_halts_the_sleeping_clock_wakes_it() -> None:
    """A node halts its clock from its SIGTERM handler, which runs on the clock's own
    thread inside its wait: that ring must not be skipped, or the clock would sleep on
    until its next deadline."""
    clock = WallClock(keep_alive=True)
    clock.call_later(LONG, lambda: None)  # the next deadline: far away
    old = signal.signal(signal.SIGALRM, lambda *_: clock.halt())
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.1)
        t0 = time.monotonic()
        clock.run()
        assert time.monotonic() - t0 < LONG  # halted, not run to the deadline
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
