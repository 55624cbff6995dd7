"""The property patterns of a spec, in the logic and checked directly.

A spec states properties in a group's ``properties`` section (``semantics.syntax``); their
instance paths are relative to that group. Each pattern has a translation into the
logic of :mod:`semantics.formula.syntax` and a direct, linear-time check that also builds
the shortest witness; the tests check that both agree on random specs.

Translations (``G`` is the declaring group; ``F`` a state formula over ``running``):

========================  ==============================================================
``never F``               ``[true*] (stable && !final => !F)``
``always F``              ``[true*] (stable && !final => F)``
``E2 only after E1``      ``[(!E1)* . E2] false``
``after E1 eventually E2`` ``[true* . E1] !V`` — V: "some fair maximal run avoids E2"
========================  ==============================================================

``never``/``always`` speak of the reachable **stable** configurations in which the root
still runs (inside a reaction chain a supervisor is between two commands; once the root
has ended nothing runs, and ``always running(motion)`` means "while the system runs").
For response, a maximal run after E1 avoids E2 when it reaches a dead end (the root
ended, or nothing can happen), stays for ever in a *quiescent* stable configuration
(no controller that ``terminates`` can do ``done``: nothing has to happen), or is
infinite and weakly fair
(:mod:`dcaverify.graph.fairness`)::

    V = (mu W. [true]false || Q || <!E2>W) || Fair || (mu U. Div || <!E2>U)
    Q = stable && [e1]false && … && [en]false          (e1 … en: the fair done events)
    Fair = nu Z. (<!E2>Z) && ⋀_i mu Y. (<!E2 && ei>Z || (stable && [ei]false && <!E2>Z) || <!E2>Y)
    Div = nu D. !stable && <!E2>D                      (a reaction that never ends)

``Fair`` is the standard fixpoint for a generalised Büchi condition (Emerson & Lei,
*Efficient model checking in fragments of the propositional mu-calculus*, LICS 1986),
one acceptance set per fair event (taken, or seen disabled in a stable state); it has
alternation depth 2, which the checker evaluates by nested iteration. Without fairness
(``fair=None``) the translation is the familiar alternation-free
``[true* . E1] mu X. (<true>true && [!E2]X)``, where every infinite run counts.

**Paths in formulas.** An instance pattern in a ``formula "…"`` is relative to the
declaring group, like the paths of the other patterns, except that one starting with
the root's name (``main`` or ``main.…``) is absolute; ``*`` matches any characters,
dots included (``done(*)`` is any ``done`` below the group). Elaboration resolves them
(:mod:`semantics.formula.paths`) and stores the absolute formula in the model.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from dcaverify.graph.analysis import analysis
from dcaverify.graph.fairness import fair_cycle, unfair_obligations
from dcaverify.graph.scc import sccs
from dcaverify.graph.search import backward_closure, bfs_path
from dcaverify.witness import Witness
from semantics import syntax as ast
from semantics.formula import syntax as s
from semantics.lts import Label, LabelKind, Lts, StateInfo
from semantics.printer import show_property  # re-exported: the text messages quote

__all__ = [
    "check_precedence",
    "check_response",
    "check_state_invariant",
    "event_label",
    "invariant_formula",
    "precedence_formula",
    "response_formula",
    "show_property",
    "state_formula",
    "state_predicate",
]

_TRUE = s.RAct(s.ATrue())


# ------------------------------------------------------------ translations
def event_label(e: ast.EventPat, group: str) -> Label:
    """The one §3 label an event pattern of group ``group`` stands for."""
    path = ".".join((group, *(i.name for i in e.path.parts)))
    return Label(LabelKind(e.kind.value), path)


def _label_action(lab: Label) -> s.Action:
    return s.ALabel(lab.kind.value, lab.instance)


def state_formula(f: ast.StateFormula, group: str) -> s.Formula:
    """A state formula of a spec, in the logic (absolute paths)."""
    if isinstance(f, ast.Running):
        return s.FRunning(".".join((group, *(i.name for i in f.path.parts))))
    if isinstance(f, ast.Not):
        return s.FNot(state_formula(f.operand, group))
    left, right = state_formula(f.left, group), state_formula(f.right, group)
    if f.op is ast.BoolOp.AND:
        return s.FAnd(left, right)
    if f.op is ast.BoolOp.OR:
        return s.FOr(left, right)
    return s.FImplies(left, right)


def state_predicate(f: ast.StateFormula, group: str) -> Callable[[StateInfo], bool]:
    """The same state formula, as a predicate on a state's description (for direct checks)."""
    if isinstance(f, ast.Running):
        path = ".".join((group, *(i.name for i in f.path.parts)))
        return lambda st: path in st.running
    if isinstance(f, ast.Not):
        inner = state_predicate(f.operand, group)
        return lambda st: not inner(st)
    a, b = state_predicate(f.left, group), state_predicate(f.right, group)
    if f.op is ast.BoolOp.AND:
        return lambda st: a(st) and b(st)
    if f.op is ast.BoolOp.OR:
        return lambda st: a(st) or b(st)
    return lambda st: (not a(st)) or b(st)


