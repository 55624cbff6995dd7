"""Reachable configurations → :class:`~semantics.lts.Lts` (``docs/language.md`` §4.3–§4.5).

``explore(model)`` builds the LTS breadth-first:

* state ``0`` is the idle root (not stable: the first reaction is pending); its only
  chain is the first reaction, ``start(main), …``, to the first stable configuration;
* from every stable configuration, each enabled controller event (§4.3), in a fixed
  order — controllers in pre-order of the instance tree, ``done`` before ``fail`` —
  gives a chain ``e, r1, …, rk``: the event (``world=True``) and its reaction (§4.2), to
  the next stable configuration. The states inside a chain are fresh, not stable, and
  have exactly one successor; stable configurations are shared (keyed by their
  canonical status vector, :mod:`semantics.terms`);
* the end of the root leads to one of two final states (root ``done`` / ``failed``),
  which have no successors;
* a reaction that never ends (:class:`semantics.rules.Divergence`) becomes a cycle of
  non-stable states, each with one successor.

Numbering is deterministic: states are numbered as they are first met (chain states in
chain order), stable states are expanded in that order.

Per state, :class:`~semantics.lts.StateInfo` gives ``running`` for every state (chain
states too: it follows the labels), and ``enabled`` / ``blocked`` / ``fed`` for stable
states only (they describe which controller events can happen, and none happens inside
a chain); they are empty in chain states.

Term positions (``Transition.pos``): ``start(x)`` — the leaf that started x; ``stop(x)`` —
the leaf of the stopped instance; a group's ``done``/``fail`` — its leaf in its parent's
term; a controller event — the (first running) leaf that started the controller; the
root's labels — ``None``.

Preemptions: one record per ``#`` decided, with the index of the transition that began
the chain (the controller event; ``start(root)`` for the first reaction). Concurrent
starts: one record per ``start(x)`` emitted while x was already running, with that
transition's index (see :mod:`semantics.rules` for what the semantics does then).

How (the result is the one :func:`semantics.explore_ref.explore_reference` builds from
the plain rules, object for object; ``tests/semantics/test_explore_fast.py`` checks it):

* configurations are Python ints (:mod:`semantics.reaction_memo`): hashing, storing and
  applying a reaction are a few C-level operations;
* reactions are memoised per controller event and read set
  (:class:`~semantics.reaction_memo.ReactionMemo`), so a reaction that only touches one
  branch of ``a1 , … , aN`` is computed once per local situation, not once per product
  configuration;
* a state's annotations depend only on its running set (and the fed inputs), so
  :class:`~semantics.lts.StateInfo` objects are shared between states that are equal,
  and the chain states of one reaction from one running set are derived once;
* transitions go into a :class:`~semantics.lts_table.TransitionTable` (parallel integer
  arrays, equal to the tuple of ``Transition`` objects): a chain is a few ``extend`` calls
  of its derived template (labels, positions, world flags) and two ranges of state
  numbers, not one object per step.

Two engines follow this contract: the compiled one of :mod:`semantics.explore_native`
(``semantics/native/``: the same rules and the same loop in C, several times faster) runs
where it is built; the pure-Python one of this module runs where it is not, where a term
is too deep for it, or where ``DCA_EXPLORER=python`` asks for it. Both give the identical
LTS (``tests/semantics/test_explore_native.py``; ``docs/explorer.md``).
"""

from __future__ import annotations

import os
import time
from collections import deque

from semantics import explore_native
from semantics.enabled import ROOT_STATUS, annotate, event_pos
from semantics.explore_ref import bin_pos, exploring, prepare, progress_display
from semantics.lts import (
    ConcurrentStart,
    Label,
    LabelKind,
    Lts,
    Preemption,
    RootStatus,
    StateInfo,
)
from semantics.lts_table import TransitionTable
from semantics.model import Model
from semantics.reaction_memo import Outcome, ReactionMemo
from semantics.terms import FAILED, IDLE, OK, RUNNING, Layout

_EMPTY: frozenset[str] = frozenset()

