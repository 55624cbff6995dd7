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

**Engines.** ``engine`` chooses who decides (:class:`Engine`): the flat engine explores the
whole LTS; the compositional one (:mod:`dcaverify.compose`) decides the checks of a root
whose term is a ``,`` of independent operands (or a ``#`` whose sides are ``,`` chains of
them) from each operand's LTS and leaves every
check it cannot decide exactly to the flat engine; ``auto`` uses it only where the product
of the operands' LTSs is larger than :data:`AUTO_PRODUCT` (below that the flat engine is
fast and its witnesses are the reference). :attr:`VerifyReport.engines` says, per root, who
decided each check and how much each explored. ``max_memory`` (bytes) stops a flat
exploration that passes it (:mod:`dcaverify.limits`); the checks it would have decided are
then reported as partial, and :attr:`VerifyReport.limits` says which engine gave up where,
after how many states, at how much memory; :attr:`VerifyReport.stopped` says the same of an
exploration that ``max_states`` stopped. The verdicts an engine decided before another gave
up stay decided. Where the flat exploration stopped at a limit and the engine is not
``flat``, deadlock is decided on the stubborn-set reduced LTS
(:func:`dcaverify.compose.por.por_deadlock`) and preemption on the goal-directed one
(:func:`dcaverify.compose.por_preemption.por_preemption`) when that one is complete: the
same verdicts, witnesses as short.
"""

from __future__ import annotations

import enum
import time
from collections import Counter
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
from dcaverify.compose.engine import Composed, compose_root
from dcaverify.compose.por import PorDeadlock, por_deadlock
from dcaverify.compose.por_preemption import PorPreemption, por_preemption
from dcaverify.compose.structure import Decomposition, NotDecomposable, decompose
from dcaverify.limits import MemoryLimit, describe_stop, held_states, memory_guard
from dcaverify.verdict import CheckName, CheckResult, Status
from semantics.explore import explore
from semantics.gcpause import gc_paused
from semantics.lts import Lts
from semantics.model import Model

__all__ = [
    "AUTO_PRODUCT",
    "CHECKS",
    "Conclusion",
    "Engine",
    "EngineInfo",
    "VerifyReport",
    "check_lts",
    "run_checks",
]

#: ``--engine auto`` decomposes a root when the product of its operands' LTS sizes passes this.
AUTO_PRODUCT = 200_000


class Engine(enum.Enum):
    """Who decides the checks (``dca-check --engine``)."""

    AUTO = "auto"
    """Compositional where the operands' product is large, flat elsewhere."""
    FLAT = "flat"
    """Explore the whole LTS (the reference)."""
    COMPOSITIONAL = "compositional"
    """Decompose wherever the term allows, flat for the rest."""


@dataclass(frozen=True)
class EngineInfo:
    """For one root: the engine that decided each check (``"flat"``/``"compositional"``, or
    ``"stubborn sets"`` for a deadlock or preemption check decided on a reduced LTS where the
    flat exploration stopped at a limit), why the root was not decomposed (if it was not),
    and the states each engine explored (``stubborn``: the deadlock reduction's ``states``
    and ``transitions``, the preemption reduction's ``preemption_states`` and
    ``preemption_transitions``); ``product``: for a decomposed root, the
    product of its operands' LTS sizes (at most ``10**18``), the size its flat LTS is
    estimated at (0 when not decomposed)."""

    decided_by: Mapping[str, str]
    note: str = ""
    compositional: Mapping[str, int] = field(default_factory=dict)
    flat: Mapping[str, int] = field(default_factory=dict)
    product: int = 0
    stubborn: Mapping[str, int] = field(default_factory=dict)
    #: for a decomposed root, the operators its term was split along (e.g. "`;`, `#` and `,`")
    split: str = ""

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {"decided_by": dict(self.decided_by)}
        if self.note:
            out["note"] = self.note
        if self.compositional:
            out["compositional"] = dict(self.compositional)
            out["split"] = self.split
        if self.flat:
            out["flat"] = dict(self.flat)
        if self.stubborn:
            out["stubborn_sets"] = dict(self.stubborn)
        return out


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
    engines: Mapping[str, EngineInfo] = field(default_factory=dict, compare=False)
    limits: Mapping[str, str] = field(default_factory=dict, compare=False)
    stopped: Mapping[str, str] = field(default_factory=dict, compare=False)

    @property
    def all_results(self) -> list[CheckResult]:
        return [r for rs in self.results.values() for r in rs]

    @property
    def failed(self) -> bool:
        return any(r.status is Status.FAIL for r in self.all_results)

    @property
    def complete(self) -> bool:
        """Every root's exploration covered its whole LTS (no state or memory limit reached)."""
        return not self.limits and all(lts.complete for lts in self.ltss.values())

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
    engine: Engine = Engine.FLAT,
    max_memory: int | None = None,
) -> VerifyReport:
    """Check every root of ``model`` with ``engine`` (at most ``max_states`` states per
    exploration, ``max_memory`` bytes resident); see the module docstring."""
    results: dict[str, tuple[CheckResult, ...]] = {}
    sizes: dict[str, Mapping[str, int]] = {}
    ltss: dict[str, Lts] = {}
    engines: dict[str, EngineInfo] = {}
    limits: dict[str, str] = {}
    stopped: dict[str, str] = {}
    wanted = [c for c in CheckName if only is None or c in only]
    for root in model.roots:
        composed, note = _composed(model, root, only, max_states, engine, max_memory)
        decided = {c: composed.results.get(c) for c in wanted} if composed is not None else {}
        rest = frozenset(c for c in wanted if decided.get(c) is None)
        out: list[CheckResult] = []
        if rest:
            got_flat = _flat(model, root, wanted, rest, note, max_states, engine, max_memory, progress)
            flat = got_flat.results
            if got_flat.lts is not None:
                ltss[root] = got_flat.lts
            if got_flat.limit:
                limits[root] = got_flat.limit
            if got_flat.stopped:
                stopped[root] = got_flat.stopped
            flat_size, por_size = got_flat.size, got_flat.stubborn
        else:
            flat, flat_size, por_size = (), {}, {}
        by_check: dict[CheckName, list[CheckResult]] = {}
        for r in flat:
            by_check.setdefault(r.check, []).append(r)
        for c in wanted:
            got = decided.get(c)
            out.extend(got if got is not None else by_check.get(c, []))
        results[root] = tuple(out)
        comp_size = (
            {}
            if composed is None
            else {
                "operands": composed.operands,
                "distinct": composed.distinct,
                "sides": composed.sides,
                "states": composed.states,
                "transitions": composed.transitions,
            }
        )
        sizes[root] = (
            dict(flat_size)
            if flat_size
            else {
                "states": comp_size.get("states", 0),
                "transitions": comp_size.get("transitions", 0),
            }
        )
        engines[root] = EngineInfo(
            {c.value: _decider(c, rest, por_size) for c in wanted},
            note,
            comp_size,
            flat_size,
            0 if composed is None else composed.product,
            por_size,
            "" if composed is None else composed.split,
        )
    return VerifyReport(results, sizes, ltss, engines, limits, stopped)


