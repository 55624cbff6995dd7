"""Resource conflict (``docs/language.md`` §4.6): two running controllers whose
types ``use`` the same exclusive resource, in some reachable state.

Every state counts, the states inside a reaction chain included: a chain is the order in
which a supervisor issues its commands, so ``start(b)`` before ``stop(a)`` overlaps the two
even if the chain takes no time. One ``fail`` per resource and pair of controllers, with
the shortest trace to the first state where both run — unless a resource has more than
:data:`AGGREGATE_ABOVE` such pairs (1,000 placing actions on one arm are 499,500): then one
``fail`` for the resource, naming how many controllers and pairs overlap, with the witness
of the nearest pair; the pairs themselves (at most :data:`MAX_LISTED`) are in
:attr:`~dcaverify.verdict.CheckResult.overlaps`.

:func:`conflict_results` states the verdicts from :class:`Overlap` s, whichever engine
found them (this module's flat search, or :mod:`dcaverify.compose`), and from
:class:`Counted` summaries: a resource's pairs counted rather than listed (the
compositional engine's path for millions of pairs), which give the same finding.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

from dcaverify.checks.outcome import PARTIAL
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import AGGREGATE_ABOVE, MAX_LISTED, CheckName, CheckResult, Status, WitnessStep
from dcaverify.witness import steps_of
from semantics.lts import Lts
from semantics.model import Kind, Model
from semantics.span import Span

__all__ = [
    "AGGREGATE_ABOVE",
    "MAX_LISTED",
    "Counted",
    "Overlap",
    "check_resource_conflict",
    "conflict_results",
    "shared_users",
]

_NONE = "no resource is used by two controllers at once"


class Overlap(NamedTuple):
    """Controllers ``a < b`` that both use ``resource`` run together; ``dist`` is the length
    of the shortest run to such a state and ``witness`` builds that run's steps. (A tuple:
    the compositional engine makes one per pair, half a million for 1,000 placing actions.)"""

    resource: str
    a: str
    b: str
    dist: int
    witness: Callable[[], Sequence[WitnessStep]]


@dataclass(frozen=True)
class Counted:
    """Every overlapping pair of ``resource`` in one decomposed term, counted: ``total``
    pairs, the ``controllers`` in some pair, and the ``nearest`` pairs (at most
    :data:`MAX_LISTED`, in ``(dist, a, b)`` order, as :class:`Overlap` s). Two summaries of
    one resource, or a summary and :class:`Overlap` s of it, must be about disjoint pairs."""

    resource: str
    total: int
    controllers: frozenset[str]
    nearest: tuple[Overlap, ...]


def _spans(model: Model, names: Iterable[str]) -> tuple[Span, ...]:
    out: dict[Span, None] = {}  # in first-seen order; 10,000 controllers are a few types
    for n in names:
        s = model.controller_type_of(n).span
        if s is not None and s != Span.unknown():
            out.setdefault(s)
    return tuple(out)


def conflict_results(
    model: Model, root: str, overlaps: Iterable[Overlap | Counted], complete: bool
) -> list[CheckResult]:
    """The verdicts for ``overlaps`` (the nearest of each pair counts); see the module docstring."""
    best: dict[tuple[str, str, str], Overlap] = {}
    counts: dict[str, list[Counted]] = {}
    for o in overlaps:
        if isinstance(o, Counted):
            counts.setdefault(o.resource, []).append(o)
            continue
        key = (o.resource, o.a, o.b)
        if key not in best or o.dist < best[key].dist:
            best[key] = o
    by_res: dict[str, list[Overlap]] = {}
    for o in best.values():
        by_res.setdefault(o.resource, []).append(o)
    for r in counts:
        by_res.setdefault(r, [])
    rows: list[tuple[int, tuple[str, ...], CheckResult]] = []
    for r, os in by_res.items():
        os.sort(key=lambda o: (o.dist, o.a, o.b))
        total, names = len(os), {x for o in os for x in (o.a, o.b)}
        if r in counts:
            # the listed pairs of every summary and the enumerated ones: the nearest overall
            total += sum(c.total for c in counts[r])
            names.update(x for c in counts[r] for x in c.controllers)
            os = sorted((*os, *(o for c in counts[r] for o in c.nearest)), key=lambda o: (o.dist, o.a, o.b))
            os = os[:MAX_LISTED] if total > AGGREGATE_ABOVE else os
        if total <= AGGREGATE_ABOVE:
            for o in os:
                steps = tuple(o.witness())
                msg = f"`{o.a}` and `{o.b}` both use `{r}` and run at the same time"
                res = CheckResult(
                    CheckName.RESOURCE_CONFLICT,
                    Status.FAIL,
                    f"{r}: {o.a}, {o.b}",
                    msg,
                    tuple(s.label for s in steps),
                    steps,
                    _spans(model, (o.a, o.b)),
                )
                rows.append((o.dist, (r, o.a, o.b), res))
            continue
        near, listed = os[0], sorted(names)
        steps = tuple(near.witness())
        shown = ", ".join(f"`{n}`" for n in listed[:5]) + (
            f" and {len(names) - 5:,} more" if len(names) > 5 else ""
        )
        msg = (
            f"{len(names):,} controllers that use `{r}` can run at the same time "
            f"({total:,} pairs: {shown}); the witness runs `{near.a}` and `{near.b}` together"
        )
        res = CheckResult(
            CheckName.RESOURCE_CONFLICT,
            Status.FAIL,
            f"{r}: {len(names):,} controllers",
            msg,
            tuple(s.label for s in steps),
            steps,
            _spans(model, listed),
            overlaps=tuple((o.a, o.b) for o in os[:MAX_LISTED]),
            overlaps_total=total,
        )
        rows.append((near.dist, (r,), res))
    rows.sort(key=lambda row: (row[0], row[1]))
    out = [row[2] for row in rows]
    if not out:
        if complete:
            return [CheckResult(CheckName.RESOURCE_CONFLICT, Status.PASS, root, _NONE)]
        return [
            CheckResult(
                CheckName.RESOURCE_CONFLICT,
                Status.WARN,
                root,
                f"{PARTIAL}: {_NONE} in the explored part",
                partial=True,
            )
        ]
    if not complete:
        out.append(
            CheckResult(
                CheckName.RESOURCE_CONFLICT, Status.WARN, root, f"{PARTIAL}: more may exist", partial=True
            )
        )
    return out


def _steps_to(model: Model, lts: Lts, s: int) -> tuple[WitnessStep, ...]:
    return steps_of(model, lts, analysis(lts).path_to(s))


def shared_users(model: Model, root: str) -> dict[str, frozenset[str]]:
    """Per resource that two or more controllers below ``root`` use, those controllers."""
    users: dict[str, set[str]] = {}
    for c in model.descendants(root):
        if model.instances[c].kind is not Kind.CONTROLLER:
            continue
        for r in model.controller_type_of(c).uses:
            users.setdefault(r, set()).add(c)
    return {r: frozenset(u) for r, u in users.items() if len(u) > 1}


def check_resource_conflict(model: Model, lts: Lts) -> list[CheckResult]:
    """Pairs of running controllers that use the same resource; see the module docstring.

    A pair's witness state is the one nearest the initial state where both run (ties: the
    lowest state number). The states are visited in that ``(dist, state)`` order, so a pair's
    first sighting is its witness and it is not looked at again: each state costs a few set
    operations per resource and running user that still lacks a partner, instead of one step
    per running pair (60 users running together are 1,770 pairs, in each of 100,000 states),
    and the scan ends once every pair of every resource has been seen."""
    shared = shared_users(model, lts.root)
    if not shared:
        return conflict_results(model, lts.root, (), lts.complete)
    dist, _ = analysis(lts).bfs
    first = _first_overlaps(lts, dist, shared)
    overlaps = [
        Overlap(r, a, b, dist[s], partial(_steps_to, model, lts, s)) for (r, a, b), s in sorted(first.items())
    ]
    return conflict_results(model, lts.root, overlaps, lts.complete)


def _first_overlaps(
    lts: Lts, dist: Sequence[int], shared: Mapping[str, frozenset[str]]
) -> dict[tuple[str, str, str], int]:
    """``(resource, a, b)`` with ``a < b`` -> the reachable state of least ``(dist, state)``
    where both run, for every pair of ``shared[resource]`` that runs together somewhere."""
    # Per resource r: met[a], the users seen running beside a (only pairs seen are stored:
    # 10,000 users of one arm are 50 million pairs, few of which may run); left, the users
    # with a partner not yet met, so a new pair has both members among the running ones of
    # left; cover, users that meet every pair not yet met (a vertex cover), so a new pair has
    # a member there too. A user leaves the cover once the partners it has not met are all
    # in it, and a state that runs none of the cover is passed over (users in a `;` after
    # the others never meet them: without the cover each state would look at every running
    # user again).
    met: dict[str, dict[str, set[str]]] = {r: {} for r in shared}
    left = {r: set(u) for r, u in shared.items()}
    cover = {r: set(u) for r, u in shared.items()}
    first: dict[tuple[str, str, str], int] = {}
    states = lts.states
    # a stable sort: equally near states stay in state order
    for s in sorted((s for s in range(lts.n_states) if dist[s] >= 0), key=dist.__getitem__):
        running = states[s].running
        for r in tuple(left):
            keys = cover[r]
            some = keys & running
            if not some:
                continue
            todo, seen, partners = left[r], met[r], len(shared[r]) - 1
            here = todo & running
            touched: set[str] = set()
            for a in some:
                mine = seen.setdefault(a, set())
                new = here - mine
                new.discard(a)
                if not new:
                    continue
                for b in new:
                    first[(r, a, b) if a < b else (r, b, a)] = s
                    theirs = seen.setdefault(b, set())
                    theirs.add(a)
                    if len(theirs) == partners:
                        todo.discard(b)
                mine |= new
                if len(mine) == partners:
                    todo.discard(a)
                touched |= new
                touched.add(a)
            if not todo:
                del left[r]
                continue
            # the touched users all ran here, so they have met each other: one leaving the
            # cover changes nothing for the next
            outside = todo - keys
            for a in touched & keys:
                if outside <= seen[a]:
                    keys.discard(a)
        if not left:
            break
    return first
