"""A generic, label-as-string LTS: what minimisation, equivalence and the file formats share.

:class:`semantics.lts.Lts` carries everything the checks need (state information, term
positions); the algorithms here need only states, labels and transitions, and must also
work on LTSs read from ``.aut`` files. :func:`from_lts` forgets the rest.

The internal action is the label :data:`TAU` (``"tau"``, as mCRL2 and the ``.aut`` export
write it); every other label is visible.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cached_property

from semantics.lts import Lts

TAU = "tau"

GenericTransition = tuple[int, str, int]


@dataclass(frozen=True)
class GenericLts:
    """States ``0 .. n_states-1``, an initial state, and ``(src, label, dst)`` transitions.

    Invariant (checked by :meth:`validate`): ``0 <= initial < n_states`` and every
    transition's endpoints are states.
    """

    initial: int
    n_states: int
    transitions: tuple[GenericTransition, ...]

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first broken invariant."""
        if self.n_states < 1:
            raise ValueError("an LTS has at least one state (its initial state)")
        if not 0 <= self.initial < self.n_states:
            raise ValueError(f"initial state {self.initial} is not a state (0..{self.n_states - 1})")
        for i, (s, _a, t) in enumerate(self.transitions):
            if not (0 <= s < self.n_states and 0 <= t < self.n_states):
                raise ValueError(
                    f"transition {i} ({s}, {_a!r}, {t}) leaves the states 0..{self.n_states - 1}"
                )

    @cached_property
    def out(self) -> tuple[tuple[tuple[str, int], ...], ...]:
        """``out[s]``: the ``(label, dst)`` pairs leaving ``s``, in transition order."""
        table: list[list[tuple[str, int]]] = [[] for _ in range(self.n_states)]
        for s, a, t in self.transitions:
            table[s].append((a, t))
        return tuple(tuple(row) for row in table)

    @cached_property
    def labels(self) -> frozenset[str]:
        return frozenset(a for _s, a, _t in self.transitions)

    def reachable(self) -> GenericLts:
        """The part reachable from the initial state, renumbered breadth-first (initial = 0)."""
        order = [self.initial]
        index = {self.initial: 0}
        i = 0
        while i < len(order):
            for _a, t in self.out[order[i]]:
                if t not in index:
                    index[t] = len(order)
                    order.append(t)
            i += 1
        trans = tuple((index[s], a, index[t]) for s, a, t in self.transitions if s in index)
        return GenericLts(0, len(order), trans)

    def relabel(self, fn: Callable[[str], str]) -> GenericLts:
        """Apply ``fn`` to every label (``fn`` may map labels to :data:`TAU` to hide them)."""
        return GenericLts(self.initial, self.n_states, tuple((s, fn(a), t) for s, a, t in self.transitions))

    def hide(self, labels: Iterable[str]) -> GenericLts:
        """Rename the given labels to :data:`TAU`."""
        hidden = frozenset(labels)
        return self.relabel(lambda a: TAU if a in hidden else a)


def from_lts(lts: Lts) -> GenericLts:
    """Forget everything but states, labels (``str(label)``, ``tau`` for internal) and transitions."""
    return GenericLts(
        initial=lts.initial,
        n_states=max(1, lts.n_states),
        transitions=tuple((t.src, str(t.label), t.dst) for t in lts.transitions),
    )


def disjoint_union(a: GenericLts, b: GenericLts) -> tuple[GenericLts, int]:
    """``a`` followed by ``b`` shifted by ``a.n_states``; returns the union and the shift.
    The union's initial state is ``a``'s."""
    k = a.n_states
    trans = a.transitions + tuple((s + k, l, t + k) for s, l, t in b.transitions)
    return GenericLts(a.initial, a.n_states + b.n_states, trans), k
