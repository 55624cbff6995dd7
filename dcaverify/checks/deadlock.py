"""Deadlock (``docs/language.md`` §4.6).

A **deadlock** is a reachable stable configuration whose root has not ended, in which
no controller event is enabled, and in which some running controller is blocked on an
input it ``needs`` that is not fed. A stuck configuration with no blocked controller
(only ``runs forever`` / ``may terminate`` controllers are running and none can end)
is *not* a deadlock: :mod:`dcaverify.checks.nontermination` reports it.

No event is enabled when the state has no controller-event transition, no running
controller can do ``done`` (``StateInfo.enabled``) and none ``may fail``; asking both the
transitions and the state description keeps a partial LTS honest (its unexplored frontier
has no transitions yet, but its state description still says what could happen).

One ``fail`` per distinct set of blocked controllers (at most :data:`MAX_FINDINGS`, the
nearest first), each with the shortest trace to such a configuration; otherwise ``pass``
(``warn`` on a partial LTS).
"""

from __future__ import annotations

from dcaverify.checks.outcome import more_may_exist, partial_pass, result
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness, pos_span
from semantics.lts import Lts
from semantics.model import Kind, Model

__all__ = ["MAX_FINDINGS", "check_deadlock", "deadlock_states"]

MAX_FINDINGS = 5


def deadlock_states(model: Model, lts: Lts) -> list[int]:
    """The deadlocked states of ``lts``, in state order."""
    world = lts.table.world
    may_fail = {
        p
        for p, inst in model.instances.items()
        if inst.kind is Kind.CONTROLLER and model.controller_type_of(p).may_fail
    }
    out: list[int] = []
    for s, info in enumerate(lts.states):
        if not info.stable or info.root.ended or not info.blocked:
            continue
        if info.enabled or (info.running & may_fail):
            continue
        if any(world[ti] for ti in lts.out[s]):
            continue
        if info.blocked & info.running:
            out.append(s)
    return out


def _unfed(model: Model, lts: Lts, state: int, ctrl: str) -> list[str]:
    info = lts.states[state]
    return [p for p in model.controller_type_of(ctrl).needs if f"{ctrl}.{p}" not in info.fed]


def check_deadlock(model: Model, lts: Lts) -> list[CheckResult]:
    """Deadlocks of ``lts``; see the module docstring."""
    an = analysis(lts)
    by_blocked: dict[frozenset[str], list[int]] = {}
    for s in deadlock_states(model, lts):
        by_blocked.setdefault(lts.states[s].blocked & lts.states[s].running, []).append(s)
    if not by_blocked:
        return [partial_pass(model, lts, CheckName.DEADLOCK, lts.root, "no deadlock")]
    found: list[tuple[int, int, frozenset[str]]] = []
    dist, _ = an.bfs
    for blocked, states in by_blocked.items():
        near = an.nearest(states)
        if near is not None:
            found.append((dist[near], near, blocked))
    # nearest first; on a tie by the blocked controllers' names (not the state's number, an
    # accident of exploration order: the compositional engine orders its findings alike)
    found.sort(key=lambda f: (f[0], sorted(f[2]), f[1]))
    results: list[CheckResult] = []
    for _d, s, blocked in found[:MAX_FINDINGS]:
        info = lts.states[s]
        parts = []
        spans = []
        for c in sorted(blocked):
            ports = _unfed(model, lts, s, c)
            names = ", ".join(f"`{p}`" for p in ports)
            parts.append(f"`{c}` waits for input {names}, which no running controller feeds")
            # the leaf that started the blocked controller, then its type declaration
            start = next(
                (ti for ti in reversed(an.path_to(s)) if str(lts.transitions[ti].label) == f"start({c})"),
                None,
            )
            if start is not None:
                spans.append(pos_span(model, lts.transitions[start].pos))
            spans.append(model.controller_type_of(c).span)
        others = sorted(p for p in info.running - blocked if model.instances[p].kind is Kind.CONTROLLER)
        msg = f"deadlock: {'; '.join(parts)}, and no controller event can happen"
        if others:
            msg += f" (also running, unable to end: {', '.join(f'`{o}`' for o in others)})"
        msg += f"; `{lts.root}` can never end"
        if len(found) > MAX_FINDINGS and (_d, s, blocked) == found[MAX_FINDINGS - 1]:
            msg += f" ({len(found) - MAX_FINDINGS} more deadlocks with other blocked controllers not shown)"
        results.append(
            result(
                model,
                lts,
                CheckName.DEADLOCK,
                Status.FAIL,
                ", ".join(sorted(blocked)),
                msg,
                Witness(tuple(an.path_to(s))),
                spans,
            )
        )
    if not lts.complete:
        results.append(more_may_exist(model, lts, CheckName.DEADLOCK, "more deadlocks may exist"))
    return results
