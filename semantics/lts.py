"""The labelled transition system of a spec (``docs/language.md`` §3, §4.5).

States are integers ``0 .. len(states)-1``; :attr:`Lts.states` annotates each with
what the checks need (running instances, blocked controllers, the root's status).
Transitions carry the §3 label and the term position (:attr:`semantics.model.Model.positions`)
of the term node that caused them, so witnesses map back to source lines.

The LTS is built from stable configurations: from each, every enabled controller
event ``e`` starts a chain ``e, r1, …, rk`` (its reaction) that ends in the next stable
configuration; states inside a chain are not stable and have exactly one successor.
The root's ``done``/``fail`` leads to a final state (no successors).

:attr:`Lts.transitions` is a sequence of :class:`Transition` s: a tuple, or (from the
explorer) a :class:`~semantics.lts_table.TransitionTable` equal to that tuple, which holds
them as integer arrays and makes objects on demand. Walks over the graph read
:attr:`Lts.table` (the arrays) and :attr:`Lts.out` / :attr:`Lts.into`.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

from semantics.gcpause import gc_paused
from semantics.lts_table import TransitionTable


class LabelKind(enum.Enum):
    """The closed vocabulary of labels. ``TAU`` is the internal action."""

    START = "start"
    STOP = "stop"
    DONE = "done"
    FAIL = "fail"
    TAU = "tau"


@dataclass(frozen=True, order=True, slots=True)
class Label:
    """``start(x)``, ``stop(x)``, ``done(x)``, ``fail(x)`` or ``tau`` (``instance == ""``)."""

    kind: LabelKind
    instance: str = ""

    def __str__(self) -> str:
        if self.kind is LabelKind.TAU:
            return "tau"
        return f"{self.kind.value}({self.instance})"

    @staticmethod
    def parse(text: str) -> Label:
        """Inverse of ``str``; raises ``ValueError`` on anything else."""
        text = text.strip()
        if text == "tau":
            return Label(LabelKind.TAU)
        for kind in (LabelKind.START, LabelKind.STOP, LabelKind.DONE, LabelKind.FAIL):
            prefix = kind.value + "("
            if text.startswith(prefix) and text.endswith(")") and len(text) > len(prefix) + 1:
                return Label(kind, text[len(prefix) : -1])
        raise ValueError(f"not a DCA label: {text!r}")


class RootStatus(enum.Enum):
    IDLE = "idle"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"

    @property
    def ended(self) -> bool:
        return self in (RootStatus.DONE, RootStatus.FAILED)


@dataclass(frozen=True, slots=True)
class StateInfo:
    """What a state is. ``running``: paths of running instances (controllers and groups).
    ``enabled``: running controllers that can do ``done`` now. ``blocked``: running
    controllers whose type could end but an input they ``need`` is not fed (§4.3/§4.4).
    ``fed``: input ports (``"path.Port"``) fed in this state."""

    stable: bool
    root: RootStatus
    running: frozenset[str] = frozenset()
    enabled: frozenset[str] = frozenset()
    blocked: frozenset[str] = frozenset()
    fed: frozenset[str] = frozenset()


@dataclass(frozen=True, slots=True)
class Transition:
    src: int
    label: Label
    dst: int
    pos: int | None = None  # term position that caused it (controller events: the leaf that started it)
    world: bool = False  # True for a controller event (an event from the world that starts a chain)


_new_object = object.__new__
_SET_SRC, _SET_LABEL, _SET_DST, _SET_POS, _SET_WORLD = (
    getattr(Transition, f).__set__ for f in ("src", "label", "dst", "pos", "world")
)


def new_transition(src: int, label: Label, dst: int, pos: int | None, world: bool) -> Transition:
    """Equal to ``Transition(src, label, dst, pos, world)``, in about half the time: the
    frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``, this
    sets the slots directly (the explorer creates one per transition, millions of them)."""
    t = _new_object(Transition)
    _SET_SRC(t, src)
    _SET_LABEL(t, label)
    _SET_DST(t, dst)
    _SET_POS(t, pos)
    _SET_WORLD(t, world)
    return t


class Side(enum.Enum):
    LEFT = "left"
    RIGHT = "right"


@dataclass(frozen=True)
class Preemption:
    """A ``P # Q`` at term position ``pos`` of group ``group`` was decided by transition
    index ``transition``: ``winner`` ended first and the other side was aborted."""

    transition: int
    pos: int
    group: str
    winner: Side


@dataclass(frozen=True)
class ConcurrentStart:
    """Transition index ``transition`` started ``instance`` while it was already running."""

    transition: int
    instance: str
    pos: int | None


@dataclass(frozen=True)
class Lts:
    """A spec's LTS, for one root."""

    root: str
    initial: int
    states: tuple[StateInfo, ...]
    # A tuple, or the explorer's compact :class:`~semantics.lts_table.TransitionTable` (equal
    # to the tuple of the same transitions); graph walks read :attr:`table`.
    transitions: Sequence[Transition]
    preemptions: tuple[Preemption, ...] = ()
    concurrent_starts: tuple[ConcurrentStart, ...] = ()
    complete: bool = True  # False when exploration stopped at its state limit

    @property
    def n_states(self) -> int:
        return len(self.states)

    @cached_property
    def table(self) -> TransitionTable:
        """The transitions as parallel integer arrays (``src``, ``dst``, ``label``, ``pos``,
        ``world``): what a walk over the graph reads, without a ``Transition`` object each."""
        return TransitionTable.of(self.transitions)

    @cached_property
    def out(self) -> tuple[tuple[int, ...], ...]:
        """Outgoing transition indices per state."""
        return _rows(self.n_states, self.table.src)

    @cached_property
    def into(self) -> tuple[tuple[int, ...], ...]:
        """Incoming transition indices per state."""
        return _rows(self.n_states, self.table.dst)

    def shortest_path(self, targets: Sequence[int] | frozenset[int] | set[int]) -> list[int] | None:
        """Transition indices of a shortest path from the initial state to any target state
        (``[]`` if the initial state is one), or ``None`` if none is reachable."""
        goal = set(targets)
        if self.initial in goal:
            return []
        parent: dict[int, int] = {self.initial: -1}
        frontier = [self.initial]
        out, dsts, srcs = self.out, self.table.dst, self.table.src
        while frontier:
            nxt: list[int] = []
            for s in frontier:
                for ti in out[s]:
                    d = dsts[ti]
                    if d in parent:
                        continue
                    parent[d] = ti
                    if d in goal:
                        path: list[int] = []
                        cur = d
                        while cur != self.initial:
                            t = parent[cur]
                            path.append(t)
                            cur = srcs[t]
                        return path[::-1]
                    nxt.append(d)
            frontier = nxt
        return None

    def trace(self, path: Sequence[int]) -> list[str]:
        table = self.table
        return [str(table.labels[table.label[t]]) for t in path]


@gc_paused()  # one list per state, none freed: see semantics.gcpause
def _rows(n: int, key: Sequence[int]) -> tuple[tuple[int, ...], ...]:
    """Per state ``0 .. n-1``, the indices ``i`` with ``key[i]`` that state, in order."""
    table: list[list[int]] = [[] for _ in range(n)]
    appends = [row.append for row in table]
    for i, s in enumerate(key):
        appends[s](i)
    return tuple(map(tuple, table))
