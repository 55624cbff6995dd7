"""Memoised reactions: a controller event's reaction replayed from what it read (§4.2, exact).

A reaction (:class:`semantics.rules.Reactor`) is a deterministic function of the status
vector, but it reads only part of it: the path from the event's leaves to the root, the
operands next to that path (one status each: a running operand that is not dirty is
skipped) and the subtrees it starts, ends or aborts. :class:`ReactionMemo` runs a
reaction once on a *tracing* status vector (:class:`_Tracked`) that records

* ``R``: the nodes whose status it read before it wrote them, split into the nodes of
  which it only asked whether they run (:meth:`semantics.rules.Reactor._live`: an abort
  walks a subtree that way) and the nodes whose exact status it used, and
* ``W``: the nodes it wrote, with their final statuses;

every configuration that agrees with the traced one on ``R`` (exactly, or on running or
not, as read) then reacts identically (same labels, preemptions and concurrent starts,
in the same order), and its result is itself with ``W`` overwritten.

The cache is per controller event (instance, ``done`` or ``fail``), keyed on the
*union* of the read sets of its reactions so far: agreeing on a superset of ``R`` is
still agreeing on ``R``, and one table keeps a lookup to one dict access (an abort reads
a different set for each running set, so the sets themselves would be many). When a
reaction reads outside the union, the union grows and the table is re-keyed from the
configurations the outcomes were traced on. A node that some reaction reads exactly is
keyed exactly; one that reactions only asked about is keyed on running or not.

Configurations are Python ints here: ``int.from_bytes(vector, "little")``, so node ``n``
is byte ``n``, the statuses on ``R`` are ``config & mask`` (for the nodes only asked
whether they run: bit 0 of ``config & ~(config >> 1)``, as statuses are 0–3 and running
is 1), and applying an outcome is ``(config & keep) | bits``: a few big-int operations
instead of a walk of the term.

The one place where a reaction looks at the whole vector is the divergence check of
``P :; Q`` (it compares snapshots of the vector, :mod:`semantics.rules`). Nodes never
written are equal in all snapshots of one reaction, and nodes written before the first
snapshot hold the values the reaction wrote, so the comparisons depend only on the
original statuses of nodes written *after* the first snapshot: those are added to ``R``.
A reaction that diverges is not cached (it is rare, and its result is a cycle).

An event whose reactions keep missing the cache (every configuration reads differently)
is switched to the plain reactor once it has missed :data:`_TRIAL` times with fewer than
one hit per four misses, so the tracing overhead is bounded; results are the same either
way. (An abort of a whole product, such as ``timeout`` in ``timeout # (a1 , … , aN)``, misses
on every new running set at first and pays off later, hence the long trial.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, SupportsIndex, overload

from semantics.rules import ConcurrentEvent, Divergence, Emitted, PreemptionEvent, Reactor
from semantics.terms import RUNNING, Layout

__all__ = ["EventMemo", "Outcome", "ReactionMemo"]

#: Misses of one event after which it is judged (kept with at least one hit per four misses).
_TRIAL = 4096


@dataclass(eq=False, slots=True)
class Outcome:
    """One reaction. The next configuration is ``(config & keep) | bits``; ``labels``,
    ``preemptions`` and ``concurrent`` are as :class:`~semantics.rules.Reactor` leaves them.
    ``cycle_start`` is set (and ``keep``/``bits`` unused) when the reaction diverges.
    ``cached``: the memo keeps it and returns it again for other configurations; ``note``
    is free for the caller to keep what it derives from a cached outcome."""

    keep: int
    bits: int
    labels: tuple[Emitted, ...]
    preemptions: tuple[PreemptionEvent, ...]
    concurrent: tuple[ConcurrentEvent, ...]
    cycle_start: int | None = None
    cached: bool = False
    note: Any = None  # whatever the caller keeps here (the explorer: its derived chain)


class _Tracked(bytearray):
    """A status vector that logs reads-before-writes and writes (see the module docstring).

    Assigning the whole vector (``s[:] = config``, how a reaction begins) loads a
    configuration and starts a fresh log. ``bytes(s)`` (a snapshot) is logged too.
    ``asked`` is filled by :class:`_TracedReactor` (the reads that only ask whether a node
    runs do not index the vector as such)."""

    __slots__ = ("asked", "read", "snap", "written")

    def __init__(self, size: int) -> None:
        super().__init__(size)
        self.read: set[int] = set()
        self.asked: set[int] = set()
        self.written: set[int] = set()
        self.snap: set[int] | None = None

    @overload
    def __getitem__(self, i: SupportsIndex) -> int: ...
    @overload
    def __getitem__(self, i: slice) -> bytearray: ...
    def __getitem__(self, i: SupportsIndex | slice) -> int | bytearray:
        if type(i) is int:  # the reactor's only use; slices and the like below
            if i not in self.written:
                self.read.add(i)
            return bytearray.__getitem__(self, i)
        if isinstance(i, slice):
            for j in range(*i.indices(len(self))):
                if j not in self.written:
                    self.read.add(j)
            return bytearray.__getitem__(self, i)
        return self[int(i)]

    def __setitem__(self, i: Any, v: Any) -> None:  # both of bytearray's overloads
        if isinstance(i, slice):
            if i == slice(None):
                self.read, self.asked, self.written, self.snap = set(), set(), set(), None
            else:
                self.written.update(range(*i.indices(len(self))))
        else:
            self.written.add(int(i))
        bytearray.__setitem__(self, i, v)

    def __bytes__(self) -> bytes:
        if self.snap is None:
            self.snap = set(self.written)
        return bytes(memoryview(self))


def _mask(size: int, nodes: set[int], byte: int = 0xFF) -> int:
    """The int with ``byte`` at each node of ``nodes`` (of a vector of ``size`` nodes)."""
    b = bytearray(size)
    for n in nodes:
        b[n] = byte
    return int.from_bytes(b, "little")


class EventMemo:
    """The cache of one event: the union of its read sets as ``mask`` (exact) and ``rmask``
    (running or not: bit 0 of each node's byte), the outcomes keyed on it, and the
    configurations they were traced on (to re-key when the union grows)."""

    __slots__ = ("entries", "hits", "mask", "misses", "rmask", "table")

    def __init__(self) -> None:
        self.mask = 0
        self.rmask = 0
        self.table: dict[int, Outcome] = {}
        self.entries: list[tuple[int, Outcome]] = []
        self.hits = 0
        self.misses = 0

    def key(self, config: int) -> int:
        return (config & self.mask) | (config & ~(config >> 1) & self.rmask)

    def add(self, config: int, out: Outcome, exact: int, asked: int) -> None:
        """Cache ``out``, traced on ``config``, which read ``exact`` exactly and asked ``asked``."""
        mask = self.mask | exact
        # A node keyed exactly needs no running bit; 0x01 is bit 0 of each exact byte.
        rmask = (self.rmask | asked) & ~mask
        out.cached = True
        self.entries.append((config, out))
        if mask != self.mask or rmask != self.rmask:
            self.mask, self.rmask = mask, rmask
            self.table = {self.key(c): o for c, o in self.entries}
        else:
            self.table[self.key(config)] = out


class _TracedReactor(Reactor):
    """A reactor on a :class:`_Tracked` vector whose running-or-not reads are logged as such."""

    def __init__(self, layout: Layout) -> None:
        super().__init__(layout)
        self.tracked = _Tracked(layout.size)
        self.s = self.tracked

    def _live(self, n: int) -> bool:
        tr = self.tracked
        if n not in tr.written:
            tr.asked.add(n)
        return bytearray.__getitem__(tr, n) == RUNNING


class ReactionMemo:
    """Reactions of one layout, cached per event and read set. Not thread-safe."""

    def __init__(self, layout: Layout, trial: int = _TRIAL) -> None:
        self.lay = layout
        self.size = layout.size
        self._trial = trial
        self._full = (1 << (8 * layout.size)) - 1
        self._plain = Reactor(layout)
        self._traced = _TracedReactor(layout)
        self._tracked = self._traced.tracked
        n = 2 * len(layout.instances)
        # Per event (2 * instance + ok); ``None`` once it is judged not worth caching. Public
        # for the explorer's hot loop, which looks a hit up itself and calls :meth:`event`
        # on a miss (a hit it finds must be counted in ``hits``).
        self.tables: list[EventMemo | None] = [EventMemo() for _ in range(n)]

    @property
    def stats(self) -> tuple[int, int]:
        """(cache hits, misses) so far, over the events still cached."""
        live = [m for m in self.tables if m is not None]
        return sum(m.hits for m in live), sum(m.misses for m in live)

    def initial(self) -> Outcome:
        """The first reaction, from the idle root (computed, never cached)."""
        r = self._plain
        try:
            dst = r.initial()
        except Divergence as dv:
            return self._outcome(r, 0, 0, dv.cycle_start)
        return self._outcome(r, 0, int.from_bytes(dst, "little"), None)

    def event(self, config: int, inst: int, ok: bool) -> Outcome:
        """Controller ``inst`` does ``done`` (``ok``) or ``fail`` in stable ``config``; its reaction."""
        memo = self.tables[2 * inst + ok]
        if memo is None:
            return self._compute(self._plain, config, inst, ok)
        if memo.rmask:
            key = (config & memo.mask) | (config & ~(config >> 1) & memo.rmask)
        else:
            key = config & memo.mask
        out = memo.table.get(key)
        if out is not None:
            memo.hits += 1
            return out
        memo.misses += 1
        if memo.misses >= self._trial and 4 * memo.hits < memo.misses:
            self.tables[2 * inst + ok] = None
            return self._compute(self._plain, config, inst, ok)
        out = self._compute(self._traced, config, inst, ok)
        if out.cycle_start is None:
            tr = self._tracked
            read = tr.read
            if tr.snap is not None:
                read = read | (tr.written - tr.snap)
            memo.add(config, out, _mask(self.size, read), _mask(self.size, tr.asked, 1))
        return out

    def _compute(self, r: Reactor, config: int, inst: int, ok: bool) -> Outcome:
        try:
            dst = r.event(config.to_bytes(self.size, "little"), inst, ok)
        except Divergence as dv:
            return self._outcome(r, 0, 0, dv.cycle_start)
        if r is self._traced:
            wmask = _mask(self.size, self._tracked.written)
            return self._outcome(r, self._full & ~wmask, int.from_bytes(dst, "little") & wmask, None)
        return self._outcome(r, 0, int.from_bytes(dst, "little"), None)

    @staticmethod
    def _outcome(r: Reactor, keep: int, bits: int, cycle_start: int | None) -> Outcome:
        return Outcome(keep, bits, tuple(r.labels), tuple(r.preemptions), tuple(r.concurrent), cycle_start)
