"""Clocks: the event loop of an embedded run.

A clock owns time and a queue of callbacks. :class:`SimClock` is deterministic
simulated time: ``now()`` jumps to the next due callback, ties run in the order they
were scheduled, nothing depends on the machine. :class:`WallClock` runs the same queue
against ``time.monotonic()``, sleeping until the next deadline on a :class:`Doorbell`;
:meth:`Clock.post` is safe to call from other threads (a controller's worker thread calling
``done()``) and wakes it.

Callbacks never nest: each runs to completion before the next starts, which is what
gives the embedded runtime the run-to-completion reactions of §4.
"""

from __future__ import annotations

import heapq
import os
import select
import threading
import time
import weakref
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass(order=True, slots=True)
class TimerHandle:
    """A scheduled callback; :meth:`cancel` it to stop it from running."""

    when: float
    seq: int
    fn: Callable[[], None] = field(compare=False)
    cancelled: bool = field(default=False, compare=False)

    def cancel(self) -> None:
        self.cancelled = True


class Clock(ABC):
    """Time plus a queue of callbacks. Subclasses say how time advances."""

    def __init__(self) -> None:
        # (when, seq, handle): tuples compare in C, and seq is unique, so handles are
        # never compared (a periodic controller schedules one entry per calc).
        self._heap: list[tuple[float, int, TimerHandle]] = []
        self._seq = 0
        self._lock = threading.Lock()
        self._halted = False

    @abstractmethod
    def now(self) -> float:
        """Seconds since the clock started."""

    def call_at(self, when: float, fn: Callable[[], None]) -> TimerHandle:
        with self._lock:
            self._seq += 1
            h = TimerHandle(when, self._seq, fn)
            heapq.heappush(self._heap, (when, self._seq, h))
        self._wake()
        return h

    def call_later(self, delay: float, fn: Callable[[], None]) -> TimerHandle:
        if delay < 0:
            raise ValueError(f"delay must be >= 0, got {delay}")
        return self.call_at(self.now() + delay, fn)

    def post(self, fn: Callable[[], None]) -> TimerHandle:
        """Run ``fn`` as soon as the current callback has finished (thread-safe)."""
        return self.call_at(self.now(), fn)

    def halt(self) -> None:
        """Make :meth:`run` return after the current callback."""
        self._halted = True
        self._wake()

    @property
    def pending(self) -> int:
        return sum(1 for _, _, h in self._heap if not h.cancelled)

    def run(self, until: float | None = None, stop: Callable[[], bool] | None = None) -> None:
        """Run callbacks in time order until ``stop()`` holds, the clock is halted, time
        would pass ``until``, or nothing is left to run."""
        self._halted = False
        heap, lock = self._heap, self._lock
        while not self._halted and not (stop is not None and stop()):
            with lock:
                while heap and heap[0][2].cancelled:
                    heapq.heappop(heap)
                entry = heap[0] if heap else None
            if entry is None:
                if not self._idle_wait(until):
                    return
                continue
            when, _, head = entry
            if until is not None and when > until:
                if self._advance(until):
                    return
                continue
            if not self._wait_until(when):
                continue  # woken early: something new may be due sooner
            with lock:
                if not heap or heap[0] is not entry:
                    continue
                heapq.heappop(heap)
            if not head.cancelled:
                head.fn()

    # -- how time passes (subclass hooks)
    @abstractmethod
    def _wait_until(self, when: float) -> bool:
        """Let time reach ``when``; False if woken before it did."""

    @abstractmethod
    def _advance(self, when: float) -> bool:
        """Let time reach ``when`` with nothing due before it; False if woken before it did."""

    def _idle_wait(self, until: float | None) -> bool:
        """Nothing is queued: wait for something (True) or give up (False)."""
        return False

    def _wake(self) -> None:
        return


