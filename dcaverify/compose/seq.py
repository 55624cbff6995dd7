"""A root (or split group) whose term is ``P1 ; P2 ; … ; Pm`` or ``P1 : P2 : … : Pm``, each
part a ``,`` chain of independent operands (or one operand), no instance in two parts
(docs/compositional.md, "`;` at the root", "`:` at the root").

The flat states of ``P ; Q`` are P's states (Q not started) and Q's states (P ended),
joined where P ends: §4.2 reacts ``P ; Q`` as P until P has ended, however it ended, and
then, in the same chain, as Q. The parts share no instance and never run together, so
every flat run is a run of P1 to its end, then of P2 to its end, …, then a run of the part
it stops in; and the checks are checks of one part reached by a run that ends the parts
before it. :func:`end_run` is the shortest such run through one part (each of its
operands driven to its nearest end, any result): part ``i``'s witnesses begin with the
end runs of parts ``1 … i-1`` (the :class:`~dcaverify.compose.context.Ctx` prefix), so
they are flat runs, and the shortest where the part's own witness is. A part whose
operands cannot all end makes the later parts unreachable (never started), and dooms
every state before it (nothing there can end the root).

``P : Q`` is the same with one difference (§4.2): only a ✓ end of P goes on into Q; a ✗
end of P ends the root ✗. So the prefix of part ``i``'s witnesses is the **✓-end run** of
the parts before it (each operand driven to its nearest ✓ end: a `,` chain is ✓ iff every
operand is), a part that cannot end ✓ leaves the later ones never started, and
:func:`ends` says which ends a part can reach from its start.

:func:`merge` puts the parts' verdicts together, per check.
"""

from __future__ import annotations

from dcaverify.checks.deadlock import MAX_FINDINGS
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from semantics.lts import RootStatus

from .context import Ctx, make_result

__all__ = ["end_run", "ends", "merge"]


def end_run(ctx: Ctx, ok_only: bool = False) -> list[WitnessStep] | None:
    """The shortest flat run that ends ``ctx``'s part (``ok_only``: ends it ✓; ``None``: some
    operand never ends so)."""
    segments = []
    for c in ctx.comps:
        lts = c.local.lts
        finals = [
            s
            for s in c.local.an.final
            if c.local.dist(s) >= 0 and (not ok_only or lts.states[s].root is RootStatus.DONE)
        ]
        if not finals:
            return None
        segments.append(c.to_state(min(finals, key=lambda s: (c.local.dist(s), s))))
    return ctx.witness(segments)


def ends(ctx: Ctx) -> tuple[bool, bool]:
    """Whether ``ctx``'s part can end ✓, and whether it can end ✗, from its start: every
    operand ends ✓; every operand ends and one of them ✗ (``P , Q`` is ✓ iff both are)."""
    kinds = []
    for c in ctx.comps:
        lts = c.local.lts
        kinds.append({lts.states[s].root for s in c.local.an.final if c.local.dist(s) >= 0})
    ok = all(RootStatus.DONE in k for k in kinds)
    fail = all(k for k in kinds) and any(RootStatus.FAILED in k for k in kinds)
    return ok, fail


def _stem(r: CheckResult) -> int:
    return r.cycle_start if r.cycle_start is not None else len(r.trace)


def merge(check: CheckName, root: str, parts: list[list[CheckResult]]) -> list[CheckResult]:
    """The verdicts of ``check`` for the whole ``;`` from each reachable part's verdicts."""
    # a part's "nothing found here" is a pass about the root itself, without a witness
    found = [
        r for rs in parts for r in rs if not (r.status is Status.PASS and r.subject == root and not r.steps)
    ]
    if check is CheckName.DEADLOCK:
        # the nearest deadlocks of all parts (their blocked sets are disjoint)
        found.sort(key=lambda r: (len(r.trace), r.subject))
        found = found[:MAX_FINDINGS]
    elif check is CheckName.NON_TERMINATION:
        # per form and explained-ness, the nearest finding of any part (as the flat check)
        best: dict[tuple[bool, bool], CheckResult] = {}
        for r in found:
            key = ("can never end" in r.message, r.intended)
            if key not in best or _stem(r) < _stem(best[key]):
                best[key] = r
        found = [best[k] for k in sorted(best, key=lambda k: (not k[0], k[1]))]
    if found:
        return found
    first = next((r for rs in parts for r in rs), None)
    if first is not None:
        return [first]  # every part passes: the first part's words (they are the root's)
    return [make_result(check, Status.PASS, root, "nothing to check")]
