"""The reaction of §4.2: one function per operator, over the status vectors of :mod:`semantics.terms`.

:class:`Reactor` holds the *mutable* working copy of one configuration while a
reaction runs; everything it reads about the term structure comes from the static
:class:`~semantics.terms.Layout`. A reaction is: (optionally) apply a controller event
(§4.3), then ``react`` from the root until nothing is pending; it returns the labels it
emitted, in order, and the resulting configuration.

The rules, exactly as §4.2 states them (``react(n)`` returns the node's status after
reacting):

* idle controller leaf → ``start(x)``; running.
* idle group leaf → ``start(x)``, then react its term (a fresh copy: its region is
  all idle whenever the group is not running). An empty term ends ✓ at once.
* running group leaf whose term has ended → ``done(x)`` / ``fail(x)``; ended likewise.
* ``P , Q`` → react P, react Q; ended when both have, ✓ iff both ✓.
* ``P ; Q`` → react P; once P has ended (either way) react Q; ends as Q ends.
* ``P : Q`` → react P; P ✓ → react Q, ends as Q ends; P ✗ → ✗, Q never starts.
* ``P # Q`` → react P; if ended, abort Q and end with P's result (left priority);
  otherwise react Q, and if ended, abort P and end with Q's result.
* ``P :; Q`` ≡ ``P : (Q ; (P :; Q))`` → react P; ✗ → ✗; ✓ → react Q; when Q ends
  (either way) the subtree is reset to a fresh copy and P is reacted again. Never ✓.
* **abort** of a subtree: ``stop(x)`` for every running instance in it, in post-order
  (a group's running children before the group), left to right.

**Concurrent use** (one instance started while it is already running, e.g. ``a, a``).
An instance is *one* process, so the second leaf does not create a second one:

* the leaf emits ``start(x)`` (recorded as a concurrent start) and is bound to the
  running process; a group's term is not restarted;
* every event of the process ends *every* leaf bound to it: ``done(x)`` ends them ✓,
  ``fail(x)`` ✗, and ``stop(x)`` — an abort reaching any one of them — ends them all ✗;
  ``stop(x)`` is emitted once.

Leaves ended that way outside the part being walked are marked dirty and the walk from
the root repeats until nothing is pending, so their operators see the ✗ in the same
reaction. Without concurrent use one walk always suffices.

Only the **active part** is walked: a controller event marks the path from its leaves
to the root dirty, and a running node that is not dirty is skipped (in a stable
configuration it has nothing pending).

**Divergence.** ``P :; Q`` whose P and Q both end within one reaction (empty groups,
say) would react for ever. Each restart of a ``:;`` node records the configuration; a
repeat raises :class:`Divergence` with the label index where the cycle begins, and the
explorer closes the chain into a cycle of non-stable states.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import assert_never

from semantics.lts import LabelKind, Side
from semantics.operators import Op
from semantics.terms import (
    FAILED,
    IDLE,
    K_CTRL,
    K_GROUP,
    OK,
    OP_KIND,
    RUNNING,
    Layout,
)

#: An emitted label: (kind, instance index, term position).
Emitted = tuple[LabelKind, int, "int | None"]


@dataclass(frozen=True)
class PreemptionEvent:
    """A ``#`` at flat node ``node`` decided after ``at`` labels of the reaction."""

    at: int
    node: int
    winner: Side


@dataclass(frozen=True)
class ConcurrentEvent:
    """Label number ``at`` of the reaction started instance ``inst`` while it was running."""

    at: int
    inst: int
    pos: int | None


class Divergence(Exception):
    """The reaction repeats for ever: labels from index ``cycle_start`` on repeat."""

    def __init__(self, cycle_start: int) -> None:
        super().__init__(cycle_start)
        self.cycle_start = cycle_start