class SimClock(Clock):
    """Deterministic simulated time, starting at ``start``."""

    def __init__(self, start: float = 0.0) -> None:
        super().__init__()
        self._now = start

    def now(self) -> float:
        return self._now

    def call_at(self, when: float, fn: Callable[[], None]) -> TimerHandle:
        # Clock.call_at without the wake-up hook (nothing sleeps on simulated time): every
        # periodic calc of a simulation schedules its next one here.
        with self._lock:
            self._seq += 1
            h = TimerHandle(when, self._seq, fn)
            heapq.heappush(self._heap, (when, self._seq, h))
        return h

    def run(self, until: float | None = None, stop: Callable[[], bool] | None = None) -> None:
        """:meth:`Clock.run` for time that jumps: waiting never blocks and is never woken
        early, so a due callback is taken in the same locked step that finds it (this loop
        runs every callback of a simulation; the hooks below give the same behaviour)."""
        self._halted = False
        heap, lock, pop = self._heap, self._lock, heapq.heappop
        while not self._halted and not (stop is not None and stop()):
            with lock:
                while heap and heap[0][2].cancelled:
                    pop(heap)
                if not heap:
                    return
                when = heap[0][0]
                if until is not None and when > until:
                    self._now = max(self._now, until)
                    return
                head = pop(heap)[2]
            if when > self._now:
                self._now = when
            if not head.cancelled:
                head.fn()

    def idle_until(self, until: float) -> bool:
        """Whether nothing is due at or before ``until``; if so, time moves to ``until`` as
        :meth:`run` (``until``) would move it, and nothing runs.

        For a loop that steps the clock finer than its callbacks come (a simulation's
        physics steps): ``if not clock.idle_until(t): clock.run(until=t, stop=...)`` does
        what ``clock.run(until=t, stop=...)`` alone does when ``stop()`` is false, without
        :meth:`run`'s per-call work on the steps with nothing due. False (and nothing
        changed) when something is due, or when the next entry is cancelled (:meth:`run`
        drops it and looks at the next)."""
        with self._lock:
            heap = self._heap
            if not heap:
                return True  # run() returns at once: nothing to run, time stays
            when, _, head = heap[0]
            if when <= until or head.cancelled:
                return False
            if until > self._now:
                self._now = until
            return True

    def _wait_until(self, when: float) -> bool:
        self._now = max(self._now, when)
        return True

    def _advance(self, when: float) -> bool:
        self._now = max(self._now, when)
        return True


class Doorbell:
    """What a clock's thread sleeps on and any thread rings: a kernel counter (Linux
    ``eventfd``; a pipe elsewhere) polled with ``select``.

    Why not ``threading.Event`` or a ``queue.SimpleQueue``: the thread that rings holds the
    GIL, so a sleeper woken on a lock or semaphore wakes up only to wait for the GIL, a
    second wake-up; the ring's ``write`` lets the GIL go while the kernel wakes the sleeper,
    which takes it (a handoff between two Python threads on a loaded 2-core machine: about
    40 µs on a semaphore, 15-20 µs on an eventfd).

    Contract: a ring counts whether it comes before or during :meth:`wait`; :meth:`wait`
    returns once rung or after ``timeout`` s, and uses up every ring so far; one waiter at a
    time, any number of ringers. A ring while the bell is already rung and not yet waited on
    costs no system call (a clock's thread that schedules its own timers rings it often).
    The descriptors are closed when the bell is collected."""

    #: ``select`` takes descriptors below this; ``poll`` (millisecond timeouts) the others
    _SELECT_LIMIT = 1024

    def __init__(self) -> None:
        if hasattr(os, "eventfd"):
            fd = os.eventfd(0, os.EFD_NONBLOCK | os.EFD_CLOEXEC)
            self._rfd, self._wfd = fd, fd
            weakref.finalize(self, os.close, fd)
        else:  # pragma: no cover - not Linux
            self._rfd, self._wfd = os.pipe()
            for fd in (self._rfd, self._wfd):
                os.set_blocking(fd, False)
                weakref.finalize(self, os.close, fd)
        #: rung and not yet drained: a ring may skip its write (the counter is not 0)
        self._rung = False

    def ring(self) -> None:
        if self._rung:
            return
        self._rung = True
        try:
            os.write(self._wfd, b"\x01\x00\x00\x00\x00\x00\x00\x00")  # eventfd: +1; a pipe: a byte
        except BlockingIOError:  # pragma: no cover - a full pipe is rung already
            pass

    def wait(self, timeout: float) -> None:
        """Return once rung (at once if rung since the last wait) or after ``timeout`` s."""
        if timeout > 0 and not self._rung:
            fd = self._rfd
            if fd < self._SELECT_LIMIT:
                select.select((fd,), (), (), timeout)
            else:  # pragma: no cover - a process with over a thousand files open
                p = select.poll()
                p.register(fd, select.POLLIN)
                p.poll(timeout * 1000.0)
        elif not self._rung:
            return  # nothing to use up: no system call
        try:
            os.read(self._rfd, 4096)
        except BlockingIOError:
            pass
        # After the read: a ring between the read and here leaves the counter set and the
        # flag clear, so the next wait returns at once (spurious, never a lost ring).
        self._rung = False


