"""The root's own ``#`` when the root's term is ``L # R`` with ``L`` and ``R`` ``,`` chains of
independent operands (``docs/compositional.md``, "A `#` at the root").

Before either side ends, the flat runs are the interleavings of the operands' local runs
(the operands of both sides are independent, and ``#`` reacts its left side, then its
right). So the left side wins on some run iff every operand of it can end (drive each to
its end while the right side stays where its first chain left it: it never ends by
itself), and likewise the right side. The decision's chain is the last winning operand's
local chain (without its root end), then ``stop`` of every running instance of the losing
side — post-order, left to right over its terms, as the abort rule says — then the root's
``done``/``fail`` with the winner's result (``✓`` iff every operand of the winning side
ended ``✓``). The verdicts and their wording follow :mod:`dcaverify.checks.preemption`;
the winner/loser rule holds by construction of the semantics on every decision.

The same holds for a ``#`` that is a part of a root ``;`` or ``:`` (a watchdog around a
phase, ``init ; (timeout # (b1 , … , bN)) ; cleanup``): its sides' operands start in the
chain that ends the part before, and the decision's chain goes on, after the ``stop`` s,
with the next part's first chain (:meth:`~dcaverify.compose.context.Ctx.decision`); when
neither side wins, the parts after it never start, a ``fail`` as in the flat check.
"""

from __future__ import annotations

from dcaverify.checks.preemption import can_end, sequenced_after
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from dcaverify.witness import pos_span
from semantics.lts import RootStatus
from semantics.model import Bin
from semantics.printer import show_term
from semantics.span import Span

from .context import Ctx, make_result
from .ending import all_end, enter_targets, unstarted
from .tree import Unit, ends

__all__ = ["nested_preemption", "root_preemption"]


def _ended(ctx: Ctx, targets: dict[int, int]) -> dict[Unit, bool]:
    """What has ended, and how, once the operands of ``targets`` reached their end states
    in operand order (:func:`dcaverify.compose.tree.ends`)."""
    ended: dict[Unit, bool] = {}
    for k in sorted(targets):
        lts = ctx.comps[k].local.lts
        ends(ctx.tree, ended, k, lts.states[targets[k]].root is RootStatus.DONE)
    return ended


def _win(ctx: Ctx, side: int) -> list[WitnessStep] | None:
    """The shortest flat run on which ``side`` of the root's ``#`` wins (``None``: it never
    does)."""
    units = [u for u in ctx.tree.top if ctx.tree.side[u] == side]
    best: list[WitnessStep] | None = None
    # what the decision leads to depends on the winner's result (the root's end, or the next
    # part of a root `;`/`:`): the nearest ✓ win and the nearest ✗ win, the shorter run
    for ok in (True, False):
        got = all_end(ctx, units, ok_only=ok, fail_only=not ok)
        if got is None:
            continue
        targets = got[0]
        steps = ctx.witness([ctx.comps[k].to_state(s) for k, s in sorted(targets.items())])
        ended = _ended(ctx, targets)
        steps.extend(ctx.decision(side, all(ended[u] for u in units)))
        if best is None or len(steps) < len(best):
            best = steps
    return best


def _win_nested(ctx: Ctx, group: str, side: int) -> list[WitnessStep] | None:
    """The shortest flat run on which ``side`` of nest group ``group``'s ``#`` wins; the
    decision's chain as :meth:`~dcaverify.compose.context.Ctx.arrange` gives it, and the
    root's ``#`` decided too where the group's end ends its root side."""
    tree = ctx.tree
    best: list[WitnessStep] | None = None
    for ok in (True, False):  # as for the root's `#`: the winner's result may lead on
        got = all_end(ctx, tree.side_units(group, side), ok_only=ok, fail_only=not ok)
        if got is None:
            continue
        targets = got[0]
        steps = ctx.drive(sorted(targets.items()))
        if steps is None:
            return None
        ended = _ended(ctx, {**(enter_targets(ctx, min(targets)) or ({}, 0))[0], **targets})
        top = [u for u in tree.top if u in ended]
        if ctx.dec.dis is not None and top:
            mine = [u for u in tree.top if tree.side[u] == tree.side[top[0]]]
            if mine == top:
                steps.extend(ctx.decision(tree.side[top[0]], all(ended[u] for u in mine)))
        if best is None or len(steps) < len(best):
            best = steps
    return best


