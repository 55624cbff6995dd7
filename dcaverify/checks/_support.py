"""What every check needs: shortest paths, witnesses mapped to source, SCCs, fair cycles.

Shortest witnesses come from one breadth-first tree from the initial state per LTS
(:func:`analysis`), cached while the LTS lives, so that the BFS distance of every state
is known and the shortest path to *any* of a set of targets is read off the tree.
Those are the paths :meth:`semantics.lts.Lts.shortest_path` finds (same lengths).

Weak fairness (``shared/dca-language.md`` §4.6): an infinite run is *fair* when every
controller whose type ``terminates`` and that stays able to do ``done`` eventually does.
Enabledness is judged in stable configurations only (inside a reaction chain no
controller event can happen, and a chain takes no time), so a run is fair iff, for every
such ``done(x)``, the run takes ``done(x)`` infinitely often or visits infinitely often a
stable state where ``done(x)`` is not enabled. A strongly connected set ``C`` of states
contains a fair cycle iff every such ``done(x)`` enabled in *all* stable states of ``C``
labels some transition inside ``C`` (the run that tours ``C`` is then fair, and no run
inside ``C`` is fair otherwise).
"""

from __future__ import annotations

import weakref
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from semantics.lts import Label, LabelKind, Lts
from semantics.model import Bin, Kind, Leaf, Model, Position, TermNode
from semantics.span import Span
from semantics.syntax import Op, Termination

PARTIAL = "state limit reached, the result is partial"

TransitionFilter = Callable[[int], bool]


@dataclass(frozen=True)
class Witness:
    """A witness as transition indices: ``path`` from the initial state, then ``cycle`` (a lasso) if any."""

    path: tuple[int, ...]
    cycle: tuple[int, ...] = ()


class Analysis:
    """Derived tables of one LTS, computed on first use (explicit mutable cache, kept apart
    from the frozen :class:`~semantics.lts.Lts`)."""

    def __init__(self, lts: Lts) -> None:
        self.lts = lts

    @cached_property
    def bfs(self) -> tuple[list[int], list[int]]:
        """``(dist, parent)``: BFS distance from the initial state (-1 unreachable) and the
        transition that first reached each state (-1 for the initial state)."""
        lts = self.lts
        n = lts.n_states
        dist = [-1] * n
        parent = [-1] * n
        dist[lts.initial] = 0
        frontier = deque([lts.initial])
        out, trans = lts.out, lts.transitions
        while frontier:
            s = frontier.popleft()
            d = dist[s] + 1
            for ti in out[s]:
                t = trans[ti].dst
                if dist[t] < 0:
                    dist[t] = d
                    parent[t] = ti
                    frontier.append(t)
        return dist, parent

    def path_to(self, state: int) -> list[int]:
        """Transition indices of a shortest path from the initial state to ``state``."""
        dist, parent = self.bfs
        if dist[state] < 0:
            raise ValueError(f"state {state} is not reachable")
        path: list[int] = []
        cur = state
        while cur != self.lts.initial:
            ti = parent[cur]
            path.append(ti)
            cur = self.lts.transitions[ti].src
        return path[::-1]

    def nearest(self, states: Iterable[int]) -> int | None:
        """The target closest to the initial state (ties: the lowest state number)."""
        dist, _ = self.bfs
        best: tuple[int, int] | None = None
        for s in states:
            if dist[s] >= 0 and (best is None or (dist[s], s) < best):
                best = (dist[s], s)
        return None if best is None else best[1]

    def nearest_transition(self, transitions: Iterable[int]) -> int | None:
        dist, _ = self.bfs
        trans = self.lts.transitions
        best: tuple[int, int] | None = None
        for ti in transitions:
            d = dist[trans[ti].src]
            if d >= 0 and (best is None or (d, ti) < best):
                best = (d, ti)
        return None if best is None else best[1]

    def path_through(self, ti: int) -> list[int]:
        """A shortest path that ends with transition ``ti``."""
        return [*self.path_to(self.lts.transitions[ti].src), ti]

    @cached_property
    def final(self) -> frozenset[int]:
        """States where the root has ended."""
        return frozenset(i for i, s in enumerate(self.lts.states) if s.root.ended)

    @cached_property
    def dead_ends(self) -> frozenset[int]:
        """States without successors: final states, stuck configurations, and (in a partial LTS)
        the unexplored frontier."""
        return frozenset(i for i, row in enumerate(self.lts.out) if not row)

    @cached_property
    def frontier(self) -> frozenset[int]:
        """States that may be unexplored: on a partial LTS, every dead end whose root has not
        ended (a stuck configuration cannot be told from an unexpanded one); empty otherwise."""
        if self.lts.complete:
            return frozenset()
        return frozenset(s for s in self.dead_ends if not self.lts.states[s].root.ended)

    @cached_property
    def can_end(self) -> frozenset[int]:
        """States from which a final state is reachable (backward reachability)."""
        return backward_closure(self.lts, self.final, None)

    @cached_property
    def label_ids(self) -> tuple[dict[Label, int], tuple[int, ...]]:
        """``(index, ids)``: a number per distinct label, and the label number of each transition
        (comparing numbers is much cheaper than comparing :class:`~semantics.lts.Label` s)."""
        index: dict[Label, int] = {}
        ids = tuple(index.setdefault(t.label, len(index)) for t in self.lts.transitions)
        return index, ids

    @cached_property
    def enabled_done(self) -> tuple[frozenset[Label], ...]:
        """Per state, the ``done(x)`` labels of the controller events that can happen there."""
        lts = self.lts
        table: list[set[Label]] = [set() for _ in lts.states]
        for t in lts.transitions:
            if t.world and t.label.kind is LabelKind.DONE:
                table[t.src].add(t.label)
        return tuple(frozenset(row) for row in table)