class WallClock(Clock):
    """Real time (``time.monotonic`` from the moment it was made).

    ``keep_alive=True`` makes :meth:`run` wait for callbacks posted from other threads
    when the queue is empty (until ``until``); otherwise an empty queue ends the run.
    Its thread sleeps on a :class:`Doorbell`, which :meth:`Clock.post` rings.

    The turn: while :meth:`run` runs, every callback holds the clock's *turn* (a lock), and
    so does work that another thread runs at once with :meth:`run_or_post`; two of them
    never overlap, and :meth:`run` returns only when none runs.
    """

    def __init__(self, keep_alive: bool = False) -> None:
        super().__init__()
        self._t0 = time.monotonic()
        self._door = Doorbell()
        self._keep_alive = keep_alive
        self._runner: int | None = None  #: the thread in :meth:`run`
        self._sleeping = False  #: it waits on the doorbell
        #: held by whatever runs a callback (see the class docs); a plain lock: work that a
        #: callback hands over with run_or_post, on any thread, is queued, never nested
        self._turn = threading.Lock()
        self.ran_at_once = 0  #: callbacks run_or_post ran on the calling thread (for tests and benchmarks)

    def now(self) -> float:
        return time.monotonic() - self._t0

    def post(self, fn: Callable[[], None]) -> TimerHandle:
        # Clock.call_at, inlined: every event a Zenoh callback hands to a node comes this
        # way, on the hop's path (a few calls fewer on a thread that has just woken).
        when = time.monotonic() - self._t0
        with self._lock:
            self._seq += 1
            h = TimerHandle(when, self._seq, fn)
            heapq.heappush(self._heap, (when, self._seq, h))
        if self._sleeping or threading.get_ident() != self._runner:
            self._door.ring()
        return h

    def run_or_post(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` at once on the calling thread if :meth:`run` is running, no callback
        holds the turn and none is due; else :meth:`post` it (thread-safe).

        For a caller that hands over work which may run on any thread (a distributed node's
        events to its supervisors, :mod:`dcagen.dist.control`): what runs here is ordered
        with the clock's callbacks exactly as a post would be (nothing due is overtaken, a
        callback in progress is never interleaved), one wake-up of the clock's thread
        sooner. An exception ``fn`` raises is raised by :meth:`run`, as if ``fn`` had run
        there. Afterwards the clock's thread is rung, so that it re-reads its ``stop``
        condition (``fn`` may have changed it)."""
        if self._runner is None or self._halted or not self._turn.acquire(blocking=False):
            self.post(fn)
            return
        try:
            with self._lock:
                heap = self._heap
                due = bool(heap) and heap[0][0] <= self.now()
            if due:
                self.post(fn)  # after what is due, by the clock's thread
                return
            self.ran_at_once += 1
            try:
                fn()
            except BaseException as e:  # raised again by run(), on the clock's thread
                err = e

                def again() -> None:
                    raise err

                self.post(again)
        finally:
            self._turn.release()
        self._door.ring()

    def run(self, until: float | None = None, stop: Callable[[], bool] | None = None) -> None:
        """:meth:`Clock.run` on real time, in one loop: a callback that is due is taken in
        the locked step that finds it, and the thread sleeps only when none is (what another
        thread posts runs a few steps after the wake-up, not after a second look at the
        queue). The order and the ends are :meth:`Clock.run`'s; each callback holds the turn."""
        self._runner = threading.get_ident()
        self._halted = False
        heap, lock, turn, pop, now = self._heap, self._lock, self._turn, heapq.heappop, self.now
        try:
            while not self._halted and not (stop is not None and stop()):
                head: TimerHandle | None = None
                with turn:
                    with lock:
                        while heap and heap[0][2].cancelled:
                            pop(heap)
                        when = heap[0][0] if heap else None
                        if when is not None and (until is None or when <= until) and when <= now():
                            head = pop(heap)[2]
                    if head is not None and not head.cancelled:
                        head.fn()
                if head is not None:
                    continue
                if when is None:
                    if not self._idle_wait(until):
                        return
                elif until is not None and when > until:
                    if self._advance(until):
                        return
                else:
                    self._sleep(when - now())  # woken early or not, the queue is read again
        finally:
            with turn:  # what another thread runs at once (run_or_post) ends before run does
                self._runner = None

    def _wake(self) -> None:
        # The clock's own thread, awake, re-reads the queue before it sleeps: no ring (a
        # system call) for the timers its callbacks schedule. Asleep, it is rung even by
        # itself: a signal handler that halts the clock runs on it, inside the wait.
        if self._sleeping or threading.get_ident() != self._runner:
            self._door.ring()

    def _sleep(self, delay: float) -> None:
        # A wake-up rung before the wait makes it return at once; the caller re-reads the queue.
        self._sleeping = True
        try:
            self._door.wait(delay)
        finally:
            self._sleeping = False

    def _wait_until(self, when: float) -> bool:
        self._sleep(when - self.now())
        return self.now() >= when

    def _advance(self, when: float) -> bool:
        if not self._halted:
            self._sleep(when - self.now())
        return self.now() >= when

    def _idle_wait(self, until: float | None) -> bool:
        if not self._keep_alive:
            return False
        if until is not None and self.now() >= until:
            return False
        self._sleep(0.05 if until is None else max(0.0, min(0.05, until - self.now())))
        return True
