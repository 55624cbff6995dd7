"""Non-termination of a root ``P :; Q`` (docs/compositional.md, "Non-termination of a root
`:` and `:;`"): the fates of its two parts, and the one flat component that runs through
both.

§4.2 makes ``P :; Q`` into ``P : (Q ; (P :; Q))``: a ✗ end of P ends the root ✗, a ✓ end goes
on into Q, and any end of Q starts P again — fresh, in the same chain, into the very
configuration ``p0`` that the root's first chain reaches (the flat explorer stores it once).
Every flat state lies in P (reached from ``p0``) or in Q (reached from Q's start ``q0``), so:

* **which states can end the root.** Only a ✗ end of P ends it, and every round of P starts
  at ``p0``, so the root can end from ``p0`` iff P can end ✗ from its start (``E``). A state
  of P can end it iff it can reach a ✗ end of P, or a ✓ end while Q can end from ``q0`` and
  ``E``; a state of Q iff it can reach an end of Q and ``E`` (:func:`loop_fates`, read by the
  product as a :class:`~dcaverify.compose.nonterm.Fate`);
* **the component through both parts.** When P can end ✓ from ``p0`` and Q can end from
  ``q0``, the states of P that can reach a ✓ end, those of Q that can reach an end and the
  chains between them form one strongly connected component ``K`` through ``p0`` (each
  reaches ``p0``, ``p0`` reaches each); every other component lies in one part and is a
  product of that part's local components, as for a ``,`` (the product leaves out those in
  ``K``: ``Fate.ok_loops``/``fail_loops``). ``K`` holds no controller throughout (P's and Q's
  never run together) and only the groups above the term, so it is explained iff one of
  those is declared ``runs forever``; it is doomed iff ``E`` fails — a cycle that never
  ends (form a) — and otherwise a weakly fair cycle (form b): a fair ``done`` enabled in
  all of ``K``'s stable states would be enabled in ``p0`` and in ``q0``, which run no
  instance in common. Its entry is ``p0`` (the first chain's states are not on it: the
  restart has chain states of its own), as near as any finding can be.

:func:`through_both` gives ``K``'s finding: the head to ``p0``, then the cycle P's nearest ✓
end, Q's first chain, Q's nearest end and P's first chain again (each part's shortest run),
or one operand of P's shortest local cycle through its start where that is shorter: the
shortest cycle through ``p0`` (a cycle that stays in P moves at least one operand round)
where the ends' chains have one length.
"""

from __future__ import annotations

from dcaverify.checks.nontermination import _declaration_spans, recurrence_note
from dcaverify.graph.search import bfs_path
from dcaverify.verdict import CheckName, CheckResult, Status
from semantics.span import Span

from .context import Ctx
from .fate import Fate
from .seq import end_run, ends

__all__ = ["loop_fates", "through_both"]


def _anywhere(_ti: int) -> bool:
    return True


def loop_fates(ctxs: list[Ctx]) -> list[Fate]:
    """The fates of the reached parts of ``P :; Q`` (``ctxs``: P, and Q when P can end ✓)."""
    p_fail = ends(ctxs[0])[1]
    q_ends = len(ctxs) == 2 and any(ends(ctxs[1]))
    fates = [Fate(ok_ends=q_ends and p_fail, fail_ends=True, ok_loops=q_ends)]
    if len(ctxs) == 2:
        fates.append(Fate(ok_ends=p_fail, fail_ends=p_fail, ok_loops=True, fail_loops=True))
    return fates


def through_both(ctxs: list[Ctx]) -> list[CheckResult]:
    """The finding of the component through both parts of ``P :; Q``, if there is one (see
    the module docstring)."""
    if len(ctxs) < 2:
        return []  # P never ends ✓: Q never starts, and every component lies in P
    p, q = ctxs
    back = end_run(q)
    if back is None:
        return []  # Q never ends: nothing goes back into P
    root, model, chain = p.root, p.model, p.dec.chain
    steps = list(p.head)
    cycle = [*q.head[len(p.head) :], *back[len(q.head) :], *q.then]
    # a cycle of one operand of P alone through its start is a cycle of `K` through `p0`
    # too (its states can still end P ✓, so they reach `p0`): the shorter one is shown
    seen: set[int] = set()
    for c in p.comps:
        if id(c.local) in seen:
            continue
        seen.add(id(c.local))
        lts, s0 = c.local.lts, c.first_stable
        alone = bfs_path(lts, s0, s0.__eq__, _anywhere, nonempty=True)
        if alone and len(alone) < len(cycle):
            cycle = c.steps(alone)
    note, spans = recurrence_note(model, chain)  # only the groups above the term run throughout
    note = f" ({note})" if note else ""
    if not ends(p)[1]:
        msg = f"`{root}` can never end on any run: the run cycles for ever{note}"
    else:
        msg = (
            f"`{root}` may never end: a weakly fair run repeats the cycle of this witness for ever{note}, "
            f"although `{root}` could still end from there"
        )
    declared = sorted((g for g in chain if g in model.runs_forever), key=lambda g: (g.count("."), g))
    if declared:
        msg += f"; declared intended: {', '.join(f'`{g}`' for g in declared)} `runs forever`"
        spans.extend(_declaration_spans(model, declared))
    full = [*steps, *cycle]
    return [
        CheckResult(
            CheckName.NON_TERMINATION,
            Status.WARN if declared else Status.FAIL,
            root,
            msg,
            tuple(s.label for s in full),
            tuple(full),
            tuple(dict.fromkeys(s for s in spans if s is not None and s != Span.unknown())),
            intended=bool(declared),
            cycle_start=len(steps),
        )
    ]
