"""Resource conflict at scale: a resource's overlapping pairs counted, not enumerated.

One arm shared by 10,000 branches makes 50 million overlapping pairs; building an
:class:`~dcaverify.checks.resource_conflict.Overlap` for each would take gigabytes. The
report needs only the number of pairs, the controllers in some pair, and the nearest
:data:`~dcaverify.verdict.MAX_LISTED` pairs in ``(distance, a, b)`` order (the first is the
witness): :func:`counted` computes exactly these, so the verdict equals the one the
enumeration gives (:mod:`dcaverify.compose.conflict`, which calls this above
:data:`COUNT_ABOVE` pairs).

The pairs are the *explicit* ones (inside the head, or inside one operand: few) and the
*cross* pairs: ``a`` and ``b`` of different operands, at least one of them running in some
stable local state. With ``n_k`` users in operand ``k`` of ``S`` in all, the pairs across
operands are ``(S² − Σ n_k²) / 2``; those among users that never run in a stable state
(``u_k``, ``T`` in all) are ``(T² − Σ u_k²) / 2``; the cross pairs are the difference. A
cross pair's distance depends only on its two users' *profiles* (nearest state, nearest
stable state), and operands of one shape share profiles, so the nearest pairs are found
level by level over the (few) pairs of profiles, each level's pairs generated lazily in
name order.
"""

from __future__ import annotations

import heapq
from bisect import bisect_right
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from dcaverify.checks.resource_conflict import Counted, Overlap
from dcaverify.verdict import MAX_LISTED, WitnessStep

__all__ = ["COUNT_ABOVE", "User", "counted", "cross_total"]

#: Above this many pairs of one resource the pairs are counted (:func:`counted`): the finding
#: lists no more than these anyway.
COUNT_ABOVE = MAX_LISTED

Witness = Callable[[], Sequence[WitnessStep]]
Pair = tuple[str, str]


@dataclass(frozen=True)
class User:
    """A controller that uses the resource and runs somewhere: its operand ``comp``, the
    distance ``near`` of its nearest local state and ``stable`` of its nearest stable one
    (``None``: it runs only inside reactions)."""

    name: str
    comp: int
    near: int
    stable: int | None

    @property
    def profile(self) -> tuple[int, int | None]:
        return (self.near, self.stable)


def cross_total(users: Sequence[User]) -> int:
    """The number of cross pairs (see the module docstring)."""
    per = Counter(u.comp for u in users)
    fleeting = Counter(u.comp for u in users if u.stable is None)
    s, t = len(users), sum(fleeting.values())
    return (s * s - sum(n * n for n in per.values())) // 2 - (
        t * t - sum(n * n for n in fleeting.values())
    ) // 2


def _profile_dist(p: tuple[int, int | None], q: tuple[int, int | None]) -> int | None:
    """The local distance of a cross pair of users with profiles ``p`` and ``q``: one stable
    first, then the other anywhere, the cheaper order."""
    got = [x + y for x, y in ((p[1], q[0]), (q[1], p[0])) if x is not None]
    return min(got) if got else None


