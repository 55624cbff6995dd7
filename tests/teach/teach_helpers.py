"""What the teaching tests share: hand-made LTSs, running ``dca`` commands, and a brute-force
reading of traces, failures and divergences to check the refinement checker against."""

from __future__ import annotations

import contextlib
import io
from itertools import product

from dcacli.main import dca_main
from dcaverify.bisim.generic import TAU, GenericLts
from semantics.lts import Label, Lts, RootStatus, StateInfo, Transition


def lts(*transitions: tuple[int, str, int], initial: int = 0, n: int | None = None) -> GenericLts:
    top = max([initial, *(max(s, t) for s, _a, t in transitions)])
    return GenericLts(initial, n if n is not None else top + 1, tuple(transitions))


def dca(*argv: str) -> tuple[int, str, str]:
    """``dca ARGV``: exit code, stdout, stderr (usage errors return their code)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = dca_main(list(argv))
        except SystemExit as e:
            code = int(e.code or 0)
    return code, out.getvalue(), err.getvalue()


def as_spec_lts(g: GenericLts) -> Lts:
    """A generic LTS whose labels are §3 labels as an :class:`Lts`, for the μ-calculus checker."""
    info = StateInfo(stable=True, root=RootStatus.RUNNING)
    return Lts(
        root="main",
        initial=g.initial,
        states=(info,) * g.n_states,
        transitions=tuple(Transition(s, Label.parse(a), t) for s, a, t in g.transitions),
    )


# ------------------------------------------------------------------ brute force
def _closure(g: GenericLts, states: set[int]) -> set[int]:
    seen, stack = set(states), list(states)
    while stack:
        for a, t in g.out[stack.pop()]:
            if a == TAU and t not in seen:
                seen.add(t)
                stack.append(t)
    return seen


def after(g: GenericLts, trace: tuple[str, ...]) -> set[int]:
    cur = _closure(g, {g.initial})
    for a in trace:
        cur = _closure(g, {t for s in cur for b, t in g.out[s] if b == a})
    return cur


def diverges(g: GenericLts, s: int) -> bool:
    """An infinite τ-path from ``s``: a τ-reachable state on a τ-cycle (by search)."""
    for r in _closure(g, {s}):
        if r in _closure(g, {t for b, t in g.out[r] if b == TAU}):
            return True
    return False


def traces(g: GenericLts, alphabet: list[str], k: int) -> set[tuple[str, ...]]:
    return {tr for n in range(k + 1) for tr in product(alphabet, repeat=n) if after(g, tr)}


def failures(g: GenericLts, alphabet: list[str], k: int) -> set[tuple[tuple[str, ...], frozenset[str]]]:
    """Stable failures with traces up to length ``k`` and maximal refusals of stable states."""
    out = set()
    for tr in traces(g, alphabet, k):
        for s in after(g, tr):
            if not any(a == TAU for a, _t in g.out[s]):
                out.add((tr, frozenset(alphabet) - {a for a, _t in g.out[s]}))
    return out