class Reactor:
    """Runs reactions on one layout. Not thread-safe; reusable across reactions."""

    def __init__(self, layout: Layout) -> None:
        self.lay = layout
        self.s = bytearray(layout.size)
        self.d = bytearray(layout.size)
        self.labels: list[Emitted] = []
        self.preemptions: list[PreemptionEvent] = []
        self.concurrent: list[ConcurrentEvent] = []
        self._seen: dict[tuple[int, bytes, bytes], int] = {}
        self._zeros = bytes(layout.size)
        # Exhaustive dispatch over the node kinds: two leaf kinds and one rule per operator.
        rules: dict[int, Callable[[int], int]] = {
            K_CTRL: self.react_controller,
            K_GROUP: self.react_group,
        }
        for op in Op:
            rules[OP_KIND[op]] = self._rule_of(op)
        self._rule = [rules[k] for k in range(len(rules))]

    def _rule_of(self, op: Op) -> Callable[[int], int]:
        """The rule of an operator (exhaustive: mypy names an operator left out)."""
        match op:
            case Op.PAR:
                return self.react_par
            case Op.SEQ:
                return self.react_seq
            case Op.DIS:
                return self.react_dis
            case Op.COND:
                return self.react_cond
            case Op.REC:
                return self.react_rec
            case _:
                assert_never(op)

    # ------------------------------------------------------------ entry points
    def initial(self) -> bytes:
        """The first reaction from the idle root; returns the first stable configuration."""
        self._begin(self._zeros)
        self._mark(0)
        self._settle()
        return bytes(self.s)

    def event(self, config: bytes, inst: int, ok: bool) -> bytes:
        """Controller ``inst`` does ``done`` (``ok``) or ``fail`` in stable ``config``, then the
        reaction; returns the next stable configuration. Labels exclude the event itself."""
        self._begin(config)
        self._end_instance(inst, OK if ok else FAILED, -1)
        self._settle()
        return bytes(self.s)

    # ------------------------------------------------------------ machinery
    def _begin(self, config: bytes) -> None:
        self.s[:] = config
        self.d[:] = self._zeros
        self.labels = []
        self.preemptions = []
        self.concurrent = []
        self._seen = {}

    def _settle(self) -> None:
        d, s = self.d, self.s
        while d[0]:
            if s[0] >= OK:  # the root has ended: nothing is left to react
                d[0] = 0
                break
            self.react(0)

    def react(self, n: int) -> int:
        """React node ``n``; returns its status afterwards."""
        st = self.s[n]
        if st >= OK:
            return st
        if st == RUNNING and not self.d[n]:
            return RUNNING
        self.d[n] = 0
        return self._rule[self.lay.kind[n]](n)

    def _mark(self, n: int) -> None:
        """Mark ``n`` and its ancestors dirty, across group boundaries to the root."""
        lay, d = self.lay, self.d
        up, owner = lay.up, lay.owner
        while n >= 0 and not d[n]:
            d[n] = 1
            p = up[n]
            if p < 0:
                g = owner[n]
                if g >= 0:
                    for m in lay.inst_leaves[g]:
                        if self._live(m):
                            self._mark(m)
                return
            n = p

    def _end(self, n: int, status: int) -> int:
        """Node ``n`` ends with ``status``; its subtree is reset (never consulted again)."""
        s = self.s
        s[n] = status
        e = self.lay.end[n]
        if e > n + 1:
            s[n + 1 : e] = self._zeros[n + 1 : e]
        return status

    def _live(self, n: int) -> bool:
        """Whether node ``n`` is running. Every read that only asks this goes through here
        (the memo of :mod:`semantics.reaction_memo` then keys such nodes on running-or-not
        rather than on their exact status)."""
        return self.s[n] == RUNNING

    def _running(self, inst: int) -> bool:
        return any(self._live(m) for m in self.lay.inst_leaves[inst])

    def _end_instance(self, inst: int, status: int, current: int) -> None:
        """Instance ``inst`` ended (``status``): every leaf bound to it ends likewise; the ones
        other than ``current`` are marked dirty so that the reaction sees them. A group's
        region is reset (its next start gets a fresh copy of its term)."""
        lay, s = self.lay, self.s
        if lay.inst_is_group[inst]:
            r = lay.term_root[inst]
            if r >= 0:
                e = lay.region_end[inst]
                s[r:e] = self._zeros[r:e]
        for m in lay.inst_leaves[inst]:
            if self._live(m):
                s[m] = status
                if m != current:
                    # Re-mark from the leaf itself so that the walk reaches its operators
                    # (an ended leaf's own dirty bit is harmless: react returns its status).
                    self.d[m] = 0
                    self._mark(m)

    def _emit(self, kind: LabelKind, n: int) -> None:
        self.labels.append((kind, self.lay.inst[n], self.lay.pos[n]))

    # ------------------------------------------------------------ leaves
    def react_controller(self, n: int) -> int:
        """Idle controller leaf → ``start(x)``; it runs until an event of the world ends it."""
        s = self.s
        if s[n] == IDLE:
            x = self.lay.inst[n]
            if self._running(x):
                self.concurrent.append(ConcurrentEvent(len(self.labels), x, self.lay.pos[n]))
            self._emit(LabelKind.START, n)
            s[n] = RUNNING
        return s[n]

    def react_group(self, n: int) -> int:
        """Idle group leaf → ``start(x)`` and react its term; ended term → ``done``/``fail``."""
        lay, s = self.lay, self.s
        g = lay.inst[n]
        if s[n] == IDLE:
            if self._running(g):
                self.concurrent.append(ConcurrentEvent(len(self.labels), g, lay.pos[n]))
            self._emit(LabelKind.START, n)
            s[n] = RUNNING
        r = lay.term_root[g]
        ts = OK if r < 0 else self.react(r)
        if ts >= OK:
            self._emit(LabelKind.DONE if ts == OK else LabelKind.FAIL, n)
            self._end_instance(g, ts, n)
            s[n] = ts
        return s[n]

    # ------------------------------------------------------------ operators
    def react_par(self, n: int) -> int:
        """``P , Q``: react both; ended when both have, ✓ iff both ✓."""
        lay = self.lay
        a = self.react(lay.left[n])
        b = self.react(lay.right[n])
        if a >= OK and b >= OK:
            return self._end(n, OK if a == OK and b == OK else FAILED)
        self.s[n] = RUNNING
        return RUNNING

    def react_seq(self, n: int) -> int:
        """``P ; Q``: once P has ended, however it ended, continue as Q."""
        lay = self.lay
        if self.react(lay.left[n]) == RUNNING:
            self.s[n] = RUNNING
            return RUNNING
        b = self.react(lay.right[n])
        if b >= OK:
            return self._end(n, b)
        self.s[n] = RUNNING
        return RUNNING

    def react_cond(self, n: int) -> int:
        """``P : Q``: P ✓ continues as Q; P ✗ makes the whole ✗ and Q never starts."""
        lay = self.lay
        a = self.react(lay.left[n])
        if a == RUNNING:
            self.s[n] = RUNNING
            return RUNNING
        if a == FAILED:
            return self._end(n, FAILED)
        b = self.react(lay.right[n])
        if b >= OK:
            return self._end(n, b)
        self.s[n] = RUNNING
        return RUNNING

    def react_dis(self, n: int) -> int:
        """``P # Q``: the first side to end (P first within one reaction) aborts the other."""
        lay = self.lay
        a = self.react(lay.left[n])
        if a >= OK:
            self.abort(lay.right[n])
            self.preemptions.append(PreemptionEvent(len(self.labels), n, Side.LEFT))
            return self._end(n, a)
        b = self.react(lay.right[n])
        if b >= OK:
            self.abort(lay.left[n])
            self.preemptions.append(PreemptionEvent(len(self.labels), n, Side.RIGHT))
            return self._end(n, b)
        self.s[n] = RUNNING
        return RUNNING

    def react_rec(self, n: int) -> int:
        """``P :; Q`` read as ``P : (Q ; (P :; Q))``: loops while P ends ✓, ends ✗ when P does."""
        lay, s = self.lay, self.s
        while True:
            a = self.react(lay.left[n])
            if a == RUNNING:
                s[n] = RUNNING
                return RUNNING
            if a == FAILED:
                return self._end(n, FAILED)
            if self.react(lay.right[n]) == RUNNING:
                s[n] = RUNNING
                return RUNNING
            # Q ended: a fresh copy of P :; Q.
            self._end(n, RUNNING)
            key = (n, bytes(s), bytes(self.d))
            if key in self._seen:
                raise Divergence(self._seen[key])
            self._seen[key] = len(self.labels)

    # ------------------------------------------------------------ abort
    def abort(self, n: int) -> None:
        """``stop(x)`` for every running instance in the subtree of ``n``, post-order, left to right.
        Idle parts stay idle (the caller ends the enclosing node, so they never start)."""
        if not self._live(n):
            return
        lay, s = self.lay, self.s
        k = lay.kind[n]
        if k == K_CTRL:
            self._emit(LabelKind.STOP, n)
            self._end_instance(lay.inst[n], FAILED, n)
            s[n] = FAILED
        elif k == K_GROUP:
            g = lay.inst[n]
            r = lay.term_root[g]
            if r >= 0:
                self.abort(r)
            if self._live(n):  # a concurrent use may have stopped it meanwhile
                self._emit(LabelKind.STOP, n)
                self._end_instance(g, FAILED, n)
                s[n] = FAILED
        else:
            self.abort(lay.left[n])
            self.abort(lay.right[n])


__all__ = [
    "ConcurrentEvent",
    "Divergence",
    "Emitted",
    "PreemptionEvent",
    "Reactor",
]
