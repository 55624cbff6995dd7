"""Model -> verdicts: explore each root, run the checks, collect a :class:`VerifyReport`.

``run_checks(model)`` explores every root of the model with
:func:`semantics.explore.explore` and runs every check of :data:`CHECKS` on its LTS (or
the ``only`` ones), in the order of :class:`~dcaverify.verdict.CheckName`. Every check that
runs contributes at least one result (``pass`` when it finds nothing), except ``property``,
which contributes one result per declared property and none when the spec declares none.

The report carries everything a command needs to print or export it (the results, the
size of each LTS and the LTSs themselves). :attr:`VerifyReport.conclusion` is what it
means: a defect shown by a witness, nothing found on the whole LTS, or inconclusive (an
exploration stopped at the state limit and no defect was found; every verdict that the
unexplored part could change is marked ``partial``).
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field, replace

from dcaverify.checks.concurrent_use import check_concurrent_use
from dcaverify.checks.dead_code import check_dead_code
from dcaverify.checks.deadlock import check_deadlock
from dcaverify.checks.nontermination import check_nontermination
from dcaverify.checks.preemption import check_preemption
from dcaverify.checks.properties import check_properties
from dcaverify.checks.resource_conflict import check_resource_conflict
from dcaverify.verdict import CheckName, CheckResult, Status
from semantics.explore import explore
from semantics.gcpause import gc_paused
from semantics.lts import Lts
from semantics.model import Model

__all__ = ["CHECKS", "Conclusion", "VerifyReport", "check_lts", "run_checks"]

Check = Callable[[Model, Lts], list[CheckResult]]

#: Every check, in report order.
CHECKS: Mapping[CheckName, Check] = {
    CheckName.DEADLOCK: check_deadlock,
    CheckName.NON_TERMINATION: check_nontermination,
    CheckName.PREEMPTION: check_preemption,
    CheckName.CONCURRENT_USE: check_concurrent_use,
    CheckName.RESOURCE_CONFLICT: check_resource_conflict,
    CheckName.DEAD_CODE: check_dead_code,
    CheckName.PROPERTY: check_properties,
}
assert set(CHECKS) == set(CheckName), "every check needs an implementation"


class Conclusion(enum.Enum):
    """What a :class:`VerifyReport` means as a whole."""

    CLEAN = "clean"
    """No check failed, on the whole LTS of every root (warnings allowed)."""
    FAILED = "failed"
    """Some check failed with a witness: a real run of the spec shows the defect."""
    INCONCLUSIVE = "inconclusive"
    """No real defect found, but an exploration stopped at the state limit: the verdicts are partial."""


@dataclass(frozen=True)
class VerifyReport:
    """The verdicts of every root. ``results`` and ``lts_sizes`` (``{"states", "transitions"}``)
    are keyed by root path, in the model's root order; ``ltss`` keeps the explored LTSs."""

    results: Mapping[str, tuple[CheckResult, ...]]
    lts_sizes: Mapping[str, Mapping[str, int]]
    ltss: Mapping[str, Lts] = field(default_factory=dict, compare=False, repr=False)

    @property
    def all_results(self) -> list[CheckResult]:
        return [r for rs in self.results.values() for r in rs]

    @property
    def failed(self) -> bool:
        return any(r.status is Status.FAIL for r in self.all_results)

    @property
    def complete(self) -> bool:
        """Every root's exploration covered its whole LTS (no state limit reached)."""
        return all(lts.complete for lts in self.ltss.values())

    @property
    def partial(self) -> list[tuple[str, CheckResult]]:
        """``(root, result)`` for every verdict the unexplored part of an LTS could change."""
        return [(root, r) for root, rs in self.results.items() for r in rs if r.partial]

    @property
    def conclusion(self) -> Conclusion:
        """A real defect beats a partial exploration: see :class:`Conclusion`."""
        if any(r.failed and not r.partial for r in self.all_results):
            return Conclusion.FAILED
        if not self.complete or self.partial:
            return Conclusion.INCONCLUSIVE
        return Conclusion.CLEAN

    def counts(self) -> dict[Status, int]:
        out = dict.fromkeys(Status, 0)
        for r in self.all_results:
            out[r.status] += 1
        return out


def check_lts(model: Model, lts: Lts, only: AbstractSet[CheckName] | None = None) -> tuple[CheckResult, ...]:
    """Run the checks (all, or ``only``) on one root's LTS."""
    out: list[CheckResult] = []
    # The checks allocate many small objects and no reference cycles worth collecting; the
    # cyclic collector would rescan the LTS's millions of objects again and again.
    with gc_paused():
        for name, check in CHECKS.items():
            if only is None or name in only:
                out.extend(check(model, lts))
    if not lts.complete:
        # What the unexplored states could change: every verdict but a defect shown by a
        # witness (a witness is a run of the spec, whatever lies beyond the limit).
        out = [r if r.partial or r.failed else replace(r, partial=True) for r in out]
    return tuple(out)


def run_checks(
    model: Model,
    *,
    max_states: int = 1_000_000,
    progress: bool = False,
    only: AbstractSet[CheckName] | None = None,
) -> VerifyReport:
    """Explore every root of ``model`` (at most ``max_states`` states each) and check it."""
    results: dict[str, tuple[CheckResult, ...]] = {}
    sizes: dict[str, Mapping[str, int]] = {}
    ltss: dict[str, Lts] = {}
    for root in model.roots:
        lts = explore(model, root, max_states=max_states, progress=progress)
        ltss[root] = lts
        sizes[root] = {"states": lts.n_states, "transitions": len(lts.transitions)}
        results[root] = check_lts(model, lts, only)
    return VerifyReport(results, sizes, ltss)
