"""The native flat explorer: the C engine of ``semantics/native/`` behind :func:`explore_native`.

The extension ``semantics._explore_native`` explores a :class:`~semantics.terms.Layout`
exactly as :func:`semantics.explore.explore` does (``docs/explorer.md``): its reactor is
``semantics/rules.py`` transliterated rule by rule, its breadth-first loop is
``semantics/explore.py``'s. This module hands it the layout as flat ``array('i')`` tables
and turns what it returns (integer arrays) into the same :class:`~semantics.lts.Lts`:

* the transitions go straight into a :class:`~semantics.lts_table.TransitionTable` (label
  ids are given in order of first appearance, as :meth:`TransitionTable.of` numbers them);
* every state comes back as an *info id*; each distinct annotation is made once here —
  a chain state's ``StateInfo(False, root, running)``, a stable state's with the enabled
  and blocked controllers the engine found — and the states tuple by indexing;
* which events a running controller has is :func:`semantics.enabled.controller_events`,
  the one statement of the rule, which the engine calls back once per (instance, fed
  set); it composes the answers as :func:`semantics.enabled.stable_events` does (instances
  in pre-order, ``done`` before ``fail``), and ``tests/semantics/test_explore_native.py``
  holds every annotation equal to :func:`semantics.enabled.annotate`'s, through the
  reference explorer;
* preemption and concurrent-start records get their positions and names here.

:func:`available` says whether the extension was built (``pip install -e .`` builds it;
it is optional, see ``setup.py``); :func:`supports` whether a layout suits it (the C
reactor recurses along the term, so a term nested deeper than :data:`MAX_DEPTH` stays on
the Python engine, which has no such limit).
"""

from __future__ import annotations

import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from semantics.enabled import ROOT_STATUS, controller_events
from semantics.explore_ref import bin_pos, progress_display
from semantics.lts import ConcurrentStart, Label, LabelKind, Lts, Preemption, Side, StateInfo
from semantics.lts_table import TransitionTable
from semantics.terms import K_DIS, Layout

try:
    from semantics import _explore_native
except ImportError:  # not built (no compiler at install time): the Python engine runs
    _explore_native = None  # type: ignore[assignment]
_native = _explore_native

__all__ = ["MAX_DEPTH", "NativeStats", "available", "explore_native", "layout_tables", "supports"]

#: Label kinds by the engine's codes (``L_*`` in ``semantics/native/native.h``).
_LABEL_KINDS = (LabelKind.START, LabelKind.STOP, LabelKind.DONE, LabelKind.FAIL)
#: ``#`` winners by the engine's codes (``W_*``).
_SIDES = (Side.LEFT, Side.RIGHT)
_EMPTY: frozenset[str] = frozenset()
#: The deepest term nesting (:attr:`Layout.depth`) the C reactor is given: it recurses once
#: or twice per level, so this bounds its stack to about a megabyte (a thread has 8 MiB).
MAX_DEPTH = 5_000


@dataclass(frozen=True)
class NativeStats:
    """What one native exploration held: ``table_bytes`` for its own tables (the set of
    stable configurations, the interned running sets and annotations), ``output_bytes``
    for the LTS arrays it returned (before they became Python objects); ``stable`` stable
    configurations."""

    table_bytes: int
    output_bytes: int
    stable: int


def available() -> bool:
    """Whether the extension is built and importable."""
    return _native is not None


def supports(lay: Layout) -> bool:
    """Whether the native engine takes ``lay`` (built, and the term not too deep)."""
    return _native is not None and lay.depth <= MAX_DEPTH


def _ints(values: Sequence[int]) -> array[int]:
    return array("i", values)


def _rows(rows: Sequence[Sequence[int]]) -> tuple[array[int], array[int]]:
    """Rows of ints as (offsets, concatenation): row ``i`` is ``flat[off[i]:off[i+1]]``."""
    off = [0]
    flat: list[int] = []
    for r in rows:
        flat.extend(r)
        off.append(len(flat))
    return _ints(off), _ints(flat)


def layout_tables(lay: Layout) -> tuple[tuple[array[int], ...], list[str]]:
    """The layout as the engine's tables (``nlayout_load`` in ``semantics/native/layout.c``,
    in that order) and the fed ports by id."""
    ports: list[str] = []
    port_id: dict[str, int] = {}
    for f in lay.feeds:
        if f.port not in port_id:
            port_id[f.port] = len(ports)
            ports.append(f.port)
    il_off, il = _rows(lay.inst_leaves)
    fa_off, fa = _rows([f.activators for f in lay.feeds])
    fs_off, fs = _rows([f.sources for f in lay.feeds])
    tables = (
        _ints(lay.kind),
        _ints(lay.left),
        _ints(lay.right),
        _ints(lay.end),
        _ints(lay.up),
        _ints(lay.owner),
        _ints(lay.inst),
        _ints([-1 if p is None else p for p in lay.pos]),
        _ints([1 if g else 0 for g in lay.inst_is_group]),
        _ints(lay.term_root),
        _ints(lay.region_end),
        il_off,
        il,
        fa_off,
        fa,
        fs_off,
        fs,
        _ints([port_id[f.port] for f in lay.feeds]),
    )
    return tables, ports


