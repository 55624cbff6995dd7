"""Distinguishing formulas: the counterexamples of bisimulation inequivalence.

Two states are bisimilar exactly when they satisfy the same formulas of a modal logic
(Hennessy and Milner, "Algebraic laws for nondeterminism and concurrency", JACM 32(1),
1985), so a formula that one satisfies and the other does not is a checkable witness
that they are not. The construction follows the splitter history of partition
refinement (Cleaveland, "On automatically explaining bisimulation inequivalence", CAV
1990; for branching bisimulation Korver, "Computing distinguishing formulas for
branching bisimulation", CAV 1991): when two states first land in different blocks,
their signatures differ in one entry ``(a, B)``, and ``⟨a⟩χ(B)`` — with ``χ(B)`` the
characteristic formula of block ``B`` one round earlier — tells them apart.

The logic (``s`` a state):

* ``true``; ``!φ``; ``φ && ψ``;
* :class:`Dia` ``<a>φ`` (strong): ``s -a-> s'`` with ``s' ⊨ φ``;
* :class:`BDia` ``(ψ)<<a>>φ`` (branching, De Nicola and Vaandrager, "Three logics for
  branching bisimulation", JACM 42(2), 1995): ``s = s0 -τ-> … -τ-> sn`` with every
  ``si ⊨ ψ``, then ``sn -a-> s' ⊨ φ``; for ``a = τ`` also ``sn ⊨ φ`` itself;
* :class:`Div` ``(ψ)<<diverge>>``: an infinite τ-path through states satisfying ``ψ``.

Formulas are only a means: :func:`distinguishes` re-checks every witness on both LTSs,
and :func:`simplify` shrinks it greedily while it still distinguishes them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from dcaverify.bisim.generic import TAU, GenericLts


@dataclass(frozen=True)
class Tru:
    pass


@dataclass(frozen=True)
class Neg:
    f: Formula


@dataclass(frozen=True)
class Conj:
    fs: tuple[Formula, ...]


@dataclass(frozen=True)
class Dia:
    label: str
    post: Formula


@dataclass(frozen=True)
class BDia:
    pre: Formula
    label: str
    post: Formula


@dataclass(frozen=True)
class Div:
    pre: Formula


Formula = Tru | Neg | Conj | Dia | BDia | Div
TRUE = Tru()


def conj(fs: list[Formula]) -> Formula:
    """``&&`` of ``fs`` without ``true`` conjuncts and duplicates."""
    flat: list[Formula] = []
    for f in fs:
        parts = f.fs if isinstance(f, Conj) else (f,)
        for p in parts:
            if not isinstance(p, Tru) and p not in flat:
                flat.append(p)
    if not flat:
        return TRUE
    if len(flat) == 1:
        return flat[0]
    return Conj(tuple(flat))


# ------------------------------------------------------------------ semantics
class Checker:
    """Model checks formulas on one LTS (results memoised per formula)."""

    def __init__(self, lts: GenericLts) -> None:
        self.lts = lts
        self._tau_pred: list[list[int]] = [[] for _ in range(lts.n_states)]
        for s, a, t in lts.transitions:
            if a == TAU:
                self._tau_pred[t].append(s)
        self._memo: dict[Formula, frozenset[int]] = {}

    def holds(self, f: Formula, state: int | None = None) -> bool:
        return (self.lts.initial if state is None else state) in self.sat(f)

    def sat(self, f: Formula) -> frozenset[int]:
        got = self._memo.get(f)
        if got is None:
            got = self._sat(f)
            self._memo[f] = got
        return got

    def _sat(self, f: Formula) -> frozenset[int]:
        out = self.lts.out
        everything = frozenset(range(self.lts.n_states))
        if isinstance(f, Tru):
            return everything
        if isinstance(f, Neg):
            return everything - self.sat(f.f)
        if isinstance(f, Conj):
            acc = everything
            for g in f.fs:
                acc = acc & self.sat(g)
            return acc
        if isinstance(f, Dia):
            post = self.sat(f.post)
            return frozenset(s for s in everything if any(a == f.label and t in post for a, t in out[s]))
        if isinstance(f, BDia):
            pre, post = self.sat(f.pre), self.sat(f.post)
            seed = [
                s
                for s in pre
                if (f.label == TAU and s in post) or any(a == f.label and t in post for a, t in out[s])
            ]
            return self._backward_within(seed, pre)
        if isinstance(f, Div):
            alive = set(self.sat(f.pre))
            changed = True
            while changed:  # greatest fixpoint: keep states with a τ-step staying inside
                changed = False
                for s in list(alive):
                    if not any(a == TAU and t in alive for a, t in out[s]):
                        alive.discard(s)
                        changed = True
            return frozenset(alive)
        raise TypeError(f"not a formula: {f!r}")

    def _backward_within(self, seed: list[int], inside: frozenset[int]) -> frozenset[int]:
        result = set(seed)
        stack = list(seed)
        while stack:
            t = stack.pop()
            for s in self._tau_pred[t]:
                if s in inside and s not in result:
                    result.add(s)
                    stack.append(s)
        return frozenset(result)


def distinguishes(f: Formula, a: Checker, b: Checker) -> bool:
    """True when ``a``'s initial state satisfies ``f`` and ``b``'s does not."""
    return a.holds(f) and not b.holds(f)


# ------------------------------------------------------------------ shrinking
def _children(f: Formula) -> list[Formula]:
    if isinstance(f, Neg):
        return [f.f]
    if isinstance(f, Conj):
        return list(f.fs)
    if isinstance(f, Dia):
        return [f.post]
    if isinstance(f, BDia):
        return [f.pre, f.post]
    if isinstance(f, Div):
        return [f.pre]
    return []


def _rebuild(f: Formula, kids: list[Formula]) -> Formula:
    if isinstance(f, Neg):
        return Neg(kids[0])
    if isinstance(f, Conj):
        return conj(kids)
    if isinstance(f, Dia):
        return Dia(f.label, kids[0])
    if isinstance(f, BDia):
        return BDia(kids[0], f.label, kids[1])
    if isinstance(f, Div):
        return Div(kids[0])
    return f


def _candidates(f: Formula) -> Iterator[Formula]:
    """Smaller formulas to try in place of ``f``: ``true``, each conjunct dropped, then the
    same recursively inside each child."""
    if not isinstance(f, Tru):
        yield TRUE
    if isinstance(f, Conj):
        for i in range(len(f.fs)):
            yield conj([g for j, g in enumerate(f.fs) if j != i])
    kids = _children(f)
    for i, k in enumerate(kids):
        for smaller in _candidates(k):
            yield _rebuild(f, [smaller if j == i else g for j, g in enumerate(kids)])


def size(f: Formula, cap: int = 10**6) -> int:
    """Number of nodes of ``f`` as a tree (stops counting at ``cap``)."""
    total = 0
    stack = [f]
    while stack and total < cap:
        g = stack.pop()
        total += 1
        stack.extend(_children(g))
    return total


def simplify(f: Formula, keep: Callable[[Formula], bool], budget: int = 400) -> Formula:
    """Greedily replace sub-formulas by smaller ones while ``keep`` still holds (at most
    ``budget`` checks). ``keep(f)`` must hold on entry."""
    if size(f, cap=5000) >= 5000:
        return f
    checks = 0
    improved = True
    while improved and checks < budget:
        improved = False
        for g in _candidates(f):
            checks += 1
            if keep(g):
                f = g
                improved = True
                break
            if checks >= budget:
                break
    return f


# ------------------------------------------------------------------ printing
def show(f: Formula, max_len: int = 2000) -> str:
    """Concrete syntax of ``f`` (see the module docstring), cut at ``max_len`` characters."""
    text = _show(f)
    return text if len(text) <= max_len else text[: max_len - 3] + "..."


def _show(f: Formula) -> str:
    if isinstance(f, Tru):
        return "true"
    if isinstance(f, Neg):
        inner = _show(f.f)
        return f"!{inner}" if not isinstance(f.f, Conj) else f"!({inner})"
    if isinstance(f, Conj):
        return " && ".join(_atom(g) for g in f.fs)
    if isinstance(f, Dia):
        return f"<{f.label}>{_atom(f.post)}"
    if isinstance(f, BDia):
        pre = "" if isinstance(f.pre, Tru) else f"({_show(f.pre)})"
        return f"{pre}<<{f.label}>>{_atom(f.post)}"
    if isinstance(f, Div):
        pre = "" if isinstance(f.pre, Tru) else f"({_show(f.pre)})"
        return f"{pre}<<diverge>>"
    raise TypeError(f"not a formula: {f!r}")


def _atom(f: Formula) -> str:
    return f"({_show(f)})" if isinstance(f, Conj) else _show(f)


def leading_trace(f: Formula) -> list[str]:
    """The labels of the first chain of diamonds in ``f`` that the satisfying side can
    actually do (it stops at a negation): the run the formula talks about."""
    out: list[str] = []
    g: Formula | None = f
    while g is not None:
        if isinstance(g, Dia | BDia):
            out.append(g.label)
            g = g.post
        elif isinstance(g, Conj):
            g = next((h for h in g.fs if isinstance(h, Dia | BDia | Conj)), None)
        else:
            g = None
    return out