#: A controller event of a stable state: instance, ``done``?, its label's id in the
#: transition table, its term position (``-1``: none).
_Event = tuple[int, bool, int, int]


class _Derived:
    """What the explorer derives from one :class:`Outcome`, the reaction to an event of
    controller ``inst`` (``-1``: the first reaction): the labels as ids of the transition
    table (``lab_ids``), their positions (``poss``, ``-1`` for none) and the world flags of
    the chain's transitions (``world``: the event's ``1`` first, if any, then ``0`` s); per
    step of the chain (the event first, if any) the name it adds to (``True``) or removes
    from the running set and the root status code after it (``-1``: unchanged); the
    preemptions and concurrent starts as records relative to the chain. ``chains`` maps a
    running set to the annotations of the chain states from it and the running set at the
    end (kept for cached outcomes)."""

    __slots__ = ("chains", "concurrent", "deltas", "lab_ids", "poss", "preempt", "world")

    def __init__(self, b: _Builder, out: Outcome, inst: int) -> None:
        lay = b.lay
        names = lay.instances
        offset = 0 if inst < 0 else 1
        self.lab_ids = tuple(b.label_id(k, i) for k, i, _pos in out.labels)
        self.poss = tuple(-1 if pos is None else pos for _k, _i, pos in out.labels)
        self.world = bytes(len(out.labels)) if inst < 0 else b"\x01" + bytes(len(out.labels))
        deltas: list[tuple[bool, str, int]] = [] if inst < 0 else [(False, names[inst], -1)]
        for k, i, _pos in out.labels:
            root = -1
            if i == 0:
                root = RUNNING if k is LabelKind.START else OK if k is LabelKind.DONE else FAILED
            deltas.append((k is LabelKind.START, names[i], root))
        self.deltas = tuple(deltas)
        self.preempt = tuple(
            (bin_pos(lay, pe.node), names[lay.group_of[pe.node]], pe.winner) for pe in out.preemptions
        )
        self.concurrent = tuple((offset + ce.at, names[ce.inst], ce.pos) for ce in out.concurrent)
        self.chains: dict[frozenset[str], tuple[tuple[StateInfo, ...], frozenset[str]]] = {}


