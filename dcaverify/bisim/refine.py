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


class IncrementalRefiner(Refiner, Protocol):
    """What :func:`refine_incremental` needs besides :class:`Refiner`."""

    @property
    def preds(self) -> Sequence[Sequence[int]]:
        """``preds[t]``: the states with a step into ``t`` (any label)."""
        ...

    @property
    def silent_preds(self) -> Sequence[Sequence[int]]:
        """``silent_preds[t]``: the states whose signature includes ``t``'s when the step is
        inert (branching: τ-predecessors; strong: none)."""
        ...

    def sig_of(self, s: int, block: Sequence[int], sigs: Sequence[Signature]) -> Signature:
        """The signature of ``s`` w.r.t. ``block``, given current ``sigs`` of the states it
        may depend on (they come first in increasing state order)."""
        ...


def refine_incremental(refiner: IncrementalRefiner) -> list[int]:
    """The coarsest stable partition, as :func:`refine` computes it, but recomputing in
    each round only the signatures that can have changed.

    Block ids are kept stable across rounds (a block that splits keeps its id for the
    part whose signature is unchanged), so a state's signature can change only when one
    of its successors moved to another block, or — for branching — when a state it
    reaches by an inert step did. Plain signature refinement needs one round per level of
    a long chain and recomputes every signature in each: O(n²) on the chain-shaped LTSs
    of DCA reactions; this needs O(changed states) per round.
    """
    n = refiner.n
    block = [0] * n
    sigs: list[Signature] = [frozenset()] * n
    size = [n]  # block id -> number of states
    block_sig: list[Signature | None] = [None]  # the common signature of a block's unchanged states
    dirty = set(range(n))
    preds, silent = refiner.preds, refiner.silent_preds
    while dirty:
        # A state whose inert successor may change signature may change too.
        stack = list(dirty)
        while stack:
            t = stack.pop()
            for p in silent[t]:
                if p not in dirty and block[p] == block[t]:
                    dirty.add(p)
                    stack.append(p)
        order = sorted(dirty)
        for s in order:
            sigs[s] = refiner.sig_of(s, block, sigs)
        groups: dict[int, dict[Signature, list[int]]] = {}
        for s in order:
            groups.setdefault(block[s], {}).setdefault(sigs[s], []).append(s)
        moved: list[int] = []
        for b, by_sig in groups.items():
            n_dirty = sum(len(g) for g in by_sig.values())
            if n_dirty < size[b]:
                keep = block_sig[b]  # the unchanged states keep the block and its id
            else:
                keep = max(by_sig, key=lambda k: (len(by_sig[k]), -min(by_sig[k])))
                block_sig[b] = keep
            for sig, members in by_sig.items():
                if sig == keep:
                    continue
                new = len(size)
                size.append(len(members))
                block_sig.append(sig)
                size[b] -= len(members)
                for s in members:
                    block[s] = new
                moved.extend(members)
        dirty = set(moved)
        for t in moved:
            dirty.update(preds[t])
    # Renumber in order of first appearance, as `refine` does.
    ids: dict[int, int] = {}
    return [ids.setdefault(b, len(ids)) for b in block]
