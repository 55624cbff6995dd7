"""Reaction chains: the part of an LTS between two stable configurations.

A controller event starts a chain of supervisor reactions (``start``/``stop``/``done``/
``fail`` of instances) that ends in the next stable configuration; every state inside a
chain is not stable and has exactly one successor (:mod:`semantics.lts`). A reaction that
never ends (``e :; f`` with two empty groups) is a *divergence*: the explorer closes the
chain into a cycle of non-stable states (``docs/decisions.md``, "Divergent reactions"), in
which no controller event can take part, because controllers act only in stable
configurations. :func:`settle` follows a chain to its stable end, or to that cycle, so a
witness through a divergence is a finite lasso instead of an endless trace.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from semantics.lts import Lts

__all__ = ["Settled", "chain_from", "is_divergent", "settle"]


@dataclass(frozen=True)
class Settled:
    """Where a chain goes: the transitions ``path`` up to a stable state (``cycle`` empty), or
    up to a divergent reaction, whose cycle of non-stable states is ``cycle`` (repeated for ever)."""

    path: tuple[int, ...]
    cycle: tuple[int, ...] = ()

    @property
    def diverges(self) -> bool:
        return bool(self.cycle)


def settle(lts: Lts, state: int) -> Settled:
    """Follow the chain from ``state`` until a stable state, a dead end (the unexplored
    frontier of a partial LTS) or a state seen before (a divergence)."""
    path: list[int] = []
    seen: dict[int, int] = {state: 0}  # state -> how many steps of ``path`` precede it
    cur = state
    states, out, dsts = lts.states, lts.out, lts.table.dst
    while not states[cur].stable and out[cur]:
        ti = out[cur][0]
        path.append(ti)
        cur = dsts[ti]
        if cur in seen:
            k = seen[cur]
            return Settled(tuple(path[:k]), tuple(path[k:]))
        seen[cur] = len(path)
    return Settled(tuple(path))


def chain_from(lts: Lts, first: int) -> list[int]:
    """The transitions of the chain that begins with transition ``first``: up to its stable
    end, or once round the cycle of a divergent reaction."""
    rest = settle(lts, lts.table.dst[first])
    return [first, *rest.path, *rest.cycle]


def is_divergent(lts: Lts, states: Iterable[int]) -> bool:
    """Whether ``states`` (a component, non-empty) holds no stable state: a run that stays
    there is a reaction that never ends, with no controller event taking part."""
    return not any(lts.states[s].stable for s in states)
