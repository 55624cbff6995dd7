"""Preemption (``docs/language.md`` §4.6): for each ``P # Q``, which side can win.

One result per ``#`` composite of every group instance below the root (the term of a
group *type* is shared by its instances, so the subject is ``instance: text``):

* ``pass`` — both sides win on some run (a race, as ``hit # motion`` with a motion that
  can also finish);
* ``warn`` — a side never wins because it **cannot end by itself**: every way it could
  end is ruled out by the declarations (it ``runs forever``, or is built of such parts,
  or repeats with ``:;`` and cannot fail). This is the paper's idiom — an activity that
  runs until a detector preempts it — and is reported so that the author sees it, not
  as a defect. Also ``warn``: a composite that is never reached, or a side that never
  even starts (the other ends at once); those are dead code;
* ``fail`` — a side never wins although its declarations let it end: on every run the
  other side ends first, or it is blocked (an unfed input it ``needs``). That is usually
  a bug. The witness is the shortest run on which the other side wins;
* when **neither** side ever wins the composite never ends: one result, ``fail`` when
  something sequenced after it in the group's term (``;``, ``:``, ``:;``) never starts
  on any run — judged on the LTS, not on the term: what follows may still start when an
  enclosing ``#`` cuts the composite short (``(a # b) # c ; d``: ``d`` starts once ``c``
  wins) — and ``warn`` otherwise (two activities that run for ever). The witness is the
  shortest run that starts the composite, followed to the end of its reaction; when that
  reaction never ends (a divergence: the supervisors livelock, no controller event takes
  part), the witness is a lasso ending at the cycle, and the message says so.

*Can end by itself* is decided on the term, from the declarations alone: a controller
can end ✓ if its type can terminate and ✗ if it ``may fail``; ``P , Q`` ends when both
do, ``P ; Q`` when P ends and then Q does, ``P : Q`` when P fails or P succeeds and Q
ends, ``P # Q`` when either side ends, ``P :; Q`` only when P fails.

**The winner/loser rule**, checked on every decision (:attr:`semantics.lts.Lts.preemptions`):
after the winner's last instance ends in the reaction chain, each instance of the losing
side that is running is stopped before the chain returns to a stable configuration and
before the group or one of its ancestors ends; between the decision and its ``stop``, the
loser does nothing else (no ``start``, ``done`` or ``fail``), and stops come in post-order
(a group after its running children). A violation is a ``fail`` with the shortest trace
through the offending chain. The explorer satisfies it by construction; the check is the
specification a distributed runtime is tested against.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import assert_never

from dcaverify.checks.outcome import PARTIAL, result
from dcaverify.checks.term_walk import leaves, nodes
from dcaverify.graph.analysis import Analysis, analysis
from dcaverify.graph.reaction import chain_from, settle
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness, pos_span
from semantics.lts import Label, LabelKind, Lts, Preemption, Side
from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.printer import show_term
from semantics.span import Span
from semantics.syntax import Op

__all__ = ["RuleMemo", "can_end", "check_preemption", "rule_violations", "sequenced_after"]


@dataclass(frozen=True)
class _Ends:
    ok: bool
    fail: bool

    @property
    def any(self) -> bool:
        return self.ok or self.fail


def can_end(model: Model, group: str, node: TermNode | None) -> tuple[bool, bool]:
    """``(can end ✓, can end ✗)`` of ``node`` in the term of group instance ``group``, by the
    declarations alone (see the module docstring)."""
    e = _can_end(model, group, node)
    return e.ok, e.fail


def _can_end(model: Model, group: str, node: TermNode | None) -> _Ends:
    if node is None:
        return _Ends(True, False)
    if isinstance(node, Leaf):
        path = f"{group}.{node.child}"
        inst = model.instances[path]
        if inst.kind is Kind.CONTROLLER:
            ct = model.controller_type_of(path)
            return _Ends(ct.can_terminate, ct.may_fail)
        return _can_end(model, path, model.term_of(path))
    p, q = _can_end(model, group, node.left), _can_end(model, group, node.right)
    op = node.op
    if op is Op.PAR:
        return _Ends(p.ok and q.ok, (p.fail and q.any) or (q.fail and p.any))
    if op is Op.SEQ:
        return _Ends(p.any and q.ok, p.any and q.fail)
    if op is Op.COND:
        return _Ends(p.ok and q.ok, p.fail or (p.ok and q.fail))
    if op is Op.DIS:
        return _Ends(p.ok or q.ok, p.fail or q.fail)
    if op is Op.REC:
        return _Ends(False, p.fail)  # never ends ✓; ends ✗ when P fails
    assert_never(op)


def _text(model: Model, node: TermNode) -> str:
    del model  # the text is rebuilt from the term (the short form check messages quote)
    return show_term(node)


def _side_instances(model: Model, group: str, node: TermNode) -> set[str]:
    out: set[str] = set()
    for leaf in leaves(node):
        out.update(model.descendants(f"{group}.{leaf.child}"))
    return out


@dataclass(frozen=True)
class _Sides:
    """What the winner/loser rule of one ``#`` needs to know when ``winner`` wins."""

    winners: frozenset[str]  # every instance below the winning side
    losers: frozenset[str]  # every instance below the losing side only
    win_children: frozenset[str]  # the winning side's leaves, as instance paths
    ancestors: frozenset[str]  # the composite's group and the groups above it