def root_preemption(ctx: Ctx) -> list[CheckResult]:
    """The verdicts of the root's ``#`` (see the module docstring)."""
    node = ctx.dec.dis
    assert node is not None, "only for a term that is a `#` (the root's, or a part of its `;`/`:`)"
    wins = {name: _win(ctx, k) for k, name in enumerate(("left", "right"))}
    return _verdicts(ctx, ctx.group, node, wins)


def nested_preemption(ctx: Ctx) -> list[CheckResult]:
    """The verdicts of each nest group's own ``#`` (docs/compositional.md, "A `#` inside a
    nest group"), in the flat check's words."""
    out: list[CheckResult] = []
    idle = unstarted(ctx)
    for g, node in ctx.tree.dis.items():
        if all(k in idle for k in ctx.tree.leaves(g)):
            continue  # its phase never starts: the flat check's words for a composite no run reaches
        wins = {name: _win_nested(ctx, g, k) for k, name in enumerate(("left", "right"))}
        out.extend(_verdicts(ctx, g, node, wins))
    return out


def _verdicts(ctx: Ctx, g: str, node: Bin, wins: dict[str, list[WitnessStep] | None]) -> list[CheckResult]:
    """The verdicts of ``g``'s ``#`` ``node`` from its sides' shortest winning runs."""
    model = ctx.model
    subject = f"{g}: {show_term(node)}"
    spans: tuple[Span, ...] = tuple(s for s in (pos_span(model, node.pos),) if s is not None)
    sides = {"left": node.left, "right": node.right}
    if all(w is not None for w in wins.values()):
        msg = (
            f"either side can win (left `{show_term(node.left)}`, right `{show_term(node.right)}`); "
            "the loser is stopped at once on every decision"
        )
        return [make_result(CheckName.PREEMPTION, Status.PASS, subject, msg, spans=spans)]
    if all(w is None for w in wins.values()):
        parts = []
        for name, n in sides.items():
            how = "can end by itself" if any(can_end(model, g, n)) else "cannot end by itself"
            parts.append(f"the {name} side `{show_term(n)}` {how}")
        msg = f"neither side ever wins, so `{show_term(node)}` never ends ({'; '.join(parts)})"
        # a part of a root `;`/`:`: the parts after it never start (no `#` encloses the split
        # group's term: the groups above it run it alone)
        later = sequenced_after(model.term_of(g), node)
        status = Status.WARN
        if later:
            status = Status.FAIL
            msg += f"; what follows it never starts: {', '.join(f'`{show_term(n)}`' for n in later)}"
        return [make_result(CheckName.PREEMPTION, status, subject, msg, list(ctx.head), spans=spans)]
    out: list[CheckResult] = []
    for name, n in sides.items():
        if wins[name] is not None:
            continue
        other = "right" if name == "left" else "left"
        text, other_text = show_term(n), show_term(sides[other])
        if not any(can_end(model, g, n)):
            status = Status.WARN
            msg = (
                f"the {name} side `{text}` never wins: it cannot end by itself, so it only ever ends "
                f"when `{other_text}` preempts it"
            )
        else:
            status = Status.FAIL
            msg = (
                f"the {name} side `{text}` never wins, although it can end by itself: "
                f"on every run `{other_text}` ends first or it never can"
            )
        side_span = pos_span(model, n.pos)
        sp = tuple(dict.fromkeys(s for s in (side_span, *spans) if s is not None and s != Span.unknown()))
        out.append(make_result(CheckName.PREEMPTION, status, subject, msg, wins[other], spans=sp))
    return out
