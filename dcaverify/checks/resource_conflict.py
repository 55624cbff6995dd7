"""Resource conflict (``docs/language.md`` §4.6): two running controllers whose
types ``use`` the same exclusive resource, in some reachable state.

Every state counts, the states inside a reaction chain included: a chain is the order in
which a supervisor issues its commands, so ``start(b)`` before ``stop(a)`` overlaps the two
even if the chain takes no time. One ``fail`` per resource and pair of controllers, with
the shortest trace to the first state where both run.
"""

from __future__ import annotations

from itertools import combinations

from dcaverify.checks.outcome import more_may_exist, partial_pass, result
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness
from semantics.lts import Lts
from semantics.model import Kind, Model
from semantics.span import Span

__all__ = ["check_resource_conflict"]


def check_resource_conflict(model: Model, lts: Lts) -> list[CheckResult]:
    """Pairs of running controllers that use the same resource; see the module docstring."""
    users: dict[str, set[str]] = {}
    for c in model.descendants(lts.root):
        if model.instances[c].kind is not Kind.CONTROLLER:
            continue
        for r in model.controller_type_of(c).uses:
            users.setdefault(r, set()).add(c)
    shared = {r: frozenset(u) for r, u in users.items() if len(u) > 1}
    if not shared:
        return [
            partial_pass(
                model,
                lts,
                CheckName.RESOURCE_CONFLICT,
                lts.root,
                "no resource is used by two controllers at once",
            )
        ]
    an = analysis(lts)
    dist, _ = an.bfs
    first: dict[tuple[str, str, str], int] = {}
    for s, info in enumerate(lts.states):
        if dist[s] < 0:
            continue
        for r, u in shared.items():
            both = u & info.running
            if len(both) < 2:
                continue
            for a, b in combinations(sorted(both), 2):
                key = (r, a, b)
                old = first.get(key)
                if old is None or (dist[s], s) < (dist[old], old):
                    first[key] = s
    if not first:
        return [
            partial_pass(
                model,
                lts,
                CheckName.RESOURCE_CONFLICT,
                lts.root,
                "no resource is used by two controllers at once",
            )
        ]
    results: list[CheckResult] = []
    for (r, a, b), s in sorted(first.items(), key=lambda kv: (dist[kv[1]], kv[0])):
        spans: list[Span | None] = [model.controller_type_of(a).span, model.controller_type_of(b).span]
        msg = f"`{a}` and `{b}` both use `{r}` and run at the same time"
        results.append(
            result(
                model,
                lts,
                CheckName.RESOURCE_CONFLICT,
                Status.FAIL,
                f"{r}: {a}, {b}",
                msg,
                Witness(tuple(an.path_to(s))),
                spans,
            )
        )
    if not lts.complete:
        results.append(more_may_exist(model, lts, CheckName.RESOURCE_CONFLICT))
    return results
