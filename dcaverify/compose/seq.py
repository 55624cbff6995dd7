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

:func:`merge` puts the parts' verdicts together, per check; :func:`follow_up` rewords a
``#`` that neither side wins by what follows it in the whole term (later parts included).

A part may be a ``#`` of ``,`` chains (``init ; (timeout # (b1 , … , bN)) ; cleanup``): it
ends at its nearest *decision* (:func:`end_run`), and it can end ✓ / ✗ as its winner can
(:func:`ends`). ``P :; Q`` is ``P : Q`` whose Q ends into P's first chain again: round one
holds every shortest witness (docs/compositional.md, "`:;` at the root").
"""

from __future__ import annotations

from dataclasses import replace

from dcaverify.checks.deadlock import MAX_FINDINGS
from dcaverify.checks.preemption import sequenced_after
from dcaverify.checks.term_walk import leaves, nodes
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from semantics.lts import LabelKind
from semantics.model import Bin, Model
from semantics.operators import Op
from semantics.printer import show_term

from .context import Ctx, make_result
from .ending import all_end, end_kinds

__all__ = ["end_run", "end_targets", "ends", "follow_up", "merge", "started_leaves"]


def end_run(ctx: Ctx, ok_only: bool = False) -> list[WitnessStep] | None:
    """The shortest flat run that ends ``ctx``'s part (``ok_only``: ends it ✓; ``None``: it
    never ends so). A ``,`` part: each operand driven to its nearest end (each nest group
    ended as it ends: :mod:`dcaverify.compose.ending`). A ``#`` part: its nearest *decision*
    — per side, each of its units driven to its nearest end (its ✓ end for ``ok_only``:
    the ``#`` is ✓ iff its winner is), then the abort of the other side
    (:meth:`Ctx.stops`); the shorter of the two sides' runs."""
    got = _nearest_end(ctx, ok_only)
    return None if got is None else got[1]


def end_targets(ctx: Ctx, ok_only: bool = False) -> list[tuple[int, int]] | None:
    """The operands that :func:`end_run`'s run moves, each with its local end state on it,
    in the order their segments come (``None``: the part never ends so)."""
    got = _nearest_end(ctx, ok_only)
    return None if got is None else got[0]


def _nearest_end(ctx: Ctx, ok_only: bool) -> tuple[list[tuple[int, int]], list[WitnessStep]] | None:
    sides = (0,) if ctx.dec.dis is None else (0, 1)
    best: tuple[list[tuple[int, int]], list[WitnessStep]] | None = None
    for side in sides:
        got = all_end(ctx, [u for u in ctx.tree.top if ctx.tree.side[u] == side], ok_only)
        if got is None:
            continue
        targets = sorted(got[0].items())
        run = ctx.witness([ctx.comps[k].to_state(s) for k, s in targets])
        if ctx.dec.dis is not None:
            run.extend(ctx.stops(side))
        if best is None or len(run) < len(best[1]):
            best = (targets, run)
    return best


def ends(ctx: Ctx) -> tuple[bool, bool]:
    """Whether ``ctx``'s part can end ✓, and whether it can end ✗, from its start. A ``,``
    chain: every unit ends ✓; every unit ends and one of them ✗ (``P , Q`` is ✓ iff both
    are). A ``#``: either side so (the winner's result is the ``#``'s, and each side can win
    while the other stays where its first chain left it)."""
    ok = fail = False
    for side in (0,) if ctx.dec.dis is None else (0, 1):
        s_ok, s_fail = end_kinds(ctx, [u for u in ctx.tree.top if ctx.tree.side[u] == side])
        ok, fail = ok or s_ok, fail or s_fail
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


def started_leaves(ctxs: list[Ctx]) -> frozenset[int]:
    """The term positions of the leaves that some run of the reached parts starts."""
    return frozenset(
        p
        for x in ctxs
        for c in x.comps
        for t in c.local.lts.transitions
        if t.label.kind is LabelKind.START and (p := c.ren.pos(t.pos)) is not None
    )


_UNDECIDED = "neither side ever wins, so "
_FOLLOWS = "; what follows it "
_LIVELOCK = "; once it starts, the supervisors livelock"


def follow_up(model: Model, group: str, r: CheckResult, started: frozenset[int]) -> CheckResult:
    """A `#` of the split group's term that neither side wins, judged by a part's own LTS:
    what follows it there is only its operand's rest, while in the flat term it is also
    every later part of the root `;`/`:`. Its status and its "what follows" clause
    recomputed over the whole term, as the flat check words them (``fail`` when something
    after it never starts on any run: none of its leaves' starts is in ``started``)."""
    prefix = f"{group}: "
    term = model.term_of(group)
    if not (r.subject.startswith(prefix) and r.message.startswith(_UNDECIDED)) or term is None:
        return r
    text = r.subject[len(prefix) :]
    node = next(
        (n for n in nodes(term) if isinstance(n, Bin) and n.op is Op.DIS and show_term(n) == text), None
    )
    if node is None:
        return r
    later = sequenced_after(term, node)
    never = [n for n in later if not any(lf.pos in started for lf in leaves(n))]
    msg, livelock = r.message, ""
    if _LIVELOCK in msg:
        msg, livelock = msg[: msg.index(_LIVELOCK)], msg[msg.index(_LIVELOCK) :]
    msg = msg.partition(_FOLLOWS)[0]
    status = Status.WARN
    if never:
        status = Status.FAIL
        msg += f"{_FOLLOWS}never starts: {', '.join(f'`{show_term(n)}`' for n in never)}"
    elif later:
        msg += (
            f"{_FOLLOWS}still starts, on runs where an enclosing `#` cuts it short or it is "
            f"not reached: {', '.join(f'`{show_term(n)}`' for n in later)}"
        )
    return replace(r, status=status, message=msg + livelock)
