"""Signature-based partition refinement, the engine shared by every bisimulation here.

The algorithm is the signature refinement of Blom and Orzan ("A distributed algorithm
for strong bisimulation reduction of state spaces", STTT 7(1), 2005; and, for branching
bisimulation, Blom and Orzan, "Distributed branching bisimulation reduction of state
spaces", ENTCS 89(1), 2003): start from one block; repeatedly give every state the
signature of its behaviour with respect to the current partition and split each block by
signature; stop when no block splits. Each round costs O(m) set operations (O(m·n) in
all), which is plenty for the LTSs of DCA specs; Groote–Vaandrager ("An efficient
algorithm for branching bisimulation and stuttering equivalence", ICALP 1990) would be
the next step if it ever is not.

A *refiner* says what a signature is (strong: outgoing ``(label, block)`` pairs;
branching: the same after inert τ-steps). :func:`refine` keeps the partition of every
round when asked, so that :mod:`dcaverify.bisim.formula` can explain why two states were
split (the "splitter history").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

#: A signature entry: ``(label, block)``; label ``None`` marks divergence (an infinite
#: inert τ-path) for the divergence-preserving variant.
SigEntry = tuple[str | None, int]
Signature = frozenset[SigEntry]


class Refiner(Protocol):
    """What :func:`refine` needs: a number of states and signatures for a partition."""

    @property
    def n(self) -> int: ...

    def signatures(self, block: Sequence[int]) -> list[Signature]:
        """The signature of every state with respect to the partition ``block`` (state -> block id)."""
        ...


def refine(refiner: Refiner, keep_history: bool = False) -> list[list[int]]:
    """Partitions ``P_0 ⊒ P_1 ⊒ … ⊒ P_k`` (block id per state), ``P_0`` one block and ``P_k``
    the coarsest stable partition; only ``[P_k]`` unless ``keep_history``.

    ``P_{i+1}`` splits the blocks of ``P_i`` by the signatures computed w.r.t. ``P_i``;
    block ids are numbered in order of first appearance, so results are deterministic.
    """
    n = refiner.n
    block = [0] * n
    count = 1 if n else 0
    history = [block]
    while True:
        sigs = refiner.signatures(block)
        ids: dict[tuple[int, Signature], int] = {}
        new = [ids.setdefault((block[s], sigs[s]), len(ids)) for s in range(n)]
        if len(ids) == count:
            break
        count = len(ids)
        block = new
        if keep_history:
            history.append(block)
        else:
            history = [block]
    return history