def invariant_formula(good: s.Formula) -> s.Formula:
    """``[true*] (stable && !final => good)``: ``always good``; ``never F`` is ``invariant_formula(!F)``."""
    return s.FBox(s.RStar(_TRUE), s.FImplies(s.FAnd(s.FStable(), s.FNot(s.FFinal())), good))


def precedence_formula(event: Label, after: Label) -> s.Formula:
    """``event only after after``: ``[(!after)* . event] false``."""
    return s.FBox(
        s.RSeq(s.RStar(s.RAct(s.ANot(_label_action(after)))), s.RAct(_label_action(event))), s.FFalse()
    )


def response_formula(trigger: Label, response: Label, fair: frozenset[Label] | None) -> s.Formula:
    """``after trigger eventually response``, with weak fairness over the ``done`` events in
    ``fair`` (``None``: every infinite run counts). See the module docstring."""
    trig = s.RSeq(s.RStar(_TRUE), s.RAct(_label_action(trigger)))
    not_resp = s.ANot(_label_action(response))
    step = s.RAct(not_resp)
    if fair is None:
        body = s.FAnd(s.FDiamond(_TRUE, s.FTrue()), s.FBox(step, s.FVar("X")))
        return s.FBox(trig, s.FMu("X", body))
    events = sorted(fair, key=str)
    dead = s.FBox(_TRUE, s.FFalse())
    quiet: s.Formula = s.FStable()
    for e in events:
        quiet = s.FAnd(quiet, s.FBox(s.RAct(_label_action(e)), s.FFalse()))
    reach = s.FMu("W", s.FOr(s.FOr(dead, quiet), s.FDiamond(step, s.FVar("W"))))
    z = s.FVar("Z")
    conj: s.Formula = s.FDiamond(step, z)
    for e in events:
        ea = _label_action(e)
        taken = s.FDiamond(s.RAct(s.AAnd(not_resp, ea)), z)
        off = s.FAnd(s.FAnd(s.FStable(), s.FBox(s.RAct(ea), s.FFalse())), s.FDiamond(step, z))
        conj = s.FAnd(conj, s.FMu("Y", s.FOr(s.FOr(taken, off), s.FDiamond(step, s.FVar("Y")))))
    fair_path = s.FNu("Z", conj)
    # A reaction that never ends (a cycle of chain states) is a fair run: no controller
    # event can happen in it (dcaverify.graph.fairness: no obligation without stable states).
    diverge = s.FNu("D", s.FAnd(s.FNot(s.FStable()), s.FDiamond(step, s.FVar("D"))))
    to_diverge = s.FMu("U", s.FOr(diverge, s.FDiamond(step, s.FVar("U"))))
    return s.FBox(trig, s.FNot(s.FOr(s.FOr(reach, fair_path), to_diverge)))