def _sides(model: Model, group: str, bin_node: Bin, winner: Side) -> _Sides:
    win_node = bin_node.left if winner is Side.LEFT else bin_node.right
    lose_node = bin_node.right if winner is Side.LEFT else bin_node.left
    winners = _side_instances(model, group, win_node)
    ancestors = set()
    g: str | None = group
    while g is not None:
        ancestors.add(g)
        g = model.instances[g].parent
    return _Sides(
        frozenset(winners),
        frozenset(_side_instances(model, group, lose_node) - winners),
        frozenset(f"{group}.{leaf.child}" for leaf in leaves(win_node)),
        frozenset(ancestors),
    )


class RuleMemo:
    """What :func:`rule_violations` keeps between the decisions of one ``#`` of one LTS: the
    sides per winner, and the verdict per chain (its labels) and running set at the decision,
    which is all the verdict depends on (thousands of decisions share a few of them)."""

    def __init__(self) -> None:
        self.sides: dict[Side, _Sides] = {}
        self.verdicts: dict[tuple[Side, tuple[int, ...], frozenset[str]], list[str]] = {}


def rule_violations(
    model: Model, lts: Lts, pre: Preemption, bin_node: Bin, memo: RuleMemo | None = None
) -> list[str]:
    """What breaks the winner/loser rule in the chain of decision ``pre`` (empty: it holds).
    ``memo``: share it between the decisions of one ``#`` of ``lts`` (a fresh one if none)."""
    memo = RuleMemo() if memo is None else memo
    sides = memo.sides.get(pre.winner)
    if sides is None:
        sides = memo.sides[pre.winner] = _sides(model, pre.group, bin_node, pre.winner)
    chain = chain_from(lts, pre.transition)
    tt = lts.table
    lids = tuple(tt.label[ti] for ti in chain)
    labels = [tt.labels[lid] for lid in lids]
    losers, win_children = sides.losers, sides.win_children
    first_stop = next(
        (k for k, lab in enumerate(labels) if lab.kind is LabelKind.STOP and lab.instance in losers),
        len(labels),
    )
    decision = 0
    for k in range(first_stop):
        lab = labels[k]
        if lab.kind in (LabelKind.DONE, LabelKind.FAIL) and lab.instance in win_children:
            decision = k
    at = lts.states[tt.src[chain[decision]]].running
    key = (pre.winner, lids, at)
    found = memo.verdicts.get(key)
    if found is None:
        found = memo.verdicts[key] = _violations(model, sides, labels, decision, at)
    return list(found)


def _violations(
    model: Model, sides: _Sides, labels: list[Label], decision: int, at: frozenset[str]
) -> list[str]:
    """The broken rules of a chain of ``labels`` decided at step ``decision``, ``at`` running there."""
    losers, ancestors = sides.losers, sides.ancestors
    running = set(at)
    lab0 = labels[decision]
    if lab0.kind is not LabelKind.START:
        running.discard(lab0.instance)
    must_stop = {x for x in losers & running}
    problems: list[str] = []
    stopped: set[str] = set()
    for k in range(decision + 1, len(labels)):
        lab = labels[k]
        x = lab.instance
        if not (must_stop - stopped):
            break
        if lab.kind is LabelKind.STOP and x in must_stop:
            below = {d for d in model.descendants(x) if d != x} & must_stop
            if below - stopped:
                problems.append(
                    f"`{x}` is stopped before {', '.join(f'`{d}`' for d in sorted(below - stopped))}"
                )
            stopped.add(x)
        elif x in losers:
            problems.append(f"`{lab}` of the losing side happens after the decision, before it is stopped")
        elif lab.kind in (LabelKind.DONE, LabelKind.FAIL) and x in ancestors:
            problems.append(f"`{lab}` ends the composite's group before the losing side is stopped")
    left = must_stop - stopped
    if left:
        problems.append(
            f"{', '.join(f'`{x}`' for x in sorted(left))} of the losing side "
            f"{'is' if len(left) == 1 else 'are'} never stopped"
        )
    return problems


