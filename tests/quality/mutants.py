"""Deliberate semantic mutations of the explorer, for the quality tests.

Each mutant replaces one method of :class:`semantics.rules.Reactor` (looked up by name
when it is applied, so a renamed method fails loudly instead of mutating nothing) with
a version that breaks exactly one rule of §4.2 / docs/decisions.md:

* ``stop-pre-order`` — an abort stops a group *before* its running children;
* ``end-current-leaf`` — an instance's end ends only the leaf at hand, not every leaf
  bound to the process (an event: only the first running leaf);
* ``cond-continues`` — ``P : Q`` continues as Q after P fails (``:`` read as ``;``);
* ``dis-right-priority`` — ``P # Q`` reacts both sides and lets Q win when both have
  ended (instead of P first, P winning).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from semantics import rules, terms
from semantics.explore import ENGINE_VARIABLE
from semantics.lts import LabelKind, Side


def _stop_pre_order(self: rules.Reactor, n: int) -> None:
    lay, s = self.lay, self.s
    if s[n] != terms.RUNNING:
        return
    k = lay.kind[n]
    if k == terms.K_CTRL:
        self._emit(LabelKind.STOP, n)
        self._end_instance(lay.inst[n], terms.FAILED, n)
        s[n] = terms.FAILED
    elif k == terms.K_GROUP:
        g = lay.inst[n]
        self._emit(LabelKind.STOP, n)  # the mutation: the group before its children
        r = lay.term_root[g]
        if r >= 0:
            self.abort(r)
        self._end_instance(g, terms.FAILED, n)
        s[n] = terms.FAILED
    else:
        self.abort(lay.left[n])
        self.abort(lay.right[n])


def _end_current_leaf(self: rules.Reactor, inst: int, status: int, current: int) -> None:
    lay, s = self.lay, self.s
    if lay.inst_is_group[inst]:
        r = lay.term_root[inst]
        if r >= 0:
            e = lay.region_end[inst]
            s[r:e] = bytes(e - r)
    running = [m for m in lay.inst_leaves[inst] if s[m] == terms.RUNNING]
    mine = [current] if current in running else running[:1]  # the mutation: one leaf only
    for m in mine:
        s[m] = status
        if m != current:
            self.d[m] = 0
            self._mark(m)


def _dis_right_priority(self: rules.Reactor, n: int) -> int:
    lay = self.lay
    a = self.react(lay.left[n])
    b = self.react(lay.right[n])
    if b >= terms.OK:  # the mutation: Q is asked first
        self.abort(lay.left[n])
        self.preemptions.append(rules.PreemptionEvent(len(self.labels), n, Side.RIGHT))
        return self._end(n, b)
    if a >= terms.OK:
        self.abort(lay.right[n])
        self.preemptions.append(rules.PreemptionEvent(len(self.labels), n, Side.LEFT))
        return self._end(n, a)
    self.s[n] = terms.RUNNING
    return terms.RUNNING


def _cond_continues(self: rules.Reactor, n: int) -> int:
    return rules.Reactor.react_seq(self, n)  # the mutation: `:` as `;`


#: mutant name -> (method of Reactor it replaces, replacement)
MUTANTS: dict[str, tuple[str, Callable[..., object]]] = {
    "stop-pre-order": ("abort", _stop_pre_order),
    "end-current-leaf": ("_end_instance", _end_current_leaf),
    "cond-continues": ("react_cond", _cond_continues),
    "dis-right-priority": ("react_dis", _dis_right_priority),
}


@contextmanager
def mutated(name: str) -> Iterator[None]:
    """Within the block, the explorer runs with mutant ``name``: on its Python engine
    (``DCA_EXPLORER=python``), the one that runs :class:`semantics.rules.Reactor`; the native
    engine is C, which no mutant reaches, and ``tests/semantics/test_explore_native.py``
    holds it equal to the Python engine."""
    method, replacement = MUTANTS[name]
    original = getattr(rules.Reactor, method)  # AttributeError if the method was renamed
    saved = os.environ.get(ENGINE_VARIABLE)
    setattr(rules.Reactor, method, replacement)
    os.environ[ENGINE_VARIABLE] = "python"
    try:
        yield
    finally:
        setattr(rules.Reactor, method, original)
        if saved is None:
            os.environ.pop(ENGINE_VARIABLE, None)
        else:
            os.environ[ENGINE_VARIABLE] = saved
