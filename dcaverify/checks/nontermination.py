"""Non-termination (``docs/language.md`` §4.6), both forms.

**(a) the root can never end.** ``D`` is the set of reachable states from which no
final state is reachable (backward reachability from the final states). ``D`` is
closed under successors, so every run that enters it ends in a *bottom*: a dead end
(a stuck configuration: a deadlock, or only ``runs forever`` controllers left) or a
cycle (a non-trivial SCC of ``D``). The witness is the shortest trace to a bottom —
for a cycle, a lasso — and the message says at which step the root's fate was sealed
(the first state of ``D`` on the trace), which controllers are still running and why
none of them can end.

**(b) a weakly fair run never ends the root** although it could still end. Fair runs
are defined in :mod:`dcaverify.graph.fairness`: the infinite runs that take every
``done(x)`` of a ``terminates`` controller that stays enabled, and the runs that stay
for ever in a *quiescent* stable configuration — one where no such ``done(x)`` is
enabled (only ``may terminate`` / ``may fail`` / ``runs forever`` controllers can act,
and none has to). Seeds are the fair SCCs and quiescent states outside ``D``; the
witness is a lasso through a fair cycle, or the trace to the quiescent state.

**Intended non-termination.** ``properties { runs forever; }`` in a group declares
that the group running for ever is intended (``Model.runs_forever``). A bottom or seed
is *explained* when every controller running throughout it (in the dead end or
quiescent state; in every state of the cycle) lies inside a declared group that runs
throughout it too: then nothing but what the author declared keeps the root from
ending. So declare the groups that run for ever by design (the motion controller, a
watchdog), not their ancestors: a declaration on the root explains everything. One
running controller outside every declared group (a sensor whose detector can never
fire) makes the finding a defect, and the message names it. A finding is ``warn`` with ``intended=True`` when
every bottom (resp. seed) it stands for is explained, and ``fail`` otherwise; when
both kinds exist, both are reported, so the report separates what is intended from
what is a defect. Deadlocks are bottoms too (the root cannot end); the deadlock check
reports them in addition, with the blocked port.

**Divergent reactions.** A cycle of ``D`` without a stable state is a reaction that
never ends (``docs/decisions.md``, "Divergent reactions"): the supervisors livelock, and
no controller event can take part (controllers act only in stable configurations), so
the message says so instead of naming what a controller could do.

On a partial LTS the unexplored frontier counts as "may still end": ``D`` is then the set
of states that reach neither a final state nor the frontier (all they reach has been
explored, so what is found there is real), which leaves out the stuck configurations
(they cannot be told from unexplored ones). The findings are reported, then a partial
``warn`` saying that more may exist.
"""

from __future__ import annotations

from collections.abc import Iterable

from dcaverify.checks.outcome import PARTIAL, more_may_exist, result
from dcaverify.checks.term_walk import recurrences
from dcaverify.graph.analysis import Analysis, analysis
from dcaverify.graph.fairness import fair_cycle, fair_events, unfair_obligations
from dcaverify.graph.reaction import is_divergent
from dcaverify.graph.scc import sccs
from dcaverify.graph.search import bfs_path
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness, pos_span
from semantics.lts import Label, Lts
from semantics.model import Kind, Model
from semantics.printer import show_term
from semantics.span import Span
from semantics.syntax import RunsForever, Termination

__all__ = ["check_nontermination", "recurrence_note"]

_ALL = lambda _ti: True  # noqa: E731


def _declared(model: Model, root: str) -> frozenset[str]:
    below = set(model.descendants(root))
    return frozenset(g for g in model.runs_forever if g in below)


def _throughout(
    model: Model, lts: Lts, states: Iterable[int], declared: frozenset[str]
) -> tuple[set[str], set[str]]:
    """The declared groups and the controllers that run in every one of ``states``."""
    groups = set(declared)
    controllers: set[str] | None = None
    for s in states:
        running = lts.states[s].running
        groups &= running
        ctrl = {p for p in running if model.instances[p].kind is Kind.CONTROLLER}
        controllers = ctrl if controllers is None else controllers & ctrl
    return groups, controllers or set()


def _uncovered(controllers: set[str], groups: set[str]) -> list[str]:
    return sorted(c for c in controllers if not any(c.startswith(g + ".") for g in groups))


def _explained_by(model: Model, lts: Lts, states: Iterable[int], declared: frozenset[str]) -> list[str]:
    """The `runs forever` declarations that explain why the run never ends in ``states``.

    A finding is intended only when *every* controller running throughout ``states`` lies
    inside a group declared `runs forever` that runs throughout them too: then nothing but
    what the author declared keeps the root from ending. One controller outside every such
    group (a sensor whose detector never fires, a servo that is never preempted) makes the
    finding a defect, and the result is ``[]``. The groups returned are the innermost
    declared group of each such controller (all of them when no controller runs).
    """
    groups, controllers = _throughout(model, lts, states, declared)
    if not groups or _uncovered(controllers, groups):
        return []

    def innermost(c: str) -> str:
        return max((g for g in groups if c.startswith(g + ".")), key=lambda g: g.count("."))

    used = {innermost(c) for c in controllers}
    return sorted(used or groups, key=lambda g: (g.count("."), g))


