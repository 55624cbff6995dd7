"""The reference explorer: the rules of :mod:`semantics.rules` applied directly, no caches.

:func:`explore_reference` builds the LTS exactly as the contract of
:mod:`semantics.explore` states it (numbering, chains, positions, preemptions,
concurrent starts), running one full :class:`~semantics.rules.Reactor` reaction per
controller event and deriving every state's annotations afresh. It is the plain reading
of §4.2–§4.5 that the fast explorer (:func:`semantics.explore.explore`, which memoises
reactions and shares annotations) must agree with object for object;
``tests/semantics/test_explore_fast.py`` checks that they give equal :class:`Lts` values.
Use it to debug the fast explorer, not in production: it is several times slower.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from semantics.enabled import ControllerEvent, annotate, event_pos
from semantics.gcpause import gc_paused
from semantics.lts import (
    ConcurrentStart,
    Label,
    LabelKind,
    Lts,
    Preemption,
    RootStatus,
    StateInfo,
    Transition,
)
from semantics.model import Model
from semantics.rules import Divergence, Emitted, Reactor
from semantics.terms import RUNNING, Layout, build_layout

if TYPE_CHECKING:
    from rich.progress import Progress

_EMPTY: frozenset[str] = frozenset()


class _Builder:
    """Mutable accumulator of one exploration (kept apart from the frozen result)."""

    def __init__(self, layout: Layout) -> None:
        self.lay = layout
        self.states: list[StateInfo] = []
        self.transitions: list[Transition] = []
        self.preemptions: list[Preemption] = []
        self.concurrent: list[ConcurrentStart] = []
        self.index: dict[bytes, int] = {}
        self.queue: deque[tuple[int, bytes, tuple[ControllerEvent, ...]]] = deque()
        self._labels: dict[tuple[LabelKind, int], Label] = {}
        self.inst_index = {p: i for i, p in enumerate(layout.instances)}
        self._sets: dict[frozenset[str], frozenset[str]] = {}

    # ------------------------------------------------------------ interning
    def label(self, kind: LabelKind, inst: int) -> Label:
        key = (kind, inst)
        lab = self._labels.get(key)
        if lab is None:
            lab = self._labels[key] = Label(kind, self.lay.instances[inst])
        return lab

    # ------------------------------------------------------------ states
    def stable(self, config: bytes, running: frozenset[str]) -> int:
        """The state of stable ``config``, created (and queued) on first sight. ``running``
        is its set of running paths, which the chain leading here has tracked."""
        sid = self.index.get(config)
        if sid is not None:
            return sid
        lay = self.lay
        sid = len(self.states)
        self.index[config] = sid
        fed = lay.fed(config) if lay.feeds else _EMPTY
        info, events = annotate(lay, config[0], self._sets.setdefault(running, running), fed, self.inst_index)
        self.states.append(info)
        if config[0] == RUNNING:
            self.queue.append((sid, config, events))
        return sid

    def chain(
        self,
        src: int,
        first: tuple[Label, int, int | None] | None,
        labels: list[Emitted],
        dst_config: bytes | None,
        cycle_start: int | None,
        reactor: Reactor,
    ) -> None:
        """Add the chain ``first?, labels…`` from ``src`` to the stable ``dst_config`` (or, for a
        divergent reaction, back to the chain state after ``cycle_start`` reaction labels)."""
        lay = self.lay
        names = lay.instances
        run = self.states[src].running  # frozenset of paths, updated label by label
        root = self.states[src].root
        states, transitions = self.states, self.transitions
        offset = 1 if first is not None else 0
        chain_start = len(transitions)
        n_steps = len(labels) + offset
        after: list[int] = []  # the state reached after each step
        cur = src
        start_kind = LabelKind.START
        intern = self._sets
        for j in range(n_steps):
            if j < offset:
                assert first is not None
                lab, i, pos = first
                k, world = lab.kind, True
            else:
                k, i, pos = labels[j - offset]
                lab, world = self.label(k, i), False
            if k is start_kind:
                run = run | {names[i]}
                if i == 0:
                    root = RootStatus.RUNNING
            else:
                run = run - {names[i]}
                if i == 0:
                    root = RootStatus.DONE if k is LabelKind.DONE else RootStatus.FAILED
            if j == n_steps - 1 and dst_config is not None:
                nxt = self.stable(dst_config, run)
            elif j == n_steps - 1 and cycle_start is not None:
                back = cycle_start + offset - 1
                nxt = after[back] if back >= 0 else src
            else:
                nxt = len(states)
                run = intern.setdefault(run, run)  # many chain states share a running set
                states.append(StateInfo(False, root, run))
            transitions.append(Transition(cur, lab, nxt, pos, world))
            after.append(nxt)
            cur = nxt
        for pe in reactor.preemptions:
            self.preemptions.append(
                Preemption(
                    transition=chain_start,
                    pos=bin_pos(lay, pe.node),
                    group=lay.instances[lay.group_of[pe.node]],
                    winner=pe.winner,
                )
            )
        for ce in reactor.concurrent:
            where = chain_start + offset + ce.at
            self.concurrent.append(ConcurrentStart(where, lay.instances[ce.inst], ce.pos))


def prepare(model: Model, root: str | None, max_states: int) -> tuple[Layout, str]:
    """The layout of ``root`` (default: ``model.roots[0]``) after checking the arguments
    both explorers take; ``ValueError`` names what is wrong."""
    if root is None:
        if not model.roots:
            raise ValueError("the model has no root process to explore (define `process main`)")
        root = model.roots[0]
    if max_states < 1:
        raise ValueError(f"max_states must be at least 1, not {max_states}")
    return build_layout(model, root), root


@contextmanager
def exploring(lay: Layout) -> Iterator[None]:
    """The interpreter settings an exploration of ``lay`` runs under, restored afterwards."""
    # The reaction recurses along the term tree; a flat 1,000-way `a1, ..., a1000` is a
    # term 1,000 deep. Python 3.11 calls between Python functions use no C stack, so a
    # higher limit is safe.
    old_limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old_limit, 4 * lay.depth + 1000))
    # Exploration allocates millions of small acyclic objects; the cyclic collector would
    # rescan them again and again (it made large runs several times slower), so it is
    # paused meanwhile.
    try:
        with gc_paused():
            yield
    finally:
        sys.setrecursionlimit(old_limit)


def bin_pos(lay: Layout, node: int) -> int:
    """The term position of operator node ``node``."""
    p = lay.pos[node]
    assert p is not None, "an operator node always has a term position"
    return p


@contextmanager
def progress_display(enabled: bool) -> Iterator[Progress | None]:
    """A rich progress display on stderr (states, states/s), or nothing."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    with Progress(
        SpinnerColumn(),
        TextColumn("exploring: {task.fields[states]:,} states, {task.fields[rate]:,.0f} states/s"),
        TimeElapsedColumn(),
        console=Console(file=sys.stderr),
        transient=True,
    ) as bar:
        yield bar