def _from_bytes(data: Any) -> array[int]:
    """The int32 array of buffer ``data``."""
    a = array("i")
    a.frombytes(data)
    return a


class _Annotations:
    """The engine's callback: :meth:`flags` answers whether running instance ``x`` may do
    ``done`` or ``fail`` or is blocked, with the fed set ``fed_id`` — it is
    :func:`semantics.enabled.controller_events` itself, asked once per (instance, fed set)."""

    def __init__(self, lay: Layout, ports: list[str]) -> None:
        self.lay = lay
        self.ports = ports
        self.feds: dict[int, frozenset[str]] = {}

    def fed(self, fed_id: int, fed: Sequence[int]) -> frozenset[str]:
        """Fed set ``fed_id`` (its ports ``fed`` by id), made the first time."""
        fset = self.feds.get(fed_id)
        if fset is None:
            fset = self.feds[fed_id] = frozenset(self.ports[p] for p in fed) if fed else _EMPTY
        return fset

    def flags(self, x: int, fed_id: int, fed: tuple[int, ...]) -> tuple[bool, bool, bool]:
        return controller_events(self.lay, x, self.fed(fed_id, fed))


def _records(
    lay: Layout, pre: Any, con: array[int]
) -> tuple[tuple[Preemption, ...], tuple[ConcurrentStart, ...]]:
    """The preemption records (int32 pairs: transition, ``2 * node + winner`` of the ``#``)
    and the concurrent-start records (triples: transition, instance, position or ``-1``) as
    objects.

    There is about one preemption per stable state, too many to make through the
    dataclass's ``__init__``: the engine makes each with the instance dict ``__init__``
    would give it, ``transition`` plus its ``#``'s fields (``tests/semantics/test_explore_native.py``
    compares them with the reference's records)."""
    assert _native is not None
    names = lay.instances
    templates: list[dict[str, object] | None] = [None] * (2 * lay.size)
    for node in range(lay.size):
        if lay.kind[node] == K_DIS:
            for w, side in enumerate(_SIDES):
                group = names[lay.group_of[node]]
                templates[2 * node + w] = {"pos": bin_pos(lay, node), "group": group, "winner": side}
    preemptions: tuple[Preemption, ...] = _native.instances(Preemption, "transition", templates, pre)
    concurrent = tuple(
        ConcurrentStart(con[k], names[con[k + 1]], None if con[k + 2] < 0 else con[k + 2])
        for k in range(0, len(con), 3)
    )
    return preemptions, concurrent


def explore_native(lay: Layout, root: str, max_states: int, progress: bool) -> tuple[Lts, NativeStats]:
    """The LTS of ``lay`` (root ``root``) by the native engine, as
    :func:`semantics.explore.explore` defines it, and what the engine held. The caller
    checks :func:`supports` first."""
    if _native is None:
        raise RuntimeError("the native explorer is not built (pip install -e . builds it; see setup.py)")
    tables, ports = layout_tables(lay)
    ann = _Annotations(lay, ports)
    t0 = time.perf_counter()
    with progress_display(progress) as bar:
        report: Callable[[int], None] | None = None
        if bar is not None:
            task = bar.add_task("explore", states=0, rate=0.0)

            def update(states: int) -> None:
                dt = max(time.perf_counter() - t0, 1e-9)
                bar.update(task, states=states, rate=states / dt)

            report = update
        # What the engine makes the states of (objects.c): StateInfos, with the root statuses
        # by code, the instances' paths and the ports' names.
        statuses = tuple(ROOT_STATUS[c] for c in range(len(ROOT_STATUS)))
        objects = (StateInfo, statuses, lay.instances, tuple(ports))
        # An exception that stops the engine (a signal handler's: Ctrl-C, the memory limit of
        # dcaverify.limits) carries the number of states it held as `states_held`.
        out = _native.explore(tables, len(ports), ann.flags, max_states, report, objects)
    try:
        lts = _lts(lay, root, out)
    except BaseException as exc:
        exc.states_held = len(out["states"])  # type: ignore[attr-defined]
        raise
    return lts, NativeStats(out["table_bytes"], out["output_bytes"], out["stable"])


def _lts(lay: Layout, root: str, out: dict[str, object]) -> Lts:
    """The :class:`Lts` of the engine's arrays ``out``."""
    assert _native is not None

    def data(key: str) -> Any:
        """Array ``key``: a read-only buffer of the engine's memory (no copy), or a number."""
        return out[key]

    names = lay.instances
    states: tuple[StateInfo, ...] = data("states")

    table = TransitionTable()
    labs = _from_bytes(data("labels"))
    for k in range(0, len(labs), 2):
        table.label_id(Label(_LABEL_KINDS[labs[k]], names[labs[k + 1]]))
    table.src.frombytes(data("src"))
    table.dst.frombytes(data("dst"))
    table.label.frombytes(data("label"))
    table.pos.frombytes(data("pos"))
    table.world.extend(data("world"))

    preemptions, concurrent = _records(lay, data("preempt"), _from_bytes(data("concurrent")))
    complete = out["complete"]
    assert isinstance(complete, bool)
    return Lts(
        root=root,
        initial=0,
        states=states,
        transitions=table,
        preemptions=preemptions,
        concurrent_starts=concurrent,
        complete=complete,
    )