def counted(
    resource: str,
    head: int,
    users: Sequence[User],
    explicit: dict[Pair, tuple[int, Witness]],
    cross: Callable[[User, User], Witness],
) -> Counted:
    """The counted overlaps of ``resource``: ``users`` (distances local, ``head`` added to
    every cross pair), the ``explicit`` pairs with their flat distance and witness, and
    ``cross(a, b)``, the witness of a cross pair (``a.name < b.name``)."""
    by_name = {u.name: u for u in users}

    def cross_dist(a: str, b: str) -> int | None:
        ua, ub = by_name.get(a), by_name.get(b)
        if ua is None or ub is None or ua.comp == ub.comp:
            return None
        d = _profile_dist(ua.profile, ub.profile)
        return None if d is None else head + d

    # an explicit pair's distance is the nearer of its own and its cross distance
    best: dict[Pair, int] = {}
    also = 0  # explicit pairs that are not cross pairs
    for key, (d, _) in explicit.items():
        c = cross_dist(*key)
        if c is None:
            also += 1
        best[key] = d if c is None else min(d, c)
    total = cross_total(users) + also
    names = set(_cross_names(users)) | {x for key in explicit for x in key}
    listed: list[Overlap] = []
    for d, a, b in _nearest(head, users, best):
        ua, ub = by_name.get(a), by_name.get(b)
        got = explicit.get((a, b))
        if got is not None and got[0] == d:
            witness = got[1]  # the head's or the operand's own run: the enumeration's choice on a tie
        else:
            assert ua is not None and ub is not None
            witness = cross(ua, ub)
        listed.append(Overlap(resource, a, b, d, witness))
    return Counted(resource, total, frozenset(names), tuple(listed))


def _cross_names(users: Sequence[User]) -> Iterator[str]:
    """The users in some cross pair: a stable one with any user elsewhere, a fleeting one
    with a stable user elsewhere."""
    per = Counter(u.comp for u in users)
    stable = Counter(u.comp for u in users if u.stable is not None)
    s, m = len(users), sum(stable.values())
    for u in users:
        if (s - per[u.comp] if u.stable is not None else m - stable[u.comp]) > 0:
            yield u.name


def _nearest(head: int, users: Sequence[User], explicit: dict[Pair, int]) -> Iterator[tuple[int, str, str]]:
    """The nearest :data:`MAX_LISTED` pairs ``(distance, a, b)``, in that order."""
    groups: dict[tuple[int, int | None], list[User]] = {}
    for u in users:
        groups.setdefault(u.profile, []).append(u)
    for us in groups.values():
        us.sort(key=lambda u: u.name)
    profiles = sorted(groups, key=lambda p: (p[0], -1 if p[1] is None else p[1]))
    at: dict[int, list[tuple[tuple[int, int | None], tuple[int, int | None]]]] = {}
    for i, p in enumerate(profiles):
        for q in profiles[i:]:
            d = _profile_dist(p, q)
            if d is not None:
                at.setdefault(head + d, []).append((p, q))
    own: dict[int, list[Pair]] = {}
    for key, d in explicit.items():
        own.setdefault(d, []).append(key)
    left = MAX_LISTED
    for d in sorted(set(at) | set(own)):
        level = heapq.merge(sorted(own.get(d, ())), _level_pairs(groups, at.get(d, []), explicit))
        last: Pair | None = None
        for pair in level:
            if pair == last:
                continue  # an explicit pair at its cross distance
            last = pair
            yield (d, *pair)
            left -= 1
            if left == 0:
                return


def _level_pairs(
    groups: dict[tuple[int, int | None], list[User]],
    links: list[tuple[tuple[int, int | None], tuple[int, int | None]]],
    explicit: dict[Pair, int],
) -> Iterator[Pair]:
    """The cross pairs of one distance (users of profiles linked by ``links``) in name
    order, lazily; an explicit pair is left to its own distance's list."""
    partners: dict[tuple[int, int | None], set[tuple[int, int | None]]] = {}
    for p, q in links:
        partners.setdefault(p, set()).add(q)
        partners.setdefault(q, set()).add(p)
    firsts = sorted((u for p in partners for u in groups[p]), key=lambda u: u.name)
    for a in firsts:
        tails = []
        for q in partners[a.profile]:
            us = groups[q]
            k = bisect_right(us, a.name, key=_name)
            tails.append(_from(us, k))
        for b in heapq.merge(*tails, key=_name):
            if b.comp != a.comp and (a.name, b.name) not in explicit:
                yield (a.name, b.name)


def _name(u: User) -> str:
    return u.name


def _from(us: list[User], k: int) -> Iterator[User]:
    for i in range(k, len(us)):
        yield us[i]
