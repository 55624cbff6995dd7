"""The reaction of one group's term (``docs/language.md`` §4.2), incremental.

:class:`Interpreter` holds the static :class:`~dcagen.runtime.term.CompiledTerm` and the
two callbacks through which it acts on the group's children (start a leaf, stop a
leaf); :class:`TermState` is the mutable state of one activation of the group (a
fresh one each time the group starts).

Equivalence with §4.2's ``react`` from the root: in a stable configuration every active
leaf is running, so ``react`` emits nothing for any part of the term that did not
change. After one leaf ends (recorded by :meth:`Interpreter.mark_ended`), only its
ancestors can change; :meth:`Interpreter.walk_up` walks up from it and stops at the
first ancestor that does not end, doing on the way exactly what ``react`` would do
there: start the next operand of ``;`` / ``:`` (a fresh start, in which an operand that
ends at once — an empty group — makes the walk continue), abort the losers of ``#``
(post-order, left to right), restart ``P`` of ``P :; Q``. Starting a fresh operand
(:meth:`Interpreter.start`) is ``react`` of an idle term: leaves left to right, ``#``
stopping at the first operand that ends at once (the others never start, the started
ones are aborted), ``:`` stopping on ✗.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import assert_never

from dcagen.runtime.term import CompiledTerm, Op


class Status(enum.IntEnum):
    """The state of one term node in one activation."""

    IDLE = 0  #: not started (in this activation, or since its operand was restarted)
    RUNNING = 1
    OK = 2  #: ended ✓
    FAIL = 3  #: ended ✗
    STOPPED = 4  #: aborted


@dataclass(frozen=True)
class Outcome:
    """How a node ended: ✓ with a value (JSON text) or ✗ with a reason."""

    ok: bool
    value: str = "null"
    reason: str = ""


#: How often ``P :; Q`` may go round inside one reaction before it is called a livelock
#: (only operands that end at once, i.e. empty groups, can make it go round at all).
MAX_ROUNDS = 10_000


class ReactionLivelock(RuntimeError):
    """``P :; Q`` went round :data:`MAX_ROUNDS` times in one reaction: both operands end at once."""


class TermState:
    """Mutable state of one activation of a term: per node, status, outcome, cursor."""

    __slots__ = ("cursor", "ended", "outcome", "status")

    def __init__(self, size: int) -> None:
        self.status: list[Status] = [Status.IDLE] * size
        self.outcome: list[Outcome | None] = [None] * size
        # SEQ/COND: index of the running child; REC: 0 (P runs) or 1 (Q runs).
        self.cursor: list[int] = [0] * size
        # PAR: how many children have ended.
        self.ended: list[int] = [0] * size


StartLeaf = Callable[[int, str], Outcome | None]
"""``start_leaf(node, value)``: start the child; ``None`` if it runs, its outcome if it ended at once."""
StopLeaf = Callable[[int], None]
"""``stop_leaf(node)``: stop the leaf's running child (returns when it has stopped)."""