_CACHE: dict[int, Analysis] = {}


def analysis(lts: Lts) -> Analysis:
    """The (cached) :class:`Analysis` of ``lts``; the cache entry goes when the LTS does."""
    key = id(lts)
    found = _CACHE.get(key)
    if found is not None and found.lts is lts:
        return found
    made = Analysis(lts)
    _CACHE[key] = made
    weakref.finalize(lts, _CACHE.pop, key, None)
    return made


def backward_closure(lts: Lts, seeds: Iterable[int], allowed: TransitionFilter | None) -> frozenset[int]:
    """Every state that reaches a seed through ``allowed`` transitions (``None``: all; seeds included)."""
    seen = set(seeds)
    work = list(seen)
    into, trans = lts.into, lts.transitions
    while work:
        s = work.pop()
        for ti in into[s]:
            if allowed is not None and not allowed(ti):
                continue
            src = trans[ti].src
            if src not in seen:
                seen.add(src)
                work.append(src)
    return frozenset(seen)


def forward_closure(lts: Lts, start: int, allowed: TransitionFilter) -> frozenset[int]:
    seen = {start}
    work = [start]
    out, trans = lts.out, lts.transitions
    while work:
        s = work.pop()
        for ti in out[s]:
            if allowed(ti):
                d = trans[ti].dst
                if d not in seen:
                    seen.add(d)
                    work.append(d)
    return frozenset(seen)


def bfs_path(
    lts: Lts,
    start: int,
    goal: Callable[[int], bool],
    allowed: TransitionFilter,
    *,
    within: frozenset[int] | None = None,
    nonempty: bool = False,
) -> list[int] | None:
    """Shortest path of ``allowed`` transitions (staying ``within`` a state set if given) from
    ``start`` to a state satisfying ``goal``; ``nonempty`` asks for at least one step."""
    if not nonempty and goal(start):
        return []
    parent: dict[int, int] = {}
    seen = {start} if not nonempty else set()
    frontier = deque([start])
    out, trans = lts.out, lts.transitions
    while frontier:
        s = frontier.popleft()
        for ti in out[s]:
            if not allowed(ti):
                continue
            d = trans[ti].dst
            if d in seen or (within is not None and d not in within):
                continue
            seen.add(d)
            parent[d] = ti
            if goal(d):
                path: list[int] = []
                cur = d
                while True:
                    t = parent[cur]
                    path.append(t)
                    cur = trans[t].src
                    if cur == start and (not nonempty or len(path) > 0):
                        break
                return path[::-1]
            frontier.append(d)
    return None


