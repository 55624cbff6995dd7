"""Strong bisimulation (Milner, "Communication and Concurrency", 1989; Park 1981).

Two states are strongly bisimilar when every step of one, τ included, is matched by a
step with the same label of the other, into bisimilar states. The signature of a state
is the set of its ``(label, block of target)`` pairs (Blom–Orzan signature refinement,
see :mod:`dcaverify.bisim.refine`).
"""

from __future__ import annotations

from collections.abc import Sequence

from dcaverify.bisim.generic import GenericLts
from dcaverify.bisim.refine import Signature


class StrongRefiner:
    """Signatures for strong bisimulation; its states are the LTS's states."""

    def __init__(self, lts: GenericLts) -> None:
        self.lts = lts
        self.state_map: list[int] = list(range(lts.n_states))  # LTS state -> refiner state
        preds: list[list[int]] = [[] for _ in range(lts.n_states)]
        for s, _a, t in lts.transitions:
            preds[t].append(s)
        self.preds = preds
        self.silent_preds: list[list[int]] = [[] for _ in range(lts.n_states)]

    @property
    def n(self) -> int:
        return self.lts.n_states

    def signatures(self, block: Sequence[int]) -> list[Signature]:
        return [frozenset((a, block[t]) for a, t in row) for row in self.lts.out]

    def sig_of(self, s: int, block: Sequence[int], sigs: Sequence[Signature]) -> Signature:
        return frozenset((a, block[t]) for a, t in self.lts.out[s])

    def quotient_transitions(self, block: Sequence[int]) -> set[tuple[int, str, int]]:
        return {(block[s], a, block[t]) for s, a, t in self.lts.transitions}
