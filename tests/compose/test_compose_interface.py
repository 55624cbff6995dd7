"""Minimisation at an operand's interface: hiding everything but its top events and its
end, modulo divergence-preserving branching bisimulation, shrinks the operand's LTS and
keeps what the checks above it read off (can it end ✓ / ✗, get stuck, diverge)."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings

from dcaverify.compose.engine import _components
from dcaverify.compose.interface import interface
from dcaverify.compose.local import Local
from dcaverify.compose.structure import Decomposition, decompose
from dcaverify.graph.scc import sccs
from tests.compose.compose_support import specs
from tests.compose.test_compose_nested import fleet
from tests.verifier.verifier_support import load


def _facts(local: Local, top: frozenset[str]) -> tuple[bool, bool, bool, bool]:
    """The same facts, read off the local LTS itself."""
    lts, root = local.lts, local.chain[0]
    reach = {s for s in range(lts.n_states) if local.an.bfs[0][s] >= 0}
    labels = {str(t.label) for t in lts.transitions if t.src in reach}
    stuck = any(not lts.out[s] and not lts.states[s].root.ended for s in reach)
    visible = {f"done({root})", f"fail({root})"} | {
        f"{k}({x})" for x in top for k in ("start", "done", "fail", "stop")
    }
    hidden = [t for t in lts.transitions if str(t.label) not in visible]
    diverges = False
    for comp in sccs(lts, None):
        if comp & reach and any(t.src in comp and t.dst in comp for t in hidden):
            diverges = True
    return f"done({root})" in labels, f"fail({root})" in labels, stuck, diverges


def _check(text: str) -> tuple[int, int]:
    model = load(text)
    dec = decompose(model, "main")
    if not isinstance(dec, Decomposition):
        return 0, 0
    got = _components(model, dec, 20_000)
    if not isinstance(got, tuple):
        return 0, 0
    comps, _ = got
    before = after = 0
    seen: set[int] = set()
    for c, op in zip(comps, dec.operands, strict=True):
        if id(c.local) in seen or c.ren.paths:
            continue
        seen.add(id(c.local))
        top = frozenset((*op.children, *op.nest))
        itf = interface(c.local, top)
        want = _facts(c.local, top)
        assert (itf.can_end(True), itf.can_end(False), itf.stuck, itf.diverges) == want, text
        before, after = before + itf.hidden_states, after + itf.lts.n_states
    return before, after


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_the_interface_keeps_what_the_checks_above_read(text: str) -> None:
    before, after = _check(text)
    assert after <= before


def test_the_interface_of_a_branch_is_smaller_than_the_branch() -> None:
    before, after = _check(fleet(2, 3))
    # `find : place` inside a robot: its inner starts and ends are hidden, the rest merges
    assert 0 < after < before
