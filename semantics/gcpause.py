"""Pausing the cyclic garbage collector during allocation-heavy phases.

Parsing, elaboration, exploration and the checks build large, long-lived and almost
acyclic structures (syntax trees, models, the configurations of an LTS) and free very
little while doing so. CPython's cyclic collector is triggered by the number of
allocations, not by garbage, so during these phases it walks the growing heap again and
again and finds nothing to free: measured, that is about half of the time of elaborating
10,000 instances and nearly doubles the time of a large parse. Reference counting still
frees everything that is not part of a cycle while the collector is paused.

:func:`gc_paused` is the one way the toolkit pauses it. It restores the state it found,
so nested uses (the front end pauses around parsing, elaboration pauses again inside)
are safe: only the outermost one that found the collector enabled re-enables it, and a
collector the caller had disabled stays disabled.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["gc_paused"]


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Disable the cyclic garbage collector for the body; on exit (normal or by an
    exception) re-enable it if and only if it was enabled on entry."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