def _unexplained(model: Model, lts: Lts, states: Iterable[int], declared: frozenset[str]) -> list[str]:
    """Controllers running throughout ``states`` that no declared group running throughout covers."""
    groups, controllers = _throughout(model, lts, states, declared)
    return _uncovered(controllers, groups)


def why_running(model: Model, lts: Lts, state: int, path: str) -> str:
    """Why controller ``path``, running in stable ``state``, does not end there (for messages)."""
    ct = model.controller_type_of(path)
    info = lts.states[state]
    if ct.termination is Termination.RUNS_FOREVER:
        return "runs forever"
    unfed = [p for p in ct.needs if f"{path}.{p}" not in info.fed]
    if unfed and info.stable:
        return f"needs input {', '.join(unfed)}, which is not fed"
    if ct.termination is Termination.MAY_TERMINATE:
        return "may terminate, and need not"
    return "can end"


def _describe_running(model: Model, lts: Lts, states: Iterable[int]) -> str:
    """The controllers running throughout ``states`` and why they do not end. In a divergent
    reaction (no stable state) no controller can act at all, whatever its type."""
    common: set[str] | None = None
    for s in states:
        running = {p for p in lts.states[s].running if model.instances[p].kind is Kind.CONTROLLER}
        common = running if common is None else common & running
    if not common:
        return ""
    stable = next((s for s in states if lts.states[s].stable), None)
    if stable is None:
        parts = [f"`{c}`" for c in sorted(common)]
        return "still running, and unable to act while the reaction goes on: " + ", ".join(parts)
    parts = [f"`{c}` ({why_running(model, lts, stable, c)})" for c in sorted(common)]
    return "still running: " + ", ".join(parts)


def _recurrence_note(model: Model, lts: Lts, comp: Iterable[int]) -> tuple[str, list[Span | None]]:
    return recurrence_note(model, set.intersection(*(set(lts.states[s].running) for s in comp)))


def recurrence_note(model: Model, groups: Iterable[str]) -> tuple[str, list[Span | None]]:
    """The note on the ``:;`` s that restart in a component throughout which ``groups`` run
    (each group's ``:;`` nodes, in pre-order), and their places (the compositional engine
    words its findings with it too)."""
    notes: list[str] = []
    spans: list[Span | None] = []
    for g in sorted(groups):
        if model.instances[g].kind is not Kind.GROUP:
            continue
        for rec in recurrences(model.term_of(g)):
            notes.append(f"`{show_term(rec)}` in `{g}` starts again each time its right side ends")
            spans.append(pos_span(model, rec.pos))
    return ("; ".join(notes), spans)


def _sealed_at(an: Analysis, path: list[int], doomed: frozenset[int]) -> int:
    """How many steps of ``path`` happen before the first state of ``doomed``."""
    dsts = an.lts.table.dst
    if an.lts.initial in doomed:
        return 0
    for k, ti in enumerate(path):
        if dsts[ti] in doomed:
            return k + 1
    return len(path)


def _any_cycle(lts: Lts, comp: frozenset[int], entry: int) -> list[int]:
    dsts = lts.table.dst
    inside = lambda ti: dsts[ti] in comp  # noqa: E731
    return bfs_path(lts, entry, lambda s: s == entry, inside, within=comp, nonempty=True) or []


def check_nontermination(model: Model, lts: Lts) -> list[CheckResult]:
    """Both forms of non-termination for ``lts``; see the module docstring."""
    an = analysis(lts)
    root = lts.root
    declared = _declared(model, root)
    fair = fair_events(model, root)
    results: list[CheckResult] = []
    doomed = frozenset(range(lts.n_states)) - an.may_end
    if doomed:
        results.extend(_form_a(model, lts, an, doomed, declared))

    results.extend(_form_b(model, lts, an, doomed, declared, fair))

    if not results:
        if lts.complete:
            results.append(
                result(
                    model,
                    lts,
                    CheckName.NON_TERMINATION,
                    Status.PASS,
                    root,
                    f"`{root}` can end from every reachable configuration, and every weakly fair run ends it",
                )
            )
        else:
            results.append(
                result(
                    model,
                    lts,
                    CheckName.NON_TERMINATION,
                    Status.WARN,
                    root,
                    f"{PARTIAL}: no weakly fair cycle that never ends `{root}` in the explored part",
                    partial=True,
                )
            )
    elif not lts.complete:
        results.append(more_may_exist(model, lts, CheckName.NON_TERMINATION))
    return results