class _Builder:
    """Mutable accumulator of one exploration (kept apart from the frozen result)."""

    def __init__(self, layout: Layout) -> None:
        self.lay = layout
        self.states: list[StateInfo] = []
        self.table = TransitionTable()
        self.preemptions: list[Preemption] = []
        self.concurrent: list[ConcurrentStart] = []
        self.index: dict[int, int] = {}
        self.queue: deque[tuple[int, int, tuple[_Event, ...]]] = deque()
        self._labels: dict[tuple[LabelKind, int], Label] = {}
        self.inst_index = {p: i for i, p in enumerate(layout.instances)}
        self._sets: dict[frozenset[str], frozenset[str]] = {}
        # Chain state annotations per root status code, then running set.
        self._chain_infos: list[dict[frozenset[str], StateInfo]] = [{} for _ in ROOT_STATUS]
        # Running sets after adding (True) / removing a name, interned.
        self._steps: dict[tuple[frozenset[str], str, bool], frozenset[str]] = {}
        self._stable_infos: dict[
            tuple[int, frozenset[str], frozenset[str]], tuple[StateInfo, tuple[_Event, ...], bool]
        ] = {}
        # Per instance: whether it is bound to one leaf only; an event's position is then
        # that leaf's in every configuration, else that of the first running leaf.
        self._one_leaf = [len(ls) == 1 for ls in layout.inst_leaves]
        self._derived: dict[tuple[object, ...], _Derived] = {}

    # ------------------------------------------------------------ interning
    def label(self, kind: LabelKind, inst: int) -> Label:
        key = (kind, inst)
        lab = self._labels.get(key)
        if lab is None:
            lab = self._labels[key] = Label(kind, self.lay.instances[inst])
        return lab

    def label_id(self, kind: LabelKind, inst: int) -> int:
        """The transition table's id of :meth:`label` ``(kind, inst)``."""
        return self.table.label_id(self.label(kind, inst))

    def chain_info(self, root: int, run: frozenset[str]) -> StateInfo:
        """The (shared) annotation of a chain state: root status code ``root``, ``run`` running."""
        table = self._chain_infos[root]
        info = table.get(run)
        if info is None:
            info = table[run] = StateInfo(False, ROOT_STATUS[root], run)
        return info

    def step(self, run: frozenset[str], name: str, add: bool) -> frozenset[str]:
        """``run`` with ``name`` added or removed (interned: equal sets are one object)."""
        key = (run, name, add)
        nxt = self._steps.get(key)
        if nxt is None:
            nxt = run | {name} if add else run - {name}
            nxt = self._steps[key] = self._sets.setdefault(nxt, nxt)
        return nxt

    # ------------------------------------------------------------ states
    def stable(self, config: int, running: frozenset[str]) -> int:
        """The state of stable ``config``, created (and queued) on first sight. ``running``
        is its set of running paths, which the chain leading here has tracked."""
        sid = self.index.get(config)
        if sid is not None:
            return sid
        return self.new_stable(config, running)

    def new_stable(self, config: int, running: frozenset[str]) -> int:
        """A new stable state (``config`` is not in the index)."""
        lay = self.lay
        sid = len(self.states)
        self.index[config] = sid
        rc = config & 0xFF
        vec = config.to_bytes(lay.size, "little") if lay.feeds else b""
        fed = lay.fed(vec) if lay.feeds else _EMPTY
        key = (rc, running, fed)
        hit = self._stable_infos.get(key)
        if hit is None:
            hit = self._stable_infos[key] = self._annotate(rc, running, fed)
        info, events, fixed = hit
        self.states.append(info)
        if rc == RUNNING:
            if not fixed:
                events = self._positions(config, events)
            self.queue.append((sid, config, events))
        return sid

    def _annotate(
        self, rc: int, running: frozenset[str], fed: frozenset[str]
    ) -> tuple[StateInfo, tuple[_Event, ...], bool]:
        """A stable state's annotation (:func:`semantics.enabled.annotate`) and its events with
        their label ids and positions, and whether the positions are the same in every
        configuration."""
        lay = self.lay
        run = self._sets.setdefault(running, running)
        info, base = annotate(lay, rc, run, self._sets.setdefault(fed, fed), self.inst_index)
        events: list[_Event] = []
        fixed = True
        for x, ok in base:
            one = self._one_leaf[x]
            fixed = fixed and one
            leaf_pos = lay.pos[lay.inst_leaves[x][0]] if one else None
            pos = -1 if leaf_pos is None else leaf_pos
            events.append((x, ok, self.label_id(LabelKind.DONE if ok else LabelKind.FAIL, x), pos))
        return info, tuple(events), fixed

    def _positions(self, config: int, events: tuple[_Event, ...]) -> tuple[_Event, ...]:
        """``events`` with each position that of the instance's first running leaf."""
        lay = self.lay
        vec = config.to_bytes(lay.size, "little")
        out: list[_Event] = []
        for x, ok, lab, pos in events:
            if not self._one_leaf[x]:
                p = event_pos(lay, vec, x)
                pos = -1 if p is None else p
            out.append((x, ok, lab, pos))
        return tuple(out)

    # ------------------------------------------------------------ chains
    def derive(self, out: Outcome, inst: int) -> _Derived:
        """The derived form of ``out``, the reaction to an event of controller ``inst`` (``-1``:
        the first reaction); kept in its ``note`` when the memo keeps ``out``, and shared by
        the cached outcomes of the same event with the same labels and records (reactions
        that read different neighbours but do the same), so that their chain states are too."""
        d: _Derived | None = out.note
        if d is None:
            if not out.cached:
                return _Derived(self, out, inst)
            key = (inst, out.labels, out.preemptions, out.concurrent)
            d = self._derived.get(key)
            if d is None:
                d = self._derived[key] = _Derived(self, out, inst)
            out.note = d
        return d

    def chain_states(
        self, d: _Derived, root: int, run: frozenset[str]
    ) -> tuple[tuple[StateInfo, ...], frozenset[str]]:
        """The annotations of the chain states from root status code ``root`` and running set
        ``run``, and the running set at the end."""
        infos: list[StateInfo] = []
        deltas = d.deltas
        step, info = self.step, self.chain_info
        last = len(deltas) - 1
        for j, (add, name, new_root) in enumerate(deltas):
            run = step(run, name, add)
            if new_root >= 0:
                root = new_root
            if j < last:
                infos.append(info(root, run))
        return tuple(infos), run

    def chain(self, src: int, out: Outcome) -> None:
        """Add the chain of the first reaction ``out`` from ``src``, to its stable configuration
        or, for a divergent reaction, back into the chain."""
        d = self.derive(out, -1)
        states, tt = self.states, self.table
        infos, run = self.chain_states(d, IDLE, states[src].running)
        chain_start = len(tt)
        base = len(states)
        states.extend(infos)
        if out.cycle_start is None:
            dst = self.stable(out.bits, run)
        else:
            back = out.cycle_start - 1
            dst = base + back if back >= 0 else src
        k = len(d.lab_ids)
        if k:
            # src, base, …, base+k-2 → base, …, base+k-2, dst
            tt.src.append(src)
            tt.src.extend(range(base, base + k - 1))
            tt.dst.extend(range(base, base + k - 1))
            tt.dst.append(dst)
            tt.label.extend(d.lab_ids)
            tt.pos.extend(d.poss)
            tt.world.extend(d.world)
        self.records(d, chain_start)

    def expand(self, sid: int, config: int, events: tuple[_Event, ...], memo: ReactionMemo) -> None:
        """Add the chain of every event of stable state ``sid`` (configuration ``config``):
        the event, then its reaction's labels, to the next stable configuration or, for a
        divergent reaction, back into the chain. The hot loop of the explorer."""
        states, index, tables, tt = self.states, self.index, memo.tables, self.table
        src, dsts, labs, poss, world = tt.src, tt.dst, tt.label, tt.pos, tt.world
        run = states[sid].running
        live = config & ~(config >> 1)  # bit 0 of a node's byte: it runs
        for x, ok, evlab, evpos in events:
            # The memo's lookup, inlined (ReactionMemo.event on a miss).
            em = tables[2 * x + ok]
            out = None if em is None else em.table.get((config & em.mask) | (live & em.rmask))
            if out is None:
                out = memo.event(config, x, ok)
            elif em is not None:
                em.hits += 1
            d: _Derived | None = out.note
            if d is None:
                d = self.derive(out, x)
            hit = d.chains.get(run)
            if hit is None:
                hit = self.chain_states(d, RUNNING, run)
                if out.cached:
                    d.chains[run] = hit
            infos, drun = hit
            base = len(states)
            k = len(infos)
            if k:
                states.extend(infos)
            if out.cycle_start is None:
                dc = (config & out.keep) | out.bits
                dst = index.get(dc)
                if dst is None:
                    dst = self.new_stable(dc, drun)
            else:
                dst = base + out.cycle_start
            if d.preempt or d.concurrent:
                self.records(d, len(src))
            # sid, base, …, base+k-1 → base, …, base+k-1, dst: the event, then the reaction.
            src.append(sid)
            if k:
                r = range(base, base + k)
                src.extend(r)
                dsts.extend(r)
            dsts.append(dst)
            labs.append(evlab)
            labs.extend(d.lab_ids)
            poss.append(evpos)
            poss.extend(d.poss)
            world.extend(d.world)

    def records(self, d: _Derived, chain_start: int) -> None:
        """The preemption and concurrent-start records of a chain beginning at ``chain_start``."""
        for ppos, group, winner in d.preempt:
            self.preemptions.append(Preemption(chain_start, ppos, group, winner))
        for at, name, cpos in d.concurrent:
            self.concurrent.append(ConcurrentStart(chain_start + at, name, cpos))