def check_preemption(model: Model, lts: Lts) -> list[CheckResult]:
    """One verdict per ``#`` composite; see the module docstring."""
    an = analysis(lts)
    tt = lts.table
    started_at: dict[tuple[str, int], list[int]] = {}  # (parent group, leaf pos) -> start transitions
    # The parent group of each label's instance, for the labels that are starts of one.
    parent_of: list[str | None] = [None] * len(tt.labels)
    for lid, lab in enumerate(tt.labels):
        if lab.kind is LabelKind.START and lab.instance in model.instances:
            parent_of[lid] = model.instances[lab.instance].parent
    poss = tt.pos
    for ti, lid in enumerate(tt.label):
        parent = parent_of[lid]
        if parent is not None and poss[ti] >= 0:
            started_at.setdefault((parent, poss[ti]), []).append(ti)
    decisions: dict[tuple[str, int], list[Preemption]] = {}
    for pre in lts.preemptions:
        decisions.setdefault((pre.group, pre.pos), []).append(pre)

    results: list[CheckResult] = []
    for g in model.descendants(lts.root):
        if model.instances[g].kind is not Kind.GROUP:
            continue
        term = model.term_of(g)
        if term is None:
            continue
        for node in nodes(term):
            if isinstance(node, Bin) and node.op is Op.DIS:
                results.extend(_one(model, lts, an, g, node, started_at, decisions.get((g, node.pos), [])))
    if not results:
        return [
            result(model, lts, CheckName.PREEMPTION, Status.PASS, lts.root, "no `#` composite in the spec")
        ]
    return results


def _one(
    model: Model,
    lts: Lts,
    an: Analysis,
    g: str,
    node: Bin,
    started_at: dict[tuple[str, int], list[int]],
    decided: list[Preemption],
) -> list[CheckResult]:
    subject = f"{g}: {_text(model, node)}"
    span = pos_span(model, node.pos)
    sides = {Side.LEFT: node.left, Side.RIGHT: node.right}

    def starts(n: TermNode) -> list[int]:
        return [ti for leaf in leaves(n) for ti in started_at.get((g, leaf.pos), [])]

    partial = not lts.complete  # every claim below but a broken rule is about what never happens
    if not starts(node):
        msg = f"`{_text(model, node)}` in `{g}` is never reached on any run"
        if partial:
            msg += f" ({PARTIAL})"
        return [
            result(model, lts, CheckName.PREEMPTION, Status.WARN, subject, msg, None, [span], partial=partial)
        ]

    out: list[CheckResult] = []
    # The winner/loser rule on every decision.
    srcs, dist = lts.table.src, an.bfs[0]
    memo = RuleMemo()
    for pre in sorted(decided, key=lambda p: (dist[srcs[p.transition]], p.transition)):
        problems = rule_violations(model, lts, pre, node, memo)
        if problems:
            chain = chain_from(lts, pre.transition)
            path = [*an.path_to(srcs[pre.transition]), *chain]
            out.append(
                result(
                    model,
                    lts,
                    CheckName.PREEMPTION,
                    Status.FAIL,
                    subject,
                    f"the winner/loser rule is broken when the {pre.winner.value} side wins: "
                    + "; ".join(problems),
                    Witness(tuple(path)),
                    [span],
                )
            )
            break

    won = {p.winner for p in decided}
    if won == {Side.LEFT, Side.RIGHT}:
        if not out:
            out.append(
                result(
                    model,
                    lts,
                    CheckName.PREEMPTION,
                    Status.PASS,
                    subject,
                    f"either side can win (left `{_text(model, node.left)}`, "
                    f"right `{_text(model, node.right)}`); "
                    f"the loser is stopped at once in all {len(decided)} decisions",
                    None,
                    [span],
                    partial=partial,
                )
            )
        return out
    if not won:
        out.append(_undecided(model, lts, an, g, node, starts, subject, span))
        return out

    for side in (Side.LEFT, Side.RIGHT):
        if side in won:
            continue
        n = sides[side]
        other = Side.RIGHT if side is Side.LEFT else Side.LEFT
        text, other_text = _text(model, n), _text(model, sides[other])
        side_span = pos_span(model, n.pos)
        wins_other = [p for p in decided if p.winner is other]
        witness = None
        if wins_other:
            srcs = lts.table.src
            first = min(wins_other, key=lambda p: (an.bfs[0][srcs[p.transition]], p.transition))
            src = srcs[first.transition]
            witness = Witness((*an.path_to(src), *chain_from(lts, first.transition)))
        if not starts(n):
            status = Status.WARN
            msg = f"the {side.value} side `{text}` never starts: `{other_text}` always ends at once"
        elif not _can_end(model, g, n).any:
            status = Status.WARN
            msg = (
                f"the {side.value} side `{text}` never wins: it cannot end by itself, so it only ever ends "
                f"when `{other_text}` preempts it"
            )
        else:
            status = Status.FAIL if lts.complete else Status.WARN
            msg = (
                f"the {side.value} side `{text}` never wins, although it can end by itself: "
                f"on every run `{other_text}` ends first or it never can"
            )
            if not lts.complete:
                msg += f" ({PARTIAL})"
        out.append(
            result(
                model,
                lts,
                CheckName.PREEMPTION,
                status,
                subject,
                msg,
                witness,
                [side_span, span],
                partial=partial,
            )
        )
    return out


