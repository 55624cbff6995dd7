"""Lock-step simulated time across hosts: a time master ticks, every member acknowledges.

A distributed run whose world is simulated (the door example's physics on one host) must
not run its controllers on the wall clock: the simulation and the controllers would
drift apart, and every law that integrates over its period would be wrong. With
``[time] source = "lockstep"`` in the deployment file, every node and the runner follow
the ticks of one *time master* (the simulation) instead. Keys (``S``: the system):

=====================================  =========  ============================================
key                                    kind       what
=====================================  =========  ============================================
``dca/S/time/tick``                    put        by the master: ``{"n", "t"}`` (tick ``n`` is at
                                                  simulated time ``t`` s), or with ``"error"``
``dca/S/time/ack/H/<run>/<node>``      put        by a member on host ``H``: ``{"n", "go"}``
``dca/S/time/member/H/<run>/<node>``   token      the member is there (the master waits for it)
=====================================  =========  ============================================

Contract:

* :class:`LockstepClock` is a :class:`~dcagen.runtime.clock.Clock` whose ``now()`` is
  simulated time. Callbacks due at or before the latest tick's ``t`` run in time order
  (``now()`` jumps to each one's time, as in a :class:`~dcagen.runtime.SimClock`); when
  none is left it acknowledges the tick and waits for the next one. Callbacks posted from
  other threads are due at once and run while it waits (requests, events, data).
* :class:`TimeMaster` publishes tick ``n + 1`` only when every member whose token is up
  has acknowledged tick ``n`` and time has been released (a member acknowledged with
  ``go``: the runner, at its run signal). Before that, and whenever no member is left,
  time stands still. A member that has not acknowledged within ``member_timeout`` wall
  seconds is a clear failure: :attr:`TimeMaster.failure` names it and the master's last
  tick carries the message, which every member's clock records (:attr:`LockstepClock.failure`)
  before it halts. A member that hears no tick at all for ``stall_timeout`` (the master
  repeats its tick while it waits) fails likewise.

Values put on the data keys between ticks may reach another host after it acknowledged:
a sample crossing hosts is seen one tick later (a zero-order hold of one tick per hop).

On the wall clock (the default) a node follows a :class:`NodeClock`. Both clocks, and the
master, sleep on a :class:`Bell`, which the thread of a Zenoh callback that posts work
rings (an event hop crosses this handoff once; most of what it costs is the operating
system waking the clock's thread).
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import zenoh

from dcagen.runtime.clock import Clock, Doorbell, WallClock

#: how often (wall s) the master repeats its current tick while it waits
REPEAT_S = 0.2
#: the ``[time] source`` values
SOURCES = ("wall", "lockstep")


class TimeError(RuntimeError):
    """Lock-step time cannot go on (the message says who is missing)."""


@dataclass(frozen=True)
class TimeConfig:
    """The ``[time]`` table of a deployment file."""

    source: str = "wall"  #: ``"wall"`` (the default) or ``"lockstep"``
    tick_s: float = 0.02  #: simulated seconds per tick
    member_timeout_s: float = 30.0  #: wall s the master waits for one member's acknowledgement

    @property
    def lockstep(self) -> bool:
        return self.source == "lockstep"


def time_config(doc: Any, where: str) -> TimeConfig:
    """The ``[time]`` table ``doc`` (``{}`` when absent); ``ValueError`` naming ``where``."""
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: [time] must be a table")
    source = doc.get("source", "wall")
    if source not in SOURCES:
        raise ValueError(f'{where}: [time] source = {source!r}: use "wall" or "lockstep"')
    tick = doc.get("tick_ms", 20)
    if not isinstance(tick, int | float) or isinstance(tick, bool) or not 0.1 <= tick <= 1000:
        raise ValueError(f"{where}: [time] tick_ms = {tick!r}: give milliseconds between 0.1 and 1000")
    timeout = doc.get("member_timeout_s", 30.0)
    if not isinstance(timeout, int | float) or isinstance(timeout, bool) or not 0.1 <= timeout <= 3600:
        raise ValueError(f"{where}: [time] member_timeout_s = {timeout!r}: give seconds between 0.1 and 3600")
    return TimeConfig(str(source), float(tick) / 1000.0, float(timeout))


#: what the clocks and the master sleep on and Zenoh's callbacks ring (an eventfd: see
#: :class:`~dcagen.runtime.clock.Doorbell` for why not a lock or a queue)
Bell = Doorbell


class NodeClock(WallClock):
    """The wall clock of a node or the runner of a distributed run: a
    ``WallClock(keep_alive=True)`` (its thread sleeps on a :class:`Doorbell`)."""

    def __init__(self) -> None:
        super().__init__(keep_alive=True)


def make_clock(
    timing: TimeConfig, session: zenoh.Session, system: str, member: str, *, connect_timeout: float = 10.0
) -> Clock:
    """The clock a process of a run follows: the wall clock, or lock-step time (connected:
    :class:`TimeError` when no master ticks). ``member`` is ``"<host>/<run>/<node>"``."""
    if not timing.lockstep:
        return NodeClock()
    clock = LockstepClock(session, system, member)
    try:
        clock.connect(connect_timeout)
    except TimeError:
        clock.close()
        raise
    return clock


def _keys(system: str) -> tuple[str, str, str]:
    base = f"dca/{system}/time"
    return f"{base}/tick", f"{base}/ack", f"{base}/member"


class LockstepClock(Clock):
    """Simulated time that follows the master's ticks (see the module docs).

    ``member`` is ``"<host>/<run>/<node>"``: the key chunks of this member's token and
    acknowledgements. :meth:`connect` waits for the first tick; :meth:`release` lets
    time run (the runner calls it at its run signal)."""

    def __init__(
        self, session: zenoh.Session, system: str, member: str, *, stall_timeout: float = 30.0
    ) -> None:
        super().__init__()
        tick_key, ack_key, member_key = _keys(system)
        self.member = member
        self.stall_timeout = stall_timeout
        self.failure: str | None = None
        self._now = 0.0
        self._tick_n = -1  # the latest tick (n, t) heard
        self._tick_t = 0.0
        self._acked = -2  # the tick this clock acknowledged last
        self._heard = time.monotonic()
        self._go = False
        self._bell = Bell()
        self._state = threading.Lock()
        self._ack = session.declare_publisher(f"{ack_key}/{member}")
        self._sub = session.declare_subscriber(tick_key, self._on_tick)
        self._token = session.liveliness().declare_token(f"{member_key}/{member}")

    # ------------------------------------------------------------ from the master
    def _on_tick(self, sample: zenoh.Sample) -> None:
        try:
            msg = json.loads(sample.payload.to_bytes())
            n, t = msg["n"], msg["t"]
            if not isinstance(n, int) or isinstance(n, bool) or not isinstance(t, int | float):
                return
            if not math.isfinite(float(t)) or t < 0:
                return
            error = msg.get("error")
        except (ValueError, TypeError, KeyError):
            return  # not a tick: ignored (the ACL lets only the master's host put here)
        with self._state:
            self._heard = time.monotonic()
            if isinstance(error, str) and self.failure is None:
                self.failure = f"lock-step time stopped: {error}"
            if n > self._tick_n:
                self._tick_n, self._tick_t = n, float(t)
            elif n == self._tick_n and self._acked == n:
                self._acked = n - 1  # the master repeats the tick: say it again
        self._bell.ring()

    def connect(self, timeout: float = 10.0) -> None:
        """Wait for the master's first tick; :class:`TimeError` if none comes."""
        deadline = time.monotonic() + timeout
        while self._tick_n < 0:
            if time.monotonic() > deadline:
                raise TimeError(
                    f"no tick of lock-step time within {timeout:g} s: the time master (the "
                    f"simulation, e.g. the world service) is not running"
                )
            self._bell.wait(0.05)
        self._now = self._tick_t

    def release(self) -> None:
        """Let time run (sent with every acknowledgement from now on)."""
        self._go = True
        with self._state:
            self._acked = min(self._acked, self._tick_n - 1)
        self._wake()

    def close(self) -> None:
        for d in (self._token, self._sub, self._ack):
            d.undeclare()

    # ------------------------------------------------------------ the Clock hooks
    def now(self) -> float:
        return self._now

    def _wake(self) -> None:
        self._bell.ring()

    def _next_tick(self) -> bool:
        """Nothing is due before the next tick: acknowledge this one and wait (a little) for
        the next; True when time moved on."""
        if self.failure is not None:
            self._halted = True
            return False
        with self._state:
            n, t = self._tick_n, self._tick_t
            due = self._acked < n
            if due:
                self._acked = n
        # Everything due up to tick n has run: time is at t (never beyond it before the
        # next tick, so callbacks due between two ticks run at their own times).
        self._now = max(self._now, t)
        if due:
            self._ack.put(json.dumps({"n": n, "go": self._go}).encode())
        self._bell.wait(0.05)
        if time.monotonic() - self._heard > self.stall_timeout:
            self.failure = f"no tick of lock-step time for {self.stall_timeout:g} s: the time master is gone"
            self._halted = True
            return False
        with self._state:
            return self._tick_t > self._now

    def _wait_until(self, when: float) -> bool:
        if when <= self._tick_t:
            self._now = max(self._now, when)
            return True
        self._next_tick()
        return False  # re-read the queue: something may have been posted meanwhile

    def _advance(self, when: float) -> bool:
        if when <= self._tick_t:
            self._now = max(self._now, when)
            return True
        self._next_tick()
        return self._halted

    def _idle_wait(self, until: float | None) -> bool:
        if until is not None and self._now >= until:
            return False
        self._next_tick()
        return not self._halted


