"""A memory limit for long explorations: ``--max-memory``.

:func:`memory_guard` watches the process's resident memory from a helper thread (every
:data:`PERIOD` seconds, from ``/proc/self/statm``, else the peak of ``getrusage``) and, once
it passes the limit, raises :class:`MemoryLimit` in the main thread (through a signal
handler, so the exploration stops between two bytecodes instead of being killed by the
kernel). Outside the main thread, or where signals are missing, the guard does nothing.

:func:`held_states` says how many states the exploration that the limit interrupted held
(for the message: which engine gave up, where, after how many states, at how much memory);
:func:`describe_stop` is that message for an exploration stopped by ``--max-states``.
"""

from __future__ import annotations

import os
import resource
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType, TracebackType

__all__ = ["PERIOD", "MemoryLimit", "describe_stop", "held_states", "memory_guard", "rss_bytes"]

PERIOD = 0.05


class MemoryLimit(Exception):
    """The resident memory passed ``limit`` bytes (``rss`` when it was seen)."""

    def __init__(self, limit: int, rss: int) -> None:
        super().__init__(f"memory limit of {limit >> 20:,} MiB reached ({rss >> 20:,} MiB resident)")
        self.limit, self.rss = limit, rss


def rss_bytes() -> int:
    """The resident memory of this process now (its peak where ``/proc`` is missing)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak if sys.platform == "darwin" else peak * 1024


def held_states(exc: BaseException) -> int | None:
    """The number of states the exploration interrupted by ``exc`` held: the longest
    ``states`` list among the locals of the frames it unwound (an explorer keeps its states
    in one; the native explorer, which has no Python frame, puts its count on the exception
    as ``states_held``), or ``None`` when none of them has one."""
    held = getattr(exc, "states_held", None)
    if isinstance(held, int):
        return held
    best: int | None = None
    tb: TracebackType | None = exc.__traceback__
    while tb is not None:
        for v in list(tb.tb_frame.f_locals.values()):
            states = getattr(v, "states", None) if not isinstance(v, type) else None
            if isinstance(states, list) and (best is None or len(states) > best):
                best = len(states)
        tb = tb.tb_next
    return best


def describe_stop(engine: str, where: str, max_states: int, states: int, transitions: int) -> str:
    """``the flat engine stopped exploring `main` at --max-states 100: 104 states, 103
    transitions, 45 MiB resident``."""
    return (
        f"the {engine} engine stopped exploring {where} at --max-states {max_states:,}: "
        f"{states:,} states, {transitions:,} transitions, {rss_bytes() >> 20:,} MiB resident"
    )


@contextmanager
def memory_guard(limit: int | None) -> Iterator[None]:
    """Raise :class:`MemoryLimit` in the body once resident memory passes ``limit`` bytes."""
    usable = (
        limit is not None
        and threading.current_thread() is threading.main_thread()
        and hasattr(signal, "SIGUSR1")
    )
    if not usable or limit is None:
        yield
        return
    seen: list[int] = []
    done = threading.Event()

    def handler(_sig: int, _frame: FrameType | None) -> None:
        if not done.is_set():
            raise MemoryLimit(limit, seen[-1] if seen else rss_bytes())

    def watch() -> None:
        while not done.wait(PERIOD):
            rss = rss_bytes()
            if rss > limit:
                seen.append(rss)
                os.kill(os.getpid(), signal.SIGUSR1)
                return

    old = signal.signal(signal.SIGUSR1, handler)
    t = threading.Thread(target=watch, daemon=True, name="memory-guard")
    t.start()
    try:
        yield
    finally:
        done.set()
        t.join()
        # a signal sent just before ``done`` was set is delivered (and ignored) here
        time.sleep(0)
        signal.signal(signal.SIGUSR1, old)