# ------------------------------------------------------------ direct checks
def check_state_invariant(lts: Lts, bad: Callable[[StateInfo], bool]) -> Witness | None:
    """The shortest trace to a reachable stable state, root not ended, where ``bad`` holds, or ``None``."""
    an = analysis(lts)
    target = an.nearest(i for i, st in enumerate(lts.states) if st.stable and not st.root.ended and bad(st))
    return None if target is None else Witness(tuple(an.path_to(target)))


def check_precedence(lts: Lts, event: Label, after: Label) -> Witness | None:
    """The shortest trace that does ``event`` before any ``after``, or ``None``."""
    trans = lts.transitions
    parent: dict[int, int] = {}
    seen = {lts.initial}
    frontier = deque([lts.initial])
    while frontier:
        st = frontier.popleft()
        for ti in lts.out[st]:
            t = trans[ti]
            if t.label == event:
                path = [ti]
                cur = st
                while cur != lts.initial:
                    p = parent[cur]
                    path.append(p)
                    cur = trans[p].src
                return Witness(tuple(path[::-1]))
            if t.label == after or t.dst in seen:
                continue
            seen.add(t.dst)
            parent[t.dst] = ti
            frontier.append(t.dst)
    return None


def check_response(
    lts: Lts, trigger: Label, response: Label, fair: frozenset[Label] | None
) -> Witness | None:
    """A shortest run that does ``trigger`` and then never ``response`` (a trace to a dead end or
    quiescent state, or a lasso through a fair cycle), or ``None`` if every such run does
    ``response``. ``fair=None``: every infinite run counts, and no state is quiescent."""
    an = analysis(lts)
    trans = lts.transitions
    frontier_states = an.frontier

    index, ids = an.label_ids
    resp_id = index.get(response, -1)

    def allowed(ti: int) -> bool:
        return ids[ti] != resp_id

    seeds: dict[int, frozenset[int] | None] = {}  # state -> its cycle component (None: ends there)
    for st in an.dead_ends:
        if st not in frontier_states:
            seeds[st] = None
    if fair is not None:
        for i, info in enumerate(lts.states):
            if info.stable and i not in frontier_states and not (an.enabled_done[i] & fair):
                seeds.setdefault(i, None)
    for comp in sccs(lts, allowed):
        if fair is not None and unfair_obligations(lts, comp, allowed, fair):
            continue
        for st in comp:
            if st not in seeds:
                seeds[st] = comp
    if not seeds:
        return None
    bad = backward_closure(lts, seeds, allowed)
    trig_id = index.get(trigger, -2)
    # Breadth-first over (state, phase): phase 1 = after a trigger, no response since.
    start = (lts.initial, 0)
    parent: dict[tuple[int, int], tuple[tuple[int, int], int] | None] = {start: None}
    queue = deque([start])
    goal: tuple[int, int] | None = None
    while queue and goal is None:
        node = queue.popleft()
        st, phase = node
        for ti in lts.out[st]:
            t = trans[ti]
            nexts: list[tuple[int, int]] = []
            if phase == 0:
                nexts.append((t.dst, 0))
                if ids[ti] == trig_id and t.dst in bad:
                    nexts.append((t.dst, 1))
            elif allowed(ti) and t.dst in bad:
                nexts.append((t.dst, 1))
            for nx in nexts:
                if nx in parent:
                    continue
                parent[nx] = (node, ti)
                if nx[1] == 1 and nx[0] in seeds:
                    goal = nx
                    break
                queue.append(nx)
            if goal is not None:
                break
    if goal is None:
        return None
    path: list[int] = []
    cur = goal
    while parent[cur] is not None:
        prev, ti = parent[cur]  # type: ignore[misc]
        path.append(ti)
        cur = prev
    path.reverse()
    loop = seeds[goal[0]]
    if loop is None:
        return Witness(tuple(path))
    entry = goal[0]
    if fair is not None:
        cycle = fair_cycle(lts, loop, entry, allowed, fair)
    else:
        inside = lambda ti: allowed(ti) and trans[ti].dst in loop  # noqa: E731
        cycle = bfs_path(lts, entry, lambda x: x == entry, inside, within=loop, nonempty=True) or []
    return Witness(tuple(path), tuple(cycle))