class Interpreter:
    """Interprets one compiled term; see the module docs for the contract."""

    def __init__(self, term: CompiledTerm, start_leaf: StartLeaf, stop_leaf: StopLeaf) -> None:
        self.term = term
        self._start_leaf = start_leaf
        self._stop_leaf = stop_leaf

    def new_state(self) -> TermState:
        return TermState(self.term.size)

    # ------------------------------------------------------------ fresh start
    def start(self, st: TermState, node: int, value: str = "null") -> Outcome | None:
        """Start ``node`` fresh (``react`` of an idle term); its outcome if it ended at once."""
        t = self.term
        op = t.ops[node]
        if not isinstance(op, Op):  # a leaf (LEAF)
            st.status[node] = Status.RUNNING
            st.outcome[node] = None
            out = self._start_leaf(node, value)
            if out is not None:
                self._finish(st, node, out)
            return out
        kids = t.children[node]
        st.status[node] = Status.RUNNING
        st.outcome[node] = None
        for k in kids:
            st.status[k] = Status.IDLE
        match op:
            case Op.PAR:
                st.ended[node] = 0
                for k in kids:
                    if self.start(st, k, value) is not None:
                        st.ended[node] += 1
                if st.ended[node] == len(kids):
                    return self._finish(st, node, self._par_outcome(st, node))
                return None
            case Op.SEQ | Op.COND:
                return self._run_chain(st, node, 0, value)
            case Op.DIS:
                for i, k in enumerate(kids):
                    out = self.start(st, k, value)
                    if out is not None:
                        for j in range(i):
                            self.abort(st, kids[j])
                        return self._finish(st, node, out)
                return None
            case Op.REC:
                return self._rec_round(st, node, value)
            case _:
                assert_never(op)

    # ------------------------------------------------------------ walk up
    def mark_ended(self, st: TermState, node: int, out: Outcome) -> None:
        """Record that leaf ``node`` ended, without reacting yet (see :meth:`walk_up`)."""
        self._finish(st, node, out)

    def walk_up(self, st: TermState, node: int) -> Outcome | None:
        """React to the end of ``node`` (already recorded): walk up while ancestors end.

        Nothing happens when ``node``'s parent is no longer running (it was aborted or
        ended meanwhile, e.g. by another leaf bound to the same instance)."""
        t = self.term
        out = st.outcome[node]
        assert out is not None
        par = t.parent[node]
        if par >= 0 and st.status[par] is not Status.RUNNING:
            return None
        while True:
            par = t.parent[node]
            if par < 0:
                return out
            op = t.ops[par]
            assert isinstance(op, Op), "a parent is an operator node"
            i = t.index[node]
            kids = t.children[par]
            nxt: Outcome | None
            match op:
                case Op.PAR:
                    st.ended[par] += 1
                    if st.ended[par] < len(kids):
                        return None
                    nxt = self._par_outcome(st, par)
                case Op.SEQ | Op.COND:
                    if (op is Op.COND and not out.ok) or i + 1 == len(kids):
                        nxt = out
                    else:
                        nxt = self._run_chain(st, par, i + 1, out.value if op is Op.COND else "null")
                        if nxt is None:
                            return None
                        node, out = par, nxt
                        continue
                case Op.DIS:
                    for j, k in enumerate(kids):
                        if j != i:
                            self.abort(st, k)
                    nxt = out
                case Op.REC:
                    if i == 0 and not out.ok:
                        nxt = out
                    else:
                        if i == 0:  # P ended ✓: Q starts with P's value
                            st.cursor[par] = 1
                            if self.start(st, kids[1], out.value) is None:
                                return None
                        # Q ended (or started and ended at once): a fresh round from P.
                        nxt = self._rec_round(st, par, "null")
                        if nxt is None:
                            return None
                        node, out = par, nxt
                        continue
                case _:
                    assert_never(op)
            self._finish(st, par, nxt)
            node, out = par, nxt

    # ------------------------------------------------------------ abort
    def abort(self, st: TermState, node: int) -> None:
        """Stop every running instance under ``node``: post-order, left to right."""
        if st.status[node] is not Status.RUNNING:
            return
        if not isinstance(self.term.ops[node], Op):  # a leaf (LEAF)
            self._stop_leaf(node)
        else:
            for k in self.term.children[node]:
                self.abort(st, k)
        st.status[node] = Status.STOPPED

    # ------------------------------------------------------------ helpers
    def _finish(self, st: TermState, node: int, out: Outcome) -> Outcome:
        st.status[node] = Status.OK if out.ok else Status.FAIL
        st.outcome[node] = out
        return out

    def _par_outcome(self, st: TermState, node: int) -> Outcome:
        outs = [st.outcome[k] for k in self.term.children[node]]
        for o in outs:
            if o is None or not o.ok:
                return Outcome(False, reason=o.reason if o is not None else "stopped")
        return Outcome(True, "[" + ", ".join(o.value for o in outs if o is not None) + "]")

    def _run_chain(self, st: TermState, node: int, first: int, value: str) -> Outcome | None:
        """``;`` / ``:`` from operand ``first`` on: start each until one keeps running."""
        kids = self.term.children[node]
        is_cond = self.term.ops[node] is Op.COND
        for i in range(first, len(kids)):
            st.cursor[node] = i
            out = self.start(st, kids[i], value)
            if out is None:
                return None
            if is_cond and not out.ok:
                return self._finish(st, node, out)
            value = out.value if is_cond else "null"
            if i + 1 == len(kids):
                return self._finish(st, node, out)
        raise AssertionError("unreachable: a chain has at least two operands")

    def _rec_round(self, st: TermState, node: int, value: str) -> Outcome | None:
        """``P :; Q`` from a fresh ``P``, going round while both end at once."""
        p, q = self.term.children[node]
        for _ in range(MAX_ROUNDS):
            st.cursor[node] = 0
            st.status[q] = Status.IDLE
            out = self.start(st, p, value)
            if out is None:
                return None
            if not out.ok:
                return self._finish(st, node, out)
            st.cursor[node] = 1
            if self.start(st, q, out.value) is None:
                return None
            value = "null"
        raise ReactionLivelock(
            f"`P :; Q` went round {MAX_ROUNDS} times in one reaction (both operands end at once)"
        )