@dataclass(frozen=True)
class _Flat:
    """What the flat engine (and, past its limit, stubborn sets) said of one root: the
    results, the LTS (``None`` when memory stopped it), why it stopped, and the sizes."""

    results: tuple[CheckResult, ...]
    lts: Lts | None
    limit: str
    stopped: str
    size: dict[str, int]
    stubborn: dict[str, int]


def _flat(
    model: Model,
    root: str,
    wanted: list[CheckName],
    rest: frozenset[CheckName],
    note: str,
    max_states: int,
    engine: Engine,
    max_memory: int | None,
    progress: bool,
) -> _Flat:
    """The checks ``rest`` of ``root`` on its flat LTS; where that stopped at a limit and the
    engine is not ``flat``, deadlock from the stubborn-set reduced LTS when that is complete."""
    t0 = time.perf_counter()
    lts: Lts | None = None
    gave_up: MemoryLimit | None = None
    try:
        with memory_guard(max_memory):
            lts = explore(model, root, max_states=max_states, progress=progress)
            flat = check_lts(model, lts, rest)
    except MemoryLimit as e:
        lts, gave_up = None, e  # check_lts may give up after the exploration: nothing is kept
        flat = tuple(_undecided(c, root, str(e)) for c in wanted if c in rest and c is not CheckName.PROPERTY)
    elapsed = time.perf_counter() - t0
    stubborn: dict[str, int] = {}
    partial_flat = (lts is None or not lts.complete) and engine is not Engine.FLAT
    if partial_flat and CheckName.DEADLOCK in rest:
        # The flat LTS is partial: stubborn sets may still decide deadlock exactly.
        reduced = _por(model, root, max_states, max_memory)
        if reduced is not None:
            flat = (*(r for r in flat if r.check is not CheckName.DEADLOCK), *reduced.results)
            stubborn = {"states": reduced.lts.n_states, "transitions": len(reduced.lts.transitions)}
    if partial_flat and CheckName.PREEMPTION in rest:
        # ... and preemption, on the goal-directed reduced LTS
        pre = _por_preemption(model, root, max_states, max_memory)
        if pre is not None:
            flat = (*(r for r in flat if r.check is not CheckName.PREEMPTION), *pre.results)
            stubborn["preemption_states"] = pre.lts.n_states
            stubborn["preemption_transitions"] = len(pre.lts.transitions)
    by_por = "".join(
        f"; {c.value} was decided by stubborn sets on a reduced LTS of {stubborn[key]:,} states"
        for c, key in ((CheckName.DEADLOCK, "states"), (CheckName.PREEMPTION, "preemption_states"))
        if key in stubborn
    )
    limit = stop = ""
    if gave_up is not None:
        held = held_states(gave_up)
        after = f"{elapsed:.1f} s"
        if held is not None:
            after += f" and {held:,} state{'s' if held != 1 else ''}"
        left = [c.value for c in wanted if c in rest and _decider(c, rest, stubborn) == "flat"]
        limit = (
            f"the flat engine gave up exploring `{root}` after {after}: {gave_up}"
            f" (checks left undecided: {', '.join(left)})" + _also(note) + by_por
        )
    size: dict[str, int] = {}
    if lts is not None:
        size = {"states": lts.n_states, "transitions": len(lts.transitions)}
        if not lts.complete:
            stop = (
                describe_stop("flat", f"`{root}`", max_states, lts.n_states, len(lts.transitions))
                + "; the verdicts marked partial may change beyond it (raise --max-states)"
                + _also(note)
                + by_por
            )
    return _Flat(flat, lts, limit, stop, size, stubborn)