def explore_reference(
    model: Model,
    root: str | None = None,
    *,
    max_states: int = 1_000_000,
    progress: bool = False,
) -> Lts:
    """The LTS of ``model`` from ``root`` (default: ``model.roots[0]``), breadth-first, by
    the plain rules; equal to :func:`semantics.explore.explore` with the same arguments.

    Exploration stops expanding once ``max_states`` states exist (the stable state being
    expanded is finished, so the count may pass the limit by its chains); the result then
    has ``complete=False`` and the stable states left unexpanded have no transitions.
    ``progress=True`` shows a progress bar (states, states/s) on stderr. Raises ``ValueError`` when the
    root is not a group instance of the model.
    """
    lay, root = prepare(model, root, max_states)
    with exploring(lay):
        return _explore(lay, root, max_states, progress)


def _explore(lay: Layout, root: str, max_states: int, progress: bool) -> Lts:
    reactor = Reactor(lay)
    b = _Builder(lay)

    # State 0: the idle root; its chain is the first reaction.
    b.states.append(StateInfo(stable=False, root=RootStatus.IDLE))
    try:
        first = reactor.initial()
        b.chain(0, None, reactor.labels, first, None, reactor)
    except Divergence as dv:
        b.chain(0, None, reactor.labels, None, dv.cycle_start, reactor)

    complete = True
    t0 = time.perf_counter()
    with progress_display(progress) as bar:
        task = bar.add_task("explore", states=0, rate=0.0) if bar is not None else None
        popped = 0
        while b.queue:
            if len(b.states) >= max_states:
                complete = False
                break
            sid, config, events = b.queue.popleft()
            for x, ok in events:
                ev = b.label(LabelKind.DONE if ok else LabelKind.FAIL, x)
                pos = event_pos(lay, config, x)
                try:
                    dst = reactor.event(config, x, ok)
                    b.chain(sid, (ev, x, pos), reactor.labels, dst, None, reactor)
                except Divergence as dv:
                    b.chain(sid, (ev, x, pos), reactor.labels, None, dv.cycle_start, reactor)
            popped += 1
            if bar is not None and task is not None and popped % 512 == 0:
                dt = max(time.perf_counter() - t0, 1e-9)
                bar.update(task, states=len(b.states), rate=len(b.states) / dt)

    return Lts(
        root=root,
        initial=0,
        states=tuple(b.states),
        transitions=tuple(b.transitions),
        preemptions=tuple(b.preemptions),
        concurrent_starts=tuple(b.concurrent),
        complete=complete,
    )


__all__ = ["explore_reference", "progress_display"]
