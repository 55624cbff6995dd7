"""A memory limit for long explorations: ``--max-memory``.

:func:`memory_guard` watches the process's resident memory from a helper thread (every
:data:`PERIOD` seconds, from ``/proc/self/statm``, else the peak of ``getrusage``) and, once
it passes the limit, raises :class:`MemoryLimit` in the main thread (through a signal
handler, so the exploration stops between two bytecodes instead of being killed by the
kernel). Outside the main thread, or where signals are missing, the guard does nothing.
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
from types import FrameType

__all__ = ["PERIOD", "MemoryLimit", "memory_guard", "rss_bytes"]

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