class TimeMaster:
    """The simulation's side (see the module docs): who is there, who has acknowledged."""

    def __init__(self, session: zenoh.Session, system: str, *, member_timeout: float = 30.0) -> None:
        tick_key, ack_key, member_key = _keys(system)
        self.member_timeout = member_timeout
        self.failure: str | None = None
        self.n = -1
        self.t = 0.0
        self._ack_prefix = ack_key + "/"
        self._member_prefix = member_key + "/"
        self._members: set[str] = set()
        self._acks: dict[str, int] = {}
        self._go = False
        self._lock = threading.Lock()
        self._bell = Bell()
        self._published = time.monotonic()
        self._repeated = self._published
        self._tick = session.declare_publisher(tick_key)
        self._decls = [
            session.declare_subscriber(f"{ack_key}/**", self._on_ack),
            session.liveliness().declare_subscriber(f"{member_key}/**", self._on_member, history=True),
        ]

    def _on_ack(self, sample: zenoh.Sample) -> None:
        who = str(sample.key_expr).removeprefix(self._ack_prefix)
        try:
            msg = json.loads(sample.payload.to_bytes())
            n, go = msg["n"], msg.get("go", False)
        except (ValueError, TypeError, KeyError):
            return
        if not isinstance(n, int) or isinstance(n, bool):
            return
        with self._lock:
            self._acks[who] = max(n, self._acks.get(who, -1))
            self._go = self._go or go is True
        self._bell.ring()

    def _on_member(self, sample: zenoh.Sample) -> None:
        who = str(sample.key_expr).removeprefix(self._member_prefix)
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._members.add(who)
            else:
                self._members.discard(who)
                self._acks.pop(who, None)
                if not self._members:
                    self._go = False  # every member left: time stands still until the next run
        self._bell.ring()

    @property
    def members(self) -> list[str]:
        with self._lock:
            return sorted(self._members)

    @property
    def running(self) -> bool:
        """Whether time has been released and someone follows it."""
        with self._lock:
            return self._go and bool(self._members)

    def publish(self, n: int, t: float) -> None:
        """Tick ``n`` is at simulated time ``t``."""
        self.n, self.t = n, t
        self._published = self._repeated = time.monotonic()
        self._tick.put(json.dumps({"n": n, "t": t}).encode())

    def wake(self) -> None:
        """Make a waiting :meth:`wait` return (work for the master's thread has come)."""
        self._bell.ring()

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` for every member to acknowledge the current tick; True when
        they have and time runs (then the master steps and publishes the next tick)."""
        if self._ready():
            return True
        self._bell.wait(timeout)
        if self._ready():
            return True
        now = time.monotonic()
        if now - self._repeated > REPEAT_S:
            self._repeated = now
            late = self._late()
            if not late or not self.running:
                self._published = now  # the wait for a stuck member counts only while time runs
            if late and now - self._published > self.member_timeout and self.failure is None:
                self.failure = (
                    f"tick {self.n} (t = {self.t:.3f} s) not acknowledged within {self.member_timeout:g} s "
                    f"by {', '.join(late)}"
                )
                self._tick.put(json.dumps({"n": self.n, "t": self.t, "error": self.failure}).encode())
                return False
            # Repeat the tick: a member that joins hears where time is.
            self._tick.put(json.dumps({"n": self.n, "t": self.t}).encode())
        return False

    def _late(self) -> list[str]:
        with self._lock:
            return sorted(m for m in self._members if self._acks.get(m, -1) < self.n)

    def _ready(self) -> bool:
        with self._lock:
            if not (self._go and self._members):
                return False
            return all(self._acks.get(m, -1) >= self.n for m in self._members)

    def close(self) -> None:
        for d in self._decls:
            d.undeclare()
        self._tick.undeclare()
