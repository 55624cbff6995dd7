"""An operand's behaviour at its interface, minimised modulo divergence-preserving
branching bisimulation (Graf & Steffen's compositional minimisation; Krimm & Mounier).

:func:`interface` takes an operand's local LTS, keeps only the labels its context can see
— ``start``/``done``/``fail``/``stop`` of the instances the operand's term names (its top
instances, and the nest groups above it) and the end of the local root (``done``/``fail``
of the chain: the operand ended ✓/✗) — hides every other label as ``tau`` and minimises
the result modulo divergence-preserving branching bisimulation
(:mod:`dcaverify.minimise`, van Glabbeek, Luttik & Trčka 2009). That equivalence is a
congruence for the operators that put operands together (parallel composition with
hiding), and it keeps what the checks above an operand ask of it
(:class:`Interface`): whether it can end ✓, end ✗, get stuck before ending (a state with
no way on, modulo inert ``tau``), or run for ever without a visible step (a ``tau``
cycle: divergence). So the interface is what a product of interacting operands (the
``por*`` modules' clusters) should be built from, and what :class:`Interface` reads
off; the engine itself never builds a product of independent operands, so it decides
its checks on the local LTSs directly (their witnesses are flat runs).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from dcaverify.bisim.generic import TAU, GenericLts, from_lts
from dcaverify.minimise import Equivalence, minimise

from .local import Local

__all__ = ["ENDED", "Interface", "interface"]

#: The self-loop that marks an ended state (both an ended and a stuck state have no way
#: on; the mark keeps them apart under bisimulation).
ENDED = "ended"


@dataclass(frozen=True)
class Interface:
    """An operand's minimised interface LTS (labels: the kept ones and ``tau``)."""

    lts: GenericLts
    hidden_states: int  # the local LTS's size before minimisation
    ok: str  # the label of the operand's ✓ end
    ko: str  # the label of its ✗ end

    @cached_property
    def _reach(self) -> set[int]:
        seen, todo = {self.lts.initial}, [self.lts.initial]
        while todo:
            s = todo.pop()
            for _a, t in self.lts.out[s]:
                if t not in seen:
                    seen.add(t)
                    todo.append(t)
        return seen

    def can_end(self, ok: bool) -> bool:
        """Some run ends the operand ✓ (``ok``) or ✗."""
        want = self.ok if ok else self.ko
        return any(a == want for s in self._reach for a, _t in self.lts.out[s])

    @cached_property
    def stuck(self) -> bool:
        """Some reachable state has no way on and the operand has not ended there (an ended
        state carries an :data:`ENDED` self-loop, so it is never merged with a stuck one)."""
        return any(not self.lts.out[s] for s in self._reach)

    @cached_property
    def diverges(self) -> bool:
        """Some reachable state has a ``tau`` self-loop: the quotient of a ``tau`` cycle."""
        return any(a == TAU and t == s for s in self._reach for a, t in self.lts.out[s])


def interface(local: Local, top: frozenset[str]) -> Interface:
    """``local``'s LTS with everything but ``top``'s events and the root's end hidden,
    minimised modulo divergence-preserving branching bisimulation."""
    root = local.chain[0]
    ok, ko = f"done({root})", f"fail({root})"
    keep = {ok, ko}
    for x in top:
        keep.update(f"{k}({x})" for k in ("start", "done", "fail", "stop"))
    generic = from_lts(local.lts).relabel(lambda a: a if a in keep else TAU)
    ended = tuple((s, ENDED, s) for s in range(local.lts.n_states) if local.lts.states[s].root.ended)
    generic = GenericLts(generic.initial, generic.n_states, generic.transitions + ended)
    return Interface(minimise(generic, Equivalence.DIVBRANCHING), local.lts.n_states, ok, ko)