def sccs(
    lts: Lts, allowed: TransitionFilter | None, states: Iterable[int] | None = None
) -> list[frozenset[int]]:
    """The non-trivial strongly connected components of the graph of ``allowed`` transitions
    (``None``: all; restricted to ``states`` if given): those with a cycle (two states or more,
    or a self-loop). Tarjan's algorithm, iterative."""
    n = lts.n_states
    scope = None if states is None else set(states)
    out, trans = lts.out, lts.transitions
    succ: list[list[int]] = [[] for _ in range(n)]
    self_loop = [False] * n
    for s in range(n) if scope is None else scope:
        row = succ[s]
        for ti in out[s]:
            if allowed is None or allowed(ti):
                d = trans[ti].dst
                if scope is None or d in scope:
                    row.append(d)
                    if d == s:
                        self_loop[s] = True
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    stack: list[int] = []
    result: list[frozenset[int]] = []
    counter = 0
    for root in range(n) if scope is None else sorted(scope):
        if index[root] >= 0:
            continue
        work: list[tuple[int, int]] = [(root, 0)]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            v, i = work[-1]
            if i < len(succ[v]):
                work[-1] = (v, i + 1)
                w = succ[v][i]
                if index[w] < 0:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, 0))
                elif on_stack[w]:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                comp: list[int] = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or self_loop[v]:
                    result.append(frozenset(comp))
    return result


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
    trans = lts.transitions
    return {trans[ti].label for s in comp for ti in lts.out[s] if allowed(ti) and trans[ti].dst in comp}


def unfair_obligations(
    lts: Lts, comp: frozenset[int], allowed: TransitionFilter, fair: frozenset[Label]
) -> frozenset[Label]:
    """The fair events enabled in every stable state of ``comp`` that no ``allowed`` transition
    inside ``comp`` takes: empty iff ``comp`` holds a weakly fair cycle."""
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
    trans = lts.transitions
    enabled_somewhere: set[Label] = set()
    for s in comp:
        if lts.states[s].stable:
            enabled_somewhere |= an.enabled_done[s] & fair
    inside: TransitionFilter = lambda ti: allowed(ti) and trans[ti].dst in comp  # noqa: E731
    pending = set(enabled_somewhere)
    cycle: list[int] = []
    cur = entry

    def discharge(states: Sequence[int], taken: Sequence[int]) -> None:
        for s in states:
            if lts.states[s].stable:
                pending.difference_update(pending - an.enabled_done[s])
        for ti in taken:
            pending.discard(trans[ti].label)

    discharge([entry], [])
    while pending:
        # Nearest transition whose label is pending, or a stable state where a pending event is off.
        def good_state(s: int) -> bool:
            return lts.states[s].stable and bool(pending - an.enabled_done[s])

        srcs: dict[int, int] = {}
        for s in sorted(comp):
            for ti in lts.out[s]:
                if inside(ti) and trans[ti].label in pending:
                    srcs.setdefault(s, ti)
        best: list[int] | None = None
        p = bfs_path(lts, cur, srcs.__contains__, inside, within=comp)
        if p is not None:
            end = trans[p[-1]].dst if p else cur
            best = [*p, srcs[end]]
        p2 = bfs_path(lts, cur, good_state, inside, within=comp, nonempty=True)
        if p2 is not None and (best is None or len(p2) < len(best)):
            best = p2
        if best is None:  # cannot happen in a fair component; stop rather than loop
            break
        cycle.extend(best)
        discharge([trans[ti].dst for ti in best], best)
        cur = trans[best[-1]].dst if best else cur
    back = bfs_path(lts, cur, lambda s: s == entry, inside, within=comp, nonempty=not cycle)
    if back is not None:
        cycle.extend(back)
    return cycle


