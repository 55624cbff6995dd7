"""Weak fairness on an LTS: which runs count, which components hold a fair cycle, and one.

An infinite run is *fair* when every controller whose type ``terminates`` and that stays
able to do ``done`` eventually does (the language reference, §4.6). Enabledness is
judged in stable configurations only (inside a reaction chain no controller event can
happen, and a chain takes no time), so a run is fair iff, for every such ``done(x)``, the
run takes ``done(x)`` infinitely often or visits infinitely often a stable state where
``done(x)`` is not enabled.

A strongly connected set ``C`` of states contains a fair cycle iff every such ``done(x)``
enabled in *all* stable states of ``C`` labels some transition inside ``C`` (the run that
tours ``C`` is then fair, and no run inside ``C`` is fair otherwise). This is the
generalised Büchi condition of weak fairness, one acceptance set per fair event; see
E. A. Emerson and C.-L. Lei, *Modalities for model checking: branching time logic
strikes back*, Sci. Comput. Program. 8(3), 1987, for the SCC-based algorithm.
"""

from __future__ import annotations

from collections.abc import Sequence

from dcaverify.graph.analysis import analysis
from dcaverify.graph.search import TransitionFilter, bfs_path
from semantics.lts import Label, LabelKind, Lts
from semantics.model import Kind, Model
from semantics.syntax import Termination

__all__ = ["fair_cycle", "fair_events", "unfair_obligations"]


def fair_events(model: Model, root: str) -> frozenset[Label]:
    """``done(x)`` for every controller below ``root`` whose type ``terminates`` (weak fairness)."""
    out: set[Label] = set()
    for path in model.descendants(root):
        inst = model.instances[path]
        if (
            inst.kind is Kind.CONTROLLER
            and model.controller_type_of(path).termination is Termination.TERMINATES
        ):
            out.add(Label(LabelKind.DONE, path))
    return frozenset(out)


def _internal_labels(lts: Lts, comp: frozenset[int], allowed: TransitionFilter) -> set[Label]:
    tt = lts.table
    dsts, labels, lids = tt.dst, tt.labels, tt.label
    return {labels[lids[ti]] for s in comp for ti in lts.out[s] if allowed(ti) and dsts[ti] in comp}


def unfair_obligations(
    lts: Lts, comp: frozenset[int], allowed: TransitionFilter, fair: frozenset[Label]
) -> frozenset[Label]:
    """The fair events enabled in every stable state of ``comp`` that no ``allowed`` transition
    inside ``comp`` takes: empty iff ``comp`` holds a weakly fair cycle (a component without
    stable states, a divergent reaction, has no obligation)."""
    an = analysis(lts)
    stable = [s for s in comp if lts.states[s].stable]
    if not stable:
        return frozenset()
    always = set(fair)
    for s in stable:
        always &= an.enabled_done[s]
        if not always:
            return frozenset()
    return frozenset(always - _internal_labels(lts, comp, allowed))


def fair_cycle(
    lts: Lts, comp: frozenset[int], entry: int, allowed: TransitionFilter, fair: frozenset[Label]
) -> list[int]:
    """A weakly fair cycle through ``entry`` inside the fair component ``comp``: it takes every
    fair event enabled in all the stable states it visits. Built greedily: walk to the nearest
    place that discharges a pending obligation (a transition with that label, or a stable state
    where it is not enabled), then back to ``entry``."""
    an = analysis(lts)
    tt = lts.table
    dsts, labels, lids = tt.dst, tt.labels, tt.label
    enabled_somewhere: set[Label] = set()
    for s in comp:
        if lts.states[s].stable:
            enabled_somewhere |= an.enabled_done[s] & fair
    inside: TransitionFilter = lambda ti: allowed(ti) and dsts[ti] in comp  # noqa: E731
    pending = set(enabled_somewhere)
    cycle: list[int] = []
    cur = entry

    def discharge(states: Sequence[int], taken: Sequence[int]) -> None:
        for s in states:
            if lts.states[s].stable:
                pending.difference_update(pending - an.enabled_done[s])
        for ti in taken:
            pending.discard(labels[lids[ti]])

    discharge([entry], [])
    while pending:
        # Nearest transition whose label is pending, or a stable state where a pending event is off.
        def good_state(s: int) -> bool:
            return lts.states[s].stable and bool(pending - an.enabled_done[s])

        srcs: dict[int, int] = {}
        for s in sorted(comp):
            for ti in lts.out[s]:
                if inside(ti) and labels[lids[ti]] in pending:
                    srcs.setdefault(s, ti)
        best: list[int] | None = None
        p = bfs_path(lts, cur, srcs.__contains__, inside, within=comp)
        if p is not None:
            end = dsts[p[-1]] if p else cur
            best = [*p, srcs[end]]
        p2 = bfs_path(lts, cur, good_state, inside, within=comp, nonempty=True)
        if p2 is not None and (best is None or len(p2) < len(best)):
            best = p2
        if best is None:  # cannot happen in a fair component; stop rather than loop
            break
        cycle.extend(best)
        discharge([dsts[ti] for ti in best], best)
        cur = dsts[best[-1]] if best else cur
    back = bfs_path(lts, cur, lambda s: s == entry, inside, within=comp, nonempty=not cycle)
    if back is not None:
        cycle.extend(back)
    return cycle