#: The environment variable that chooses the engine: ``python`` forces the pure-Python
#: engine below, ``native`` requires the compiled one, ``auto`` (or unset) takes the
#: compiled one wherever :func:`semantics.explore_native.supports` the layout.
ENGINE_VARIABLE = "DCA_EXPLORER"
_ENGINES = ("auto", "native", "python")


def engine_choice() -> str:
    """The engine :data:`ENGINE_VARIABLE` asks for (``auto``, ``native`` or ``python``);
    ``ValueError`` naming the variable for anything else."""
    choice = os.environ.get(ENGINE_VARIABLE, "auto").strip().lower() or "auto"
    if choice not in _ENGINES:
        raise ValueError(
            f"{ENGINE_VARIABLE}={os.environ[ENGINE_VARIABLE]!r} is not an explorer engine: "
            f"use one of {', '.join(_ENGINES)} (or leave it unset)"
        )
    return choice


def engine_for(lay: Layout | None = None) -> str:
    """The engine :func:`explore` runs (``native`` or ``python``) under the current
    :data:`ENGINE_VARIABLE`, for ``lay`` (``None``: for a layout the native engine takes).
    ``native`` when the extension is not built (or cannot take ``lay``) is a ``ValueError``
    that says how to build it."""
    choice = engine_choice()
    if choice == "python":
        return "python"
    ok = explore_native.available() if lay is None else explore_native.supports(lay)
    if ok:
        return "native"
    if choice == "native":
        why = (
            "the extension semantics._explore_native is not built (`pip install -e .` builds it; it "
            "needs a C compiler and the Python headers)"
            if not explore_native.available()
            else f"the term is nested {lay.depth if lay else '?'} deep, past the native engine's "
            f"{explore_native.MAX_DEPTH}"
        )
        raise ValueError(f"{ENGINE_VARIABLE}=native, but {why}; unset it to use the Python engine")
    return "python"


