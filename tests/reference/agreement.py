"""Agreement of ``semantics.explore`` with the reference interpreter, the property every
reference cross-check uses.

Both LTSs are deterministic (a stable state offers each controller event at most once;
a chain state has one successor), so strong bisimilarity is checked twice: with the
project's partition refinement (``dcaverify.minimise.equivalent``, which also explains a
difference), and independently by :func:`deterministic_bisimilar`, a plain walk of the
synchronous product that shares no code with ``dcaverify.bisim`` — so a bug there
cannot hide a disagreement here.
"""

from __future__ import annotations

from collections import deque

from dcaverify.bisim.generic import GenericLts, from_lts
from dcaverify.minimise import Equivalence, equivalent
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.model import Model
from tests.reference.reference_semantics import Policy, Reference

MAX_STATES = 50_000


def _table(lts: GenericLts, name: str) -> list[dict[str, int]]:
    out: list[dict[str, int]] = [{} for _ in range(lts.n_states)]
    for s, a, t in lts.transitions:
        if a in out[s]:
            raise ValueError(f"{name} is not deterministic: state {s} has two {a} transitions")
        out[s][a] = t
    return out


def deterministic_bisimilar(a: GenericLts, b: GenericLts) -> list[str] | None:
    """``None`` when the initial states of two deterministic LTSs are strongly bisimilar;
    otherwise a shortest trace after which one side can do the last label and the other
    cannot. (For deterministic LTSs, bisimilarity is trace equivalence: every pair of
    states the product reaches offers the same labels.)"""
    ta, tb = _table(a, "the first LTS"), _table(b, "the second LTS")
    start = (a.initial, b.initial)
    parent: dict[tuple[int, int], tuple[tuple[int, int], str] | None] = {start: None}
    todo = deque([start])
    while todo:
        pair = todo.popleft()
        x, y = pair
        for label in sorted(ta[x].keys() ^ tb[y].keys()):
            trace = [label]
            cur: tuple[int, int] | None = pair
            while cur is not None and parent[cur] is not None:
                prev, lab = parent[cur]  # type: ignore[misc]
                trace.append(lab)
                cur = prev
            return trace[::-1]
        for label in sorted(ta[x]):
            nxt = (ta[x][label], tb[y][label])
            if nxt not in parent:
                parent[nxt] = (pair, label)
                todo.append(nxt)
    return None


def disagreement(model: Model, root: str | None = None, policy: Policy = Policy.SHARED) -> str | None:
    """``None`` when the explorer's LTS of ``model`` and the reference's (under ``policy``)
    are strongly bisimilar; otherwise what differs, in words."""
    ours = explore(model, root, max_states=MAX_STATES)
    if not ours.complete:
        return f"the explorer stopped at {MAX_STATES} states"
    ref = Reference(model, root, policy).lts(max_states=MAX_STATES)
    mine = from_lts(ours)
    r = equivalent(ref, mine, Equivalence.STRONG, names=("the reference", "semantics.explore"))
    trace = deterministic_bisimilar(ref, mine)
    if r.equivalent != (trace is None):
        return f"the two bisimilarity checks disagree: refinement {r.equivalent}, product walk {trace}"
    if r.equivalent:
        return None
    return f"not strongly bisimilar: trace {r.trace}\n  {r.explanation}"


def assert_agrees(text: str, policy: Policy = Policy.SHARED) -> None:
    """The property of the reference cross-checks: for every root of the spec ``text``,
    the explorer agrees with the reference (strong bisimilarity)."""
    result = load_text(text)
    assert result.model is not None, [d.message for d in result.diagnostics]
    for root in result.model.roots:
        problem = disagreement(result.model, root, policy)
        assert problem is None, f"\n{text}\n{root}: {problem}"