def _sequences(op: Op) -> bool:
    """Whether ``P op Q`` starts ``Q`` only once ``P`` has ended."""
    if op is Op.SEQ or op is Op.COND or op is Op.REC:
        return True
    if op is Op.PAR or op is Op.DIS:
        return False
    assert_never(op)


def sequenced_after(term: TermNode | None, target: Bin) -> list[TermNode]:
    """The parts of ``term`` that can only start once ``target`` has ended (sequenced after it)."""
    out: list[TermNode] = []

    def walk(n: TermNode, pending: list[TermNode]) -> bool:
        if n is target:
            out.extend(pending)
            return True
        if isinstance(n, Leaf):
            return False
        return walk(n.left, [n.right, *pending] if _sequences(n.op) else pending) or walk(n.right, pending)

    if term is not None:
        walk(term, [])
    return out


def _undecided(
    model: Model,
    lts: Lts,
    an: Analysis,
    g: str,
    node: Bin,
    starts: Callable[[TermNode], list[int]],
    subject: str,
    span: Span | None,
) -> CheckResult:
    """Neither side ever wins: the composite never ends. A defect when something sequenced
    after it never starts on any run (the LTS has no transition that starts it); otherwise a
    warning (an activity that runs for ever, or one that only an enclosing ``#`` ends)."""
    parts = []
    for side, n in (("left", node.left), ("right", node.right)):
        how = "can end by itself" if _can_end(model, g, n).any else "cannot end by itself"
        parts.append(f"the {side} side `{_text(model, n)}` {how}")
    msg = f"neither side ever wins, so `{_text(model, node)}` never ends ({'; '.join(parts)})"
    later = sequenced_after(model.term_of(g), node)
    never = [n for n in later if not starts(n)]
    status = Status.WARN
    if never:
        status = Status.FAIL if lts.complete else Status.WARN
        msg += f"; what follows it never starts: {', '.join(f'`{_text(model, n)}`' for n in never)}"
    elif later:
        msg += (
            "; what follows it still starts, on runs where an enclosing `#` cuts it short or it is "
            f"not reached: {', '.join(f'`{_text(model, n)}`' for n in later)}"
        )
    witness = None
    first = an.nearest_transition(starts(node))
    if first is not None:
        rest = settle(lts, lts.table.dst[first])
        witness = Witness((*an.path_through(first), *rest.path), rest.cycle)
        if rest.diverges:
            msg += (
                "; once it starts, the supervisors livelock: the witness ends in a reaction that repeats "
                "for ever with no controller event taking part"
            )
    if not lts.complete:
        msg += f" ({PARTIAL})"
    return result(
        model, lts, CheckName.PREEMPTION, status, subject, msg, witness, [span], partial=not lts.complete
    )