def _decider(check: CheckName, rest: AbstractSet[CheckName], stubborn: Mapping[str, int]) -> str:
    """Who decided ``check`` of a root (``stubborn``: the reduced LTSs' sizes, by
    :class:`EngineInfo`'s keys): :attr:`EngineInfo.decided_by`'s words."""
    if check not in rest:
        return "compositional"
    if check is CheckName.DEADLOCK and "states" in stubborn:
        return "stubborn sets"
    if check is CheckName.PREEMPTION and "preemption_states" in stubborn:
        return "stubborn sets"
    return "flat"


def _por(model: Model, root: str, max_states: int, max_memory: int | None) -> PorDeadlock | None:
    """The deadlock verdicts of ``root`` from its stubborn-set reduced LTS, when that LTS is
    complete within ``max_states`` and ``max_memory`` (else ``None``: they stay partial)."""
    try:
        with memory_guard(max_memory):
            reduced = por_deadlock(model, root, max_states)
    except MemoryLimit:
        return None
    return reduced if reduced.lts.complete else None


def _por_preemption(model: Model, root: str, max_states: int, max_memory: int | None) -> PorPreemption | None:
    """The preemption verdicts of ``root`` from its goal-directed reduced LTS, when that LTS
    is complete within ``max_states`` and ``max_memory`` (else ``None``: they stay partial)."""
    try:
        with memory_guard(max_memory):
            reduced = por_preemption(model, root, max_states)
    except MemoryLimit:
        return None
    return reduced if reduced.lts.complete else None


def _also(note: str) -> str:
    """Why the compositional engine did not decide a root, after what stopped the flat one."""
    if note.startswith("the compositional engine"):
        return f"; {note}"
    return f"; the compositional engine did not decide it ({note})" if note else ""


def _undecided(check: CheckName, root: str, why: str) -> CheckResult:
    return CheckResult(check, Status.WARN, root, f"not decided: {why}", partial=True)


#: the state limit for a nest group running a `#` or a `;` explored as one operand, where following
#: it down to its leaves is the alternative (a larger one is followed down), divided by the
#: group's number of leaves (:func:`_width`)
NESTED_PROBE = 50_000


def _width(dec: Decomposition) -> int:
    """The most leaves one top nest group of ``dec`` has: a group explored whole has about
    as many transitions per state (each leaf's next event), so the probe's state limit is
    divided by it — 50,000 states of a robot with 100 branches would be 5 million
    transitions, held at once."""
    count = Counter(op.nest[0] for p in (dec.phases or (dec,)) for op in p.operands if op.nest)
    return max(count.values(), default=1)


def _leaves(dec: Decomposition) -> int:
    """How many operands ``dec`` explores (its parts' for a root ``;``)."""
    return sum(len(p.operands) for p in (dec.phases or (dec,)))


def _composed(
    model: Model,
    root: str,
    only: AbstractSet[CheckName] | None,
    max_states: int,
    engine: Engine,
    max_memory: int | None,
) -> tuple[Composed | None, str]:
    """The compositional verdicts of ``root`` under ``engine`` (``None``: flat), and why not."""
    if engine is Engine.FLAT:
        return None, ""
    dec = decompose(model, root)
    if not isinstance(dec, Decomposition):
        return None, f"not decomposed: {dec.reason}"
    # a nest group running a `#` or a `;` is one operand (explored once per type); where one is too
    # large for that, it is followed down to its leaves (docs/compositional.md, "A `#`
    # inside a nest group", "A `;` inside a nest group") — tried first with a smaller limit
    # when that is possible, so that the too large group costs little
    deeper = decompose(model, root, nested_dis=True)
    alt = deeper if isinstance(deeper, Decomposition) and _leaves(deeper) > _leaves(dec) else None
    try:
        with memory_guard(max_memory):
            floor = AUTO_PRODUCT if engine is Engine.AUTO else 0
            checks = None if only is None else frozenset(only)
            probe = max_states if alt is None else min(max_states, NESTED_PROBE // _width(alt))
            got = compose_root(model, dec, checks, probe, floor)
            if alt is not None and isinstance(got, NotDecomposable) and got.too_large:
                got = compose_root(model, alt, checks, max_states, floor)
    except MemoryLimit as e:
        held = held_states(e)
        after = f" after {held:,} states of an operand" if held is not None else ""
        return None, f"the compositional engine gave up on `{root}`{after}: {e}"
    if not isinstance(got, Composed):
        return None, f"not decomposed: {got.reason}"
    return got, got.note