def explore(
    model: Model,
    root: str | None = None,
    *,
    max_states: int = 1_000_000,
    progress: bool = False,
) -> Lts:
    """The LTS of ``model`` from ``root`` (default: ``model.roots[0]``), breadth-first.

    Exploration stops expanding once ``max_states`` states exist (the stable state being
    expanded is finished, so the count may pass the limit by its chains); the result then
    has ``complete=False`` and the stable states left unexpanded have no transitions.
    ``progress=True`` shows a progress bar (states, states/s) on stderr. Raises ``ValueError`` when the
    root is not a group instance of the model.

    The native engine (:mod:`semantics.explore_native`) explores where the extension is
    built and :data:`ENGINE_VARIABLE` does not say ``python`` (:func:`engine_for`), this
    module's engine elsewhere; both give the identical LTS (``docs/explorer.md``).
    """
    lay, root = prepare(model, root, max_states)
    with exploring(lay):
        if engine_for(lay) == "native":
            return explore_native.explore_native(lay, root, max_states, progress)[0]
        return _explore(lay, root, max_states, progress)


def _explore(lay: Layout, root: str, max_states: int, progress: bool) -> Lts:
    memo = ReactionMemo(lay)
    b = _Builder(lay)

    # State 0: the idle root; its chain is the first reaction.
    b.states.append(StateInfo(stable=False, root=RootStatus.IDLE))
    b.chain(0, memo.initial())

    complete = True
    t0 = time.perf_counter()
    expand, queue, states = b.expand, b.queue, b.states
    with progress_display(progress) as bar:
        task = bar.add_task("explore", states=0, rate=0.0) if bar is not None else None
        popped = 0
        while queue:
            if len(states) >= max_states:
                complete = False
                break
            sid, config, events = queue.popleft()
            expand(sid, config, events, memo)
            popped += 1
            if bar is not None and task is not None and popped % 512 == 0:
                dt = max(time.perf_counter() - t0, 1e-9)
                bar.update(task, states=len(states), rate=len(states) / dt)

    return Lts(
        root=root,
        initial=0,
        states=tuple(states),
        transitions=b.table,
        preemptions=tuple(b.preemptions),
        concurrent_starts=tuple(b.concurrent),
        complete=complete,
    )


__all__ = ["ENGINE_VARIABLE", "engine_choice", "engine_for", "explore"]
