"""Model checking the logic of :mod:`semantics.formula.syntax` on an :class:`~semantics.lts.Lts`.

:class:`ModelChecker` computes the set of states that satisfy a state formula by
structural recursion; fixpoints by Kleene iteration from ``∅`` (``mu``) or all states
(``nu``) until stable, which is exact on a finite LTS. Nested fixpoints are recomputed
from scratch each time an enclosing one changes (Emerson–Lei without the warm start),
so any monotone formula is evaluated correctly; alternation-free ones, the intended
use, cost one iteration sequence per fixpoint and outer iteration.

Modalities over regular formulas are evaluated on sets, never by expanding the formula:
``<a>S`` is the preimage of S under the transitions whose label satisfies a;
``<R.S>T = <R><S>T``, ``<R|S>T = <R>T ∪ <S>T``, ``<R*>T`` is the least set containing
T and closed under ``<R>`` (a backward search when R is an action), ``<R+>T = <R><R*>T``;
``[R]T`` is the complement of ``<R>`` of the complement.

Instance patterns must be absolute here (``main.a``, ``main.*``);
:mod:`dcaverify.logic.patterns` resolves the relative paths of a spec's properties.

:func:`counterexample` explains why a formula fails in a state, as a path of transitions:
for ``[R] f`` the shortest R-path to a state where f fails (a breadth-first search in the
product of the LTS with R's automaton), then why f fails there; for ``f && g`` the failing
conjunct; for ``nu X. f`` the approximant in which the state drops out (so the unfolding
terminates); for ``mu X. f`` the body, read with X as the fixpoint, until the descent comes
back to X in a state it has met: that closes a lasso, an infinite run on which the least
fixpoint never holds (as for ``mu X. <true>true && [!a]X``: a run that never does a).
For ``f || g`` it goes on in the side with modalities when the other is decided by the
state alone; failures of ``<R>`` (and of a disjunction of two modal formulas) are not shown
by one path, so the explanation stops there.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

from semantics.formula import syntax as s
from semantics.lts import Label, LabelKind, Lts

__all__ = ["ModelChecker", "counterexample", "counterexample_run", "glob_regex", "matches", "nnf"]

Env = Mapping[str, frozenset[int]]


@lru_cache(maxsize=4096)
def glob_regex(pattern: str) -> re.Pattern[str]:
    """The regular expression of an instance pattern: ``*`` matches any characters."""
    return re.compile("".join(".*" if ch == "*" else re.escape(ch) for ch in pattern))


def matches(a: s.Action, label: Label) -> bool:
    """Whether ``label`` satisfies the action formula ``a``."""
    if isinstance(a, s.ATrue):
        return True
    if isinstance(a, s.AFalse):
        return False
    if isinstance(a, s.ATau):
        return label.kind is LabelKind.TAU
    if isinstance(a, s.ALabel):
        return (
            label.kind is not LabelKind.TAU
            and label.kind.value == a.kind
            and glob_regex(a.pattern).fullmatch(label.instance) is not None
        )
    if isinstance(a, s.ANot):
        return not matches(a.operand, label)
    if isinstance(a, s.AAnd):
        return matches(a.left, label) and matches(a.right, label)
    return matches(a.left, label) or matches(a.right, label)


class ModelChecker:
    """Evaluates formulas on one LTS; caches per action formula (mutable, kept apart from the LTS)."""

    def __init__(self, lts: Lts) -> None:
        self.lts = lts
        self.all = frozenset(range(lts.n_states))
        self._by_action: dict[s.Action, tuple[int, ...]] = {}
        self._pre: dict[s.Action, dict[int, list[int]]] = {}
        index: dict[Label, int] = {}
        self._ids = tuple(index.setdefault(t.label, len(index)) for t in lts.transitions)
        self._index = index
        self._labels = sorted(index, key=str)

    # ------------------------------------------------------------ actions
    def transitions_of(self, a: s.Action) -> tuple[int, ...]:
        """Indices of the transitions whose label satisfies ``a``."""
        found = self._by_action.get(a)
        if found is None:
            ok = {self._index[lab] for lab in self._labels if matches(a, lab)}
            found = tuple(i for i, lid in enumerate(self._ids) if lid in ok)
            self._by_action[a] = found
        return found

    def _preimage_table(self, a: s.Action) -> dict[int, list[int]]:
        table = self._pre.get(a)
        if table is None:
            table = {}
            for ti in self.transitions_of(a):
                t = self.lts.transitions[ti]
                table.setdefault(t.dst, []).append(t.src)
            self._pre[a] = table
        return table

    # ------------------------------------------------------------ modalities on sets
    def diamond(self, r: s.Regex, target: frozenset[int]) -> frozenset[int]:
        """States with an R-path into ``target``."""
        if isinstance(r, s.RAct):
            trans = self.lts.transitions
            return frozenset(trans[ti].src for ti in self.transitions_of(r.action) if trans[ti].dst in target)
        if isinstance(r, s.RSeq):
            return self.diamond(r.left, self.diamond(r.right, target))
        if isinstance(r, s.RAlt):
            return self.diamond(r.left, target) | self.diamond(r.right, target)
        if isinstance(r, s.RPlus):
            return self.diamond(r.operand, self.diamond(s.RStar(r.operand), target))
        return self._star(r.operand, target)

    def _star(self, r: s.Regex, target: frozenset[int]) -> frozenset[int]:
        if isinstance(r, s.RAct):
            pre = self._preimage_table(r.action)
            seen = set(target)
            work = list(target)
            while work:
                x = work.pop()
                for y in pre.get(x, ()):
                    if y not in seen:
                        seen.add(y)
                        work.append(y)
            return frozenset(seen)
        cur = target
        while True:
            nxt = cur | self.diamond(r, cur)
            if nxt == cur:
                return cur
            cur = nxt

    def box(self, r: s.Regex, target: frozenset[int]) -> frozenset[int]:
        """States all of whose R-paths end in ``target``."""
        return self.all - self.diamond(r, self.all - target)

    # ------------------------------------------------------------ state formulas
    def sat(self, f: s.Formula, env: Env | None = None) -> frozenset[int]:
        """The states that satisfy ``f`` (free variables are read from ``env``)."""
        e: Env = env or {}
        if isinstance(f, s.FTrue):
            return self.all
        if isinstance(f, s.FFalse):
            return frozenset()
        if isinstance(f, s.FStable):
            return frozenset(i for i, st in enumerate(self.lts.states) if st.stable)
        if isinstance(f, s.FFinal):
            return frozenset(i for i, st in enumerate(self.lts.states) if st.root.ended)
        if isinstance(f, s.FRunning):
            return self._running(f.pattern)
        if isinstance(f, s.FVar):
            return e[f.name]
        if isinstance(f, s.FNot):
            return self.all - self.sat(f.operand, e)
        if isinstance(f, s.FAnd):
            return self.sat(f.left, e) & self.sat(f.right, e)
        if isinstance(f, s.FOr):
            return self.sat(f.left, e) | self.sat(f.right, e)
        if isinstance(f, s.FImplies):
            return (self.all - self.sat(f.left, e)) | self.sat(f.right, e)
        if isinstance(f, s.FBox):
            return self.box(f.regex, self.sat(f.operand, e))
        if isinstance(f, s.FDiamond):
            return self.diamond(f.regex, self.sat(f.operand, e))
        return self.fixpoint(f, e)[-1]

    def fixpoint(self, f: s.FMu | s.FNu, env: Env) -> list[frozenset[int]]:
        """The approximants of ``f``, from ``∅`` / all states to the fixpoint (the last one)."""
        cur = frozenset() if isinstance(f, s.FMu) else self.all
        chain = [cur]
        while True:
            nxt = self.sat(f.body, {**env, f.var: cur})
            if nxt == cur:
                return chain
            chain.append(nxt)
            cur = nxt

    def _running(self, pattern: str) -> frozenset[int]:
        if "*" not in pattern:
            return frozenset(i for i, st in enumerate(self.lts.states) if pattern in st.running)
        rx = glob_regex(pattern)
        return frozenset(
            i for i, st in enumerate(self.lts.states) if any(rx.fullmatch(p) for p in st.running)
        )

    def holds(self, f: s.Formula) -> bool:
        """Whether ``f`` holds in the initial state."""
        return self.lts.initial in self.sat(f)


# ------------------------------------------------------------ negation normal form
def nnf(f: s.Formula, negated: bool = False) -> s.Formula:
    """``f`` (or ``!f``) with negations on state predicates only. Fixpoint variables are
    positive (checked by the parser), so ``!mu X. f(X)`` becomes ``nu X. !f(!X)`` and every
    occurrence of X stays as it is."""
    if isinstance(f, s.FNot):
        return nnf(f.operand, not negated)
    if isinstance(f, s.FImplies):
        return nnf(s.FOr(s.FNot(f.left), f.right, f.span), negated)
    if isinstance(f, s.FAnd):
        a, b = nnf(f.left, negated), nnf(f.right, negated)
        return s.FOr(a, b, f.span) if negated else s.FAnd(a, b, f.span)
    if isinstance(f, s.FOr):
        a, b = nnf(f.left, negated), nnf(f.right, negated)
        return s.FAnd(a, b, f.span) if negated else s.FOr(a, b, f.span)
    if isinstance(f, s.FBox):
        g = nnf(f.operand, negated)
        return s.FDiamond(f.regex, g, f.span) if negated else s.FBox(f.regex, g, f.span)
    if isinstance(f, s.FDiamond):
        g = nnf(f.operand, negated)
        return s.FBox(f.regex, g, f.span) if negated else s.FDiamond(f.regex, g, f.span)
    if isinstance(f, s.FMu):
        g = nnf(f.body, negated)
        return s.FNu(f.var, g, f.span) if negated else s.FMu(f.var, g, f.span)
    if isinstance(f, s.FNu):
        g = nnf(f.body, negated)
        return s.FMu(f.var, g, f.span) if negated else s.FNu(f.var, g, f.span)
    if isinstance(f, s.FVar):
        return f
    if isinstance(f, s.FTrue):
        return s.FFalse(f.span) if negated else f
    if isinstance(f, s.FFalse):
        return s.FTrue(f.span) if negated else f
    return s.FNot(f, f.span) if negated else f


# ------------------------------------------------------------ counterexamples
@dataclass(frozen=True)
class _Nfa:
    start: int
    accept: int
    eps: tuple[tuple[int, ...], ...]
    steps: tuple[tuple[tuple[s.Action, int], ...], ...]


def _nfa(r: s.Regex) -> _Nfa:
    eps: list[list[int]] = []
    steps: list[list[tuple[s.Action, int]]] = []

    def new() -> int:
        eps.append([])
        steps.append([])
        return len(eps) - 1

    def build(x: s.Regex) -> tuple[int, int]:
        if isinstance(x, s.RAct):
            a, b = new(), new()
            steps[a].append((x.action, b))
            return a, b
        if isinstance(x, s.RSeq):
            a1, b1 = build(x.left)
            a2, b2 = build(x.right)
            eps[b1].append(a2)
            return a1, b2
        if isinstance(x, s.RAlt):
            a, b = new(), new()
            for part in (x.left, x.right):
                p, q = build(part)
                eps[a].append(p)
                eps[q].append(b)
            return a, b
        a, b = new(), new()
        p, q = build(x.operand)
        eps[a].append(p)
        eps[q].append(b)
        eps[q].append(p)
        if isinstance(x, s.RStar):
            eps[a].append(b)
        return a, b

    a, b = build(r)
    return _Nfa(a, b, tuple(tuple(e) for e in eps), tuple(tuple(st) for st in steps))


def _closure(nfa: _Nfa, qs: set[int]) -> frozenset[int]:
    seen = set(qs)
    work = list(qs)
    while work:
        q = work.pop()
        for p in nfa.eps[q]:
            if p not in seen:
                seen.add(p)
                work.append(p)
    return frozenset(seen)


def _box_path(mc: ModelChecker, r: s.Regex, start: int, bad: frozenset[int]) -> list[int] | None:
    """Shortest R-path from ``start`` to a state in ``bad`` (product with R's automaton)."""
    nfa = _nfa(r)
    lts = mc.lts
    init = (start, _closure(nfa, {nfa.start}))
    parent: dict[tuple[int, frozenset[int]], tuple[tuple[int, frozenset[int]], int] | None] = {init: None}
    frontier = deque([init])
    while frontier:
        node = frontier.popleft()
        st, qs = node
        if nfa.accept in qs and st in bad:
            path: list[int] = []
            cur: tuple[int, frozenset[int]] = node
            while parent[cur] is not None:
                prev, ti = parent[cur]  # type: ignore[misc]
                path.append(ti)
                cur = prev
            return path[::-1]
        for ti in lts.out[st]:
            t = lts.transitions[ti]
            nxt = {q2 for q in qs for a, q2 in nfa.steps[q] if matches(a, t.label)}
            if not nxt:
                continue
            key = (t.dst, _closure(nfa, nxt))
            if key not in parent:
                parent[key] = (node, ti)
                frontier.append(key)
    return None


def counterexample(mc: ModelChecker, f: s.Formula, state: int | None = None) -> list[int]:
    """Transitions from ``state`` (default: the initial state) that show why ``f`` fails there
    (see the module docstring); ``[]`` if ``f`` holds or no finite path shows it. For a lasso
    (:func:`counterexample_run`), the path includes its cycle once."""
    return counterexample_run(mc, f, state)[0]


def counterexample_run(
    mc: ModelChecker, f: s.Formula, state: int | None = None
) -> tuple[list[int], int | None]:
    """``(path, cycle_start)``: why ``f`` fails at ``state``; ``cycle_start`` is the index in
    ``path`` where a cycle begins that repeats for ever (a least fixpoint that regenerates
    itself on an infinite run), or ``None`` for a finite witness."""
    g = nnf(f)
    st = mc.lts.initial if state is None else state
    if st in mc.sat(g):
        return [], None
    ex = _Explainer(mc)
    ex.explain(g, st, {}, {}, {})
    return ex.trail, ex.cycle_start


_MAX_DEPTH = 10_000

_Nus = dict[str, tuple[s.FNu, list[frozenset[int]], dict[str, frozenset[int]]]]
_Mus = dict[str, tuple[s.FMu, dict[str, frozenset[int]]]]


def _propositional(f: s.Formula) -> bool:
    """No modality, fixpoint or variable in ``f``: its truth is decided by the state alone."""
    if isinstance(f, (s.FBox, s.FDiamond, s.FMu, s.FNu, s.FVar)):
        return False
    if isinstance(f, s.FNot):
        return _propositional(f.operand)
    if isinstance(f, (s.FAnd, s.FOr, s.FImplies)):
        return _propositional(f.left) and _propositional(f.right)
    return True


class _Explainer:
    """Builds a counterexample by descending the NNF formula; the trail is explicit state."""

    def __init__(self, mc: ModelChecker) -> None:
        self.mc = mc
        self.trail: list[int] = []
        self.cycle_start: int | None = None
        self.seen: dict[tuple[str, int], int] = {}
        self.depth = 0

    def explain(self, f: s.Formula, st: int, env: dict[str, frozenset[int]], nus: _Nus, mus: _Mus) -> None:
        mc = self.mc
        self.depth += 1
        if self.depth > _MAX_DEPTH or self.cycle_start is not None:
            return
        if isinstance(f, s.FAnd):
            left_ok = st in mc.sat(f.left, env)
            self.explain(f.right if left_ok else f.left, st, env, nus, mus)
        elif isinstance(f, s.FOr):
            # Both sides fail here; a side without modalities or variables fails on the spot,
            # so the explanation goes on in the other one, if only one has them.
            lp, rp = _propositional(f.left), _propositional(f.right)
            if lp != rp:
                self.explain(f.right if lp else f.left, st, env, nus, mus)
        elif isinstance(f, s.FBox):
            bad = mc.all - mc.sat(f.operand, env)
            path = _box_path(mc, f.regex, st, bad)
            if path is None:
                return
            self.trail.extend(path)
            end = mc.lts.transitions[path[-1]].dst if path else st
            self.explain(f.operand, end, env, nus, mus)
        elif isinstance(f, s.FNu):
            self._unfold(f, mc.fixpoint(f, env), dict(env), st, nus, mus)
        elif isinstance(f, s.FVar) and f.name in nus:
            fix, approx, outer = nus[f.name]
            self._unfold(fix, approx, outer, st, nus, mus)
        elif isinstance(f, s.FMu):
            self._regenerate(f, dict(env), st, nus, mus)
        elif isinstance(f, s.FVar) and f.name in mus:
            mu_fix, mu_outer = mus[f.name]
            self._regenerate(mu_fix, mu_outer, st, nus, mus)

    def _unfold(
        self,
        fix: s.FNu,
        approx: list[frozenset[int]],
        outer: dict[str, frozenset[int]],
        st: int,
        nus: _Nus,
        mus: _Mus,
    ) -> None:
        # The least k with st outside approximant k; st fails the body with X read as approximant k-1,
        # and k decreases at every return to X, so the unfolding ends.
        k = next((i for i, a in enumerate(approx) if st not in a), None)
        if k is None or k == 0:
            return
        inner_env = {**outer, fix.var: approx[k - 1]}
        inner_mus = {v: m for v, m in mus.items() if v != fix.var}  # the inner binding wins
        self.explain(fix.body, st, inner_env, {**nus, fix.var: (fix, approx[:k], outer)}, inner_mus)

    def _regenerate(
        self, fix: s.FMu, outer: dict[str, frozenset[int]], st: int, nus: _Nus, mus: _Mus
    ) -> None:
        # A least fixpoint fails where its body fails with X read as the fixpoint itself; coming
        # back to X in a state already met closes an infinite run on which it never holds.
        key = (fix.var, st)
        if key in self.seen:
            self.cycle_start = self.seen[key]
            return
        self.seen[key] = len(self.trail)
        value = self.mc.sat(fix, outer)
        inner_nus = {v: n for v, n in nus.items() if v != fix.var}  # the inner binding wins
        self.explain(fix.body, st, {**outer, fix.var: value}, inner_nus, {**mus, fix.var: (fix, outer)})