# ------------------------------------------------------------ model helpers
def position(model: Model, pos: int | None) -> Position | None:
    if pos is None:
        return None
    if 0 <= pos < len(model.positions) and model.positions[pos].pos == pos:
        return model.positions[pos]
    for p in model.positions:
        if p.pos == pos:
            return p
    return None


def pos_span(model: Model, pos: int | None) -> Span | None:
    p = position(model, pos)
    return None if p is None else p.span


def steps_of(model: Model, lts: Lts, path: Sequence[int]) -> tuple[WitnessStep, ...]:
    """The witness steps of ``path``; the root's steps point at the root's declaration."""
    out: list[WitnessStep] = []
    root_span = model.instances[lts.root].span if lts.root in model.instances else None
    for ti in path:
        t = lts.transitions[ti]
        span = pos_span(model, t.pos)
        if span is None and t.label.instance == lts.root:
            span = root_span if root_span is not None and root_span != Span.unknown() else None
        out.append(WitnessStep(str(t.label), ti, t.pos, span))
    return tuple(out)


def result(
    model: Model,
    lts: Lts,
    check: CheckName,
    status: Status,
    subject: str,
    message: str,
    witness: Witness | None = None,
    spans: Iterable[Span | None] = (),
    intended: bool = False,
) -> CheckResult:
    """A :class:`CheckResult` with its witness mapped to labels and source spans."""
    path: tuple[int, ...] = () if witness is None else (*witness.path, *witness.cycle)
    cycle_start = None if witness is None or not witness.cycle else len(witness.path)
    uniq: list[Span] = []
    for s in spans:
        if s is not None and s != Span.unknown() and s not in uniq:
            uniq.append(s)
    return CheckResult(
        check=check,
        status=status,
        subject=subject,
        message=message,
        trace=tuple(str(lts.transitions[ti].label) for ti in path),
        steps=steps_of(model, lts, path),
        spans=tuple(uniq),
        intended=intended,
        cycle_start=cycle_start,
    )


def partial_pass(model: Model, lts: Lts, check: CheckName, subject: str, what: str) -> CheckResult:
    """What a check says when it found nothing: ``pass``, or ``warn`` on a partial LTS."""
    if lts.complete:
        return result(model, lts, check, Status.PASS, subject, what)
    return result(model, lts, check, Status.WARN, subject, f"{PARTIAL}: {what} in the explored part")


def controllers_below(model: Model, root: str) -> list[str]:
    return [p for p in model.descendants(root) if model.instances[p].kind is Kind.CONTROLLER]


def leaves(node: TermNode) -> list[Leaf]:
    if isinstance(node, Leaf):
        return [node]
    return [*leaves(node.left), *leaves(node.right)]


def nodes(node: TermNode) -> list[TermNode]:
    """Every node of a term, pre-order."""
    if isinstance(node, Leaf):
        return [node]
    return [node, *nodes(node.left), *nodes(node.right)]


def show_term(node: TermNode, parent: Bin | None = None, right: bool = False) -> str:
    """The text of an elaborated term, parenthesised only where precedence needs it."""
    if isinstance(node, Leaf):
        return node.child + (f"[{', '.join(node.labels)}]" if node.labels else "")
    sep = ", " if node.op is Op.PAR else f" {node.op.value} "
    text = f"{show_term(node.left, node)}{sep}{show_term(node.right, node, True)}"
    if parent is None:
        return text
    mine, theirs = node.op.precedence, parent.op.precedence
    same_side = node.op is parent.op and (right == node.op.right_assoc)
    if mine > theirs or (mine == theirs and same_side):
        return text
    return f"({text})"


def recurrences(node: TermNode | None) -> list[Bin]:
    return [] if node is None else [n for n in nodes(node) if isinstance(n, Bin) and n.op is Op.REC]


def why_running(model: Model, lts: Lts, state: int, path: str) -> str:
    """Why controller ``path``, running in ``state``, does not end there (for messages)."""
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