def _form_a(
    model: Model, lts: Lts, an: Analysis, doomed: frozenset[int], declared: frozenset[str]
) -> list[CheckResult]:
    root = lts.root
    dist, _ = an.bfs
    # Bottoms: dead ends and cycles of the doomed region.
    bottoms: list[tuple[int, frozenset[int], bool]] = []  # (entry, states, is_cycle)
    for s in sorted(doomed & an.dead_ends):
        bottoms.append((s, frozenset([s]), False))
    for comp in sccs(lts, None, doomed):
        entry = an.nearest(comp)
        if entry is not None:
            bottoms.append((entry, comp, True))
    out: list[CheckResult] = []
    for want_intended in (False, True):
        chosen = [b for b in bottoms if bool(_explained_by(model, lts, b[1], declared)) == want_intended]
        if not chosen:
            continue
        entry, comp, is_cycle = min(chosen, key=lambda b: (dist[b[0]], b[0]))
        path = an.path_to(entry)
        cycle = _any_cycle(lts, comp, entry) if is_cycle else []
        sealed = _sealed_at(an, path, doomed)
        when = "on any run" if sealed == 0 else f"after step {sealed} of the witness"
        msg = f"`{root}` can never end {when}"
        spans: list[Span | None] = []
        if is_cycle and is_divergent(lts, comp):
            note, spans = _recurrence_note(model, lts, comp)
            msg += (
                ": the supervisors livelock, repeating a reaction for ever with no controller event "
                "taking part" + (f" ({note})" if note else "")
            )
        elif is_cycle:
            note, spans = _recurrence_note(model, lts, comp)
            msg += ": the run cycles for ever" + (f" ({note})" if note else "")
        else:
            info = lts.states[entry]
            msg += ": it gets stuck" if info.blocked else ": nothing more can happen"
        running = _describe_running(model, lts, comp)
        if running:
            msg += f"; {running}"
        out.append(
            _finding(
                model, lts, msg, comp, declared, want_intended, Witness(tuple(path), tuple(cycle)), spans
            )
        )
    return out


def _form_b(
    model: Model,
    lts: Lts,
    an: Analysis,
    doomed: frozenset[int],
    declared: frozenset[str],
    fair: frozenset[Label],
) -> list[CheckResult]:
    root = lts.root
    dist, _ = an.bfs
    seeds: list[tuple[int, frozenset[int], bool]] = []
    for s, info in enumerate(lts.states):
        if s in doomed or not info.stable or info.root.ended or s in an.dead_ends:
            continue
        if not (an.enabled_done[s] & fair):
            seeds.append((s, frozenset([s]), False))
    scope = None if not doomed else frozenset(range(lts.n_states)) - doomed
    for comp in sccs(lts, None, scope):
        if unfair_obligations(lts, comp, _ALL, fair):
            continue
        entry = an.nearest(comp)
        if entry is not None:
            seeds.append((entry, comp, True))
    out: list[CheckResult] = []
    for want_intended in (False, True):
        chosen = [b for b in seeds if bool(_explained_by(model, lts, b[1], declared)) == want_intended]
        if not chosen:
            continue
        entry, comp, is_cycle = min(chosen, key=lambda b: (dist[b[0]], b[0]))
        path = an.path_to(entry)
        spans: list[Span | None] = []
        if is_cycle:
            cycle = fair_cycle(lts, comp, entry, _ALL, fair)
            note, spans = _recurrence_note(model, lts, comp)
            msg = f"`{root}` may never end: a weakly fair run repeats the cycle of this witness for ever" + (
                f" ({note})" if note else ""
            )
        else:
            cycle = []
            msg = (
                f"`{root}` may never end: in the last configuration of this witness no controller that "
                f"`terminates` can end, so nothing has to happen"
            )
            running = _describe_running(model, lts, comp)
            if running:
                msg += f"; {running}"
        if entry in an.can_end:
            msg += f", although `{root}` could still end from there"
        else:
            msg += f", although `{root}` might still end from there (beyond the explored part)"
        out.append(
            _finding(
                model, lts, msg, comp, declared, want_intended, Witness(tuple(path), tuple(cycle)), spans
            )
        )
    return out


def _finding(
    model: Model,
    lts: Lts,
    msg: str,
    comp: frozenset[int],
    declared: frozenset[str],
    intended: bool,
    witness: Witness,
    spans: list[Span | None],
) -> CheckResult:
    """A non-termination result: ``fail``, or ``warn`` naming the `runs forever` declarations
    that explain ``comp`` when the finding is intended."""
    status = Status.FAIL
    if intended:
        groups = _explained_by(model, lts, comp, declared)
        msg += f"; declared intended: {', '.join(f'`{g}`' for g in groups)} `runs forever`"
        status = Status.WARN
        spans = [*spans, *_declaration_spans(model, groups)]
    elif declared:
        loose = _unexplained(model, lts, comp, declared)
        if loose:
            msg += "; no `runs forever` declaration covers " + ", ".join(f"`{c}`" for c in loose)
    return result(
        model, lts, CheckName.NON_TERMINATION, status, lts.root, msg, witness, spans, intended=intended
    )


def _declaration_spans(model: Model, groups: list[str]) -> list[Span | None]:
    """Where the `runs forever` declarations of ``groups`` are written."""
    spans: list[Span | None] = []
    for p in model.properties:
        if p.group in groups and isinstance(p.decl.prop, RunsForever):
            spans.append(p.decl.span)
    return spans
