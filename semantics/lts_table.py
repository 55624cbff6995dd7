"""Compact storage of an LTS's transitions: parallel integer arrays, objects made on demand.

A :class:`TransitionTable` is a ``Sequence[Transition]`` equal, element for element, to
the tuple of :class:`~semantics.lts.Transition` s it stands for, stored as

* ``src``, ``dst``: ``array('i')`` of state numbers;
* ``label``: ``array('i')`` of indices into ``labels`` (each distinct label once);
* ``pos``: ``array('i')`` of term positions, ``-1`` for none;
* ``world``: a ``bytearray`` of ``0``/``1``.

That is 17 bytes per transition where a ``Transition`` object in a tuple costs ~70, and
the explorer fills it with a few ``extend`` calls per chain instead of one object per
step. Code that walks the graph reads the arrays (:attr:`semantics.lts.Lts.table`);
``table[i]`` makes the one ``Transition`` asked for (until a quarter of them have been asked
for one by one), and iterating (or anything that needs them all) makes the whole tuple
once and keeps it, so callers that use objects
pay what they paid when the LTS held the tuple, and only they do.

Equality and hashing are those of the tuple (a table equals a tuple of the same
transitions and another table of the same transitions, however their labels are
numbered), so an :class:`~semantics.lts.Lts` holding a table equals one holding the tuple.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, overload

if TYPE_CHECKING:
    from semantics.lts import Label, Transition

__all__ = ["TransitionTable"]


class TransitionTable(Sequence["Transition"]):
    """Transitions as parallel arrays (see the module docstring). Mutable only while the
    explorer fills it (:meth:`label_id`, the arrays' ``append``/``extend``); frozen in
    effect once an :class:`~semantics.lts.Lts` holds it."""

    __slots__ = ("_index", "_made", "_objects", "dst", "label", "labels", "pos", "src", "world")

    def __init__(self) -> None:
        self.src = array("i")
        self.dst = array("i")
        self.label = array("i")
        self.pos = array("i")
        self.world = bytearray()
        self.labels: list[Label] = []
        self._index: dict[Label, int] = {}
        self._objects: tuple[Transition, ...] | None = None
        self._made = 0  # objects made one at a time so far (see __getitem__)

    @classmethod
    def of(cls, transitions: Iterable[Transition]) -> TransitionTable:
        """The table of ``transitions`` (in their order)."""
        if isinstance(transitions, TransitionTable):
            return transitions
        table = cls()
        lid = table.label_id
        src, dst, label, pos, world = table.src, table.dst, table.label, table.pos, table.world
        objects = tuple(transitions)
        for t in objects:
            src.append(t.src)
            dst.append(t.dst)
            label.append(lid(t.label))
            pos.append(-1 if t.pos is None else t.pos)
            world.append(t.world)
        table._objects = objects
        return table

    def label_id(self, label: Label) -> int:
        """The index of ``label`` in :attr:`labels`, added on first use."""
        i = self._index.get(label)
        if i is None:
            i = self._index[label] = len(self.labels)
            self.labels.append(label)
        return i

    # ------------------------------------------------------------ Sequence
    def __len__(self) -> int:
        return len(self.src)

    @overload
    def __getitem__(self, i: int) -> Transition: ...
    @overload
    def __getitem__(self, i: slice) -> tuple[Transition, ...]: ...
    def __getitem__(self, i: int | slice) -> Transition | tuple[Transition, ...]:
        if self._objects is not None:
            return self._objects[i]
        if isinstance(i, slice):
            return tuple(self._make(j) for j in range(*i.indices(len(self.src))))
        # A caller that indexes transition after transition (a walk over objects) gets the
        # whole tuple once it has asked for a quarter of them: making them one at a time is
        # several times dearer than a tuple lookup, and this bounds what it pays.
        self._made += 1
        if self._made > 64 + len(self.src) // 4:
            return self.objects[i]
        if i < 0:
            i += len(self.src)
        return self._make(i)

    def _make(self, i: int) -> Transition:
        from semantics.lts import new_transition

        p = self.pos[i]
        return new_transition(
            self.src[i], self.labels[self.label[i]], self.dst[i], None if p < 0 else p, bool(self.world[i])
        )

    @property
    def objects(self) -> tuple[Transition, ...]:
        """Every transition as an object, made once and kept."""
        if self._objects is None:
            from semantics.lts import new_transition

            labels = [self.labels[i] for i in self.label]
            poss = [None if p < 0 else p for p in self.pos]
            worlds = [w == 1 for w in self.world]
            self._objects = tuple(map(new_transition, self.src, labels, self.dst, poss, worlds))
        return self._objects

    def __iter__(self) -> Iterator[Transition]:
        return iter(self.objects)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, TransitionTable):
            if self is other:
                return True
            return (
                self.src == other.src
                and self.dst == other.dst
                and self.pos == other.pos
                and self.world == other.world
                and [self.labels[i] for i in self.label] == [other.labels[i] for i in other.label]
            )
        if isinstance(other, Sequence):
            return len(other) == len(self) and self.objects == tuple(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.objects)

    def __repr__(self) -> str:
        return f"TransitionTable({len(self)} transitions, {len(self.labels)} labels)"
