"""Resource conflict of a decomposed root: the overlaps of two users of one resource.

Two controllers of one operand overlap where they do in its LTS. A controller ``a`` of one
operand and ``b`` of another overlap exactly when one runs in some stable local
configuration and the other in some local state (chain states included): drive the first
operand there, then the second (any interleaving of independent operands is a flat run);
the shortest such run is the cheaper of the two orders. Overlaps inside the flat first
chain are read off the head itself.

An operand that waits for a phase of a sequence nest group is reached by the shortest run
that starts its phase (:func:`~dcaverify.compose.ending.enter_targets`): its distances are
that run's steps plus its own, the part of it that two operands share counted once; two
operands in different phases of one group never run together; overlaps inside a phase's
first chain are read off that chain, after the run that starts it, as the head's are; an
operand whose phase never starts uses nothing. ``docs/compositional.md``, "Per check".
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

from dcaverify.checks.resource_conflict import Counted, Overlap
from dcaverify.verdict import MAX_LISTED, WitnessStep
from semantics.model import Kind

from .conflict_count import COUNT_ABOVE, User, counted, cross_total
from .context import Ctx
from .ending import enter_targets, levels_cost, together, unstarted
from .local import Local

__all__ = ["overlaps"]


def overlaps(ctx: Ctx) -> list[Overlap | Counted] | None:
    """Every overlap of two users of a resource that ``ctx``'s operands can reach (the
    nearest run to each, pair by pair), or, for a resource with more than
    :data:`~dcaverify.compose.conflict_count.COUNT_ABOVE` pairs, their count and the nearest
    (:class:`Counted`); :func:`conflict_results` states the verdicts. ``None``: a resource
    with more than :data:`PAIRWISE_USERS` users, some in a phase of a sequence nest group
    (left to the flat engine)."""
    model = ctx.model
    # per controller that uses something: (component, nearest any state, nearest stable state)
    first_any: dict[str, tuple[int, int, int]] = {}  # ctrl -> (dist, comp, state)
    first_stable: dict[str, tuple[int, int, int]] = {}
    local_pairs: dict[tuple[str, str, str], tuple[int, int, int]] = {}  # (r, a, b) -> (dist, comp, state)
    # per controller of an operand that waits for a phase, started in the phase's first
    # chain: (dist, comp, state, local steps) there
    in_chain: dict[str, tuple[int, int, int, int]] = {}
    seen: dict[
        int,
        tuple[
            dict[str, tuple[int, int]],
            dict[str, tuple[int, int]],
            dict[tuple[str, str, str], tuple[int, int]],
        ],
    ] = {}
    idle = unstarted(ctx)
    for k, c in enumerate(ctx.comps):
        if k in idle:
            continue
        key = id(c.local)
        if key not in seen:
            seen[key] = _local_users(c.local)
        fa, fs, lp = seen[key]
        enter = _enter(ctx, k)
        for x, (d, s) in fa.items():
            if enter and d <= 0:
                # a state of its phase's first chain: where it lies in that chain, and after
                # it, its nearest stable state (a controller runs on into it)
                t = d + c.local.init
                entry = ctx.entries[ctx.tree.entry(k) or ("", 0)]
                in_chain[c.ren.path(x)] = (enter - len(entry) + ctx.entry_pos[k][t - 1] + 1, k, s, t)
                near = fs.get(x)
                if near is None:
                    continue
                d, s = near
            first_any[c.ren.path(x)] = (d + enter, k, s)
        for x, (d, s) in fs.items():
            first_stable[c.ren.path(x)] = (d + enter, k, s)
        for (r, a, b), (d, s) in lp.items():
            if enter and d < 0:
                continue  # inside its phase's first chain: read off that chain
            a2, b2 = sorted((c.ren.path(a), c.ren.path(b)))
            local_pairs[(c.ren.resource(r), a2, b2)] = (d + enter, k, s)
    users: dict[str, list[str]] = {}
    for x in model.descendants(ctx.root):
        if model.instances[x].kind is Kind.CONTROLLER:
            for r in model.controller_type_of(x).uses:
                users.setdefault(r, []).append(x)

    # overlaps inside the flat first chain (a prefix of every run): the head's own prefix
    # (a pair starts to overlap when its later controller starts)
    head_first: dict[tuple[str, str, str], int] = {}
    entry_witness: dict[tuple[str, str, str], Callable[[], Sequence[WitnessStep]]] = {}
    resources_of: dict[str, list[str]] = {}
    for r, us in users.items():
        for x in us:
            resources_of.setdefault(x, []).append(r)
    running: dict[str, set[str]] = {}  # resource -> its users running now
    for i, st in enumerate(ctx.head):
        kind, _, inst = st.label.partition("(")
        inst = inst[:-1]
        for r in resources_of.get(inst, ()):
            now = running.setdefault(r, set())
            if kind == "start":
                for y in now - {inst}:
                    a, b = sorted((inst, y))
                    if i >= ctx.own:  # the prefix's pairs are the parts' before (root `;`)
                        head_first.setdefault((r, a, b), i + 1)
                now.add(inst)
            elif kind in ("stop", "done", "fail"):
                now.discard(inst)
    for pair, n, witness in _entry_overlaps(ctx, resources_of):
        if pair not in head_first or n < head_first[pair]:
            head_first[pair] = n
            entry_witness[pair] = witness
    found: list[Overlap | Counted] = []
    for r, us in users.items():
        if len(us) < 2:
            continue
        heads = [
            Overlap(r, a, b, n, entry_witness.get((rr, a, b)) or partial(ctx.head_upto, n))
            for (rr, a, b), n in head_first.items()
            if rr == r
        ]
        users_of_r = [
            User(x, first_any[x][1], first_any[x][0], _dist(first_stable.get(x)))
            for x in us
            if x in first_any
        ]
        if cross_total(users_of_r) + len(heads) + len(local_pairs) <= COUNT_ABOVE:
            found.extend(heads)
            found.extend(_overlaps(ctx, r, us, first_any, first_stable, local_pairs, in_chain))
        elif any(ctx.pending(u.comp) for u in users_of_r):
            # the counting by profiles assumes every two operands can run together: not so
            # across the phases of a sequence group; enumerated, then counted, up to a size
            if len(users_of_r) > PAIRWISE_USERS:
                return None
            pairs = [*heads, *_overlaps(ctx, r, us, first_any, first_stable, local_pairs, in_chain)]
            found.append(_summed(r, pairs))
        else:
            found.append(_counted(ctx, r, users_of_r, heads, first_any, first_stable, local_pairs))
    return found


#: with more users of one resource in phases of sequence groups than this, the resource's
#: pairs are left to the flat engine (enumerating them would take too long)
PAIRWISE_USERS = 3_000


def _summed(r: str, pairs: list[Overlap]) -> Counted:
    """``r``'s overlaps ``pairs`` (a pair may come twice: the nearer kept; the head's on a
    tie) as a count, the controllers in some pair and the nearest pairs."""
    best: dict[tuple[str, str], Overlap] = {}
    for o in pairs:
        key = (o.a, o.b)
        if key not in best or o.dist < best[key].dist:
            best[key] = o
    names = frozenset(x for key in best for x in key)
    nearest = sorted(best.values(), key=lambda o: (o.dist, o.a, o.b))[:MAX_LISTED]
    return Counted(r, len(best), names, tuple(nearest))


def _dist(entry: tuple[int, int, int] | None) -> int | None:
    return None if entry is None else entry[0]


def _counted(
    ctx: Ctx,
    r: str,
    running: list[User],
    heads: list[Overlap],
    first_any: dict[str, tuple[int, int, int]],
    first_stable: dict[str, tuple[int, int, int]],
    local_pairs: dict[tuple[str, str, str], tuple[int, int, int]],
) -> Counted:
    """``r``'s overlaps counted (:func:`~dcaverify.compose.conflict_count.counted`): the same
    pairs, distances and witnesses as :func:`_overlaps`, without a tuple per pair."""
    head = len(ctx.head)
    explicit: dict[tuple[str, str], tuple[int, Callable[[], Sequence[WitnessStep]]]] = {}
    for o in heads:
        explicit[(o.a, o.b)] = (o.dist, o.witness)
    for (rr, a, b), (d, k, s) in local_pairs.items():
        old = explicit.get((a, b))
        if rr == r and (old is None or head + d < old[0]):  # the head's on a tie, as conflict_results
            explicit[(a, b)] = (head + d, partial(_through1, ctx, k, s))

    def cross(a: User, b: User) -> Callable[[], Sequence[WitnessStep]]:
        sta, stb = first_stable.get(a.name), first_stable.get(b.name)
        c1 = sta[0] + b.near if sta is not None else None
        c2 = stb[0] + a.near if stb is not None else None
        if sta is not None and c1 is not None and (c2 is None or c1 <= c2):
            return partial(_through2, ctx, a.comp, sta[2], b.comp, first_any[b.name][2])
        assert stb is not None
        return partial(_through2, ctx, b.comp, stb[2], a.comp, first_any[a.name][2])

    return counted(r, head, running, explicit, cross)


def _overlaps(
    ctx: Ctx,
    r: str,
    us: list[str],
    first_any: dict[str, tuple[int, int, int]],
    first_stable: dict[str, tuple[int, int, int]],
    local_pairs: dict[tuple[str, str, str], tuple[int, int, int]],
    in_chain: dict[str, tuple[int, int, int, int]],
) -> list[Overlap]:
    """The pairs of ``r``'s users that overlap: inside one operand (from its LTS), or across
    two — ``a`` in some stable state of its operand and ``b`` in some state of its own,
    either order (the cheaper one is the shortest flat run to the overlap)."""
    out: list[Overlap] = []
    head = len(ctx.head)
    for (rr, a, b), (d, k, s) in local_pairs.items():
        if rr == r:
            out.append(Overlap(r, a, b, head + d, partial(_through1, ctx, k, s)))
    running = sorted(x for x in us if x in first_any)
    anys = [first_any[x] for x in running]
    stables = [first_stable.get(x) for x in running]
    through = _through2
    for i, a in enumerate(running):
        da, ka, sa = anys[i]
        sta = stables[i]
        for j in range(i + 1, len(running)):
            db, kb, sb = anys[j]
            if ka == kb or not together(ctx, ka, kb):
                continue
            stb = stables[j]
            # a stable, then b anywhere; or b stable, then a anywhere (what starts the phase
            # they both wait for once)
            shared = _shared(ctx, ka, kb)
            c1 = sta[0] + db - shared if sta is not None else None
            c2 = stb[0] + da - shared if stb is not None else None
            if c1 is not None and (c2 is None or c1 <= c2):
                assert sta is not None
                out.append(Overlap(r, a, running[j], head + c1, partial(through, ctx, ka, sta[2], kb, sb)))
            elif c2 is not None:
                assert stb is not None
                out.append(Overlap(r, a, running[j], head + c2, partial(through, ctx, kb, stb[2], ka, sa)))
            # one stable, the other just started in its phase's first chain (that phase
            # starts after the first one moved)
            for kx, stx, y, ky in ((ka, sta, running[j], kb), (kb, stb, a, ka)):
                ch = in_chain.get(y)
                if stx is None or ch is None or ctx.tree.entry(ky) in ctx.tree.levels(kx):
                    continue
                d = stx[0] + ch[0] - _shared(ctx, kx, ky)
                cut = partial(_into_chain, ctx, kx, stx[2], ky, ch[2], ch[3])
                out.append(Overlap(r, a, running[j], head + d, cut))
    return out


def _through1(ctx: Ctx, k: int, s: int) -> list[WitnessStep]:
    got = ctx.drive([(k, s)])
    assert got is not None, "an operand whose phase never starts uses nothing"
    return got


def _through2(ctx: Ctx, k1: int, s1: int, k2: int, s2: int) -> list[WitnessStep]:
    got = ctx.drive([(k1, s1), (k2, s2)])
    assert got is not None, "an operand whose phase never starts uses nothing"
    return got


def _into_chain(ctx: Ctx, k1: int, s1: int, k2: int, s2: int, t2: int) -> list[WitnessStep]:
    """:func:`_through2`, cut after operand ``k2``'s ``t2``-th local step in its phase's first
    chain (which ends the run)."""
    run = _through2(ctx, k1, s1, k2, s2)
    entry = ctx.entries[ctx.tree.entry(k2) or ("", 0)]
    return run[: len(run) - len(entry) + ctx.entry_pos[k2][t2 - 1] + 1]


def _enter(ctx: Ctx, k: int) -> int:
    """The steps of the shortest run that starts operand ``k``'s phase (0: the head's)."""
    if not ctx.pending(k):
        return 0
    got = enter_targets(ctx, k)
    assert got is not None
    return got[1]


def _shared(ctx: Ctx, ka: int, kb: int) -> int:
    """The steps that the runs starting the phases of ``ka`` and ``kb`` have in common."""
    return levels_cost(ctx, set(ctx.tree.levels(ka)) & set(ctx.tree.levels(kb)))


def _entry_overlaps(
    ctx: Ctx, resources_of: dict[str, list[str]]
) -> list[tuple[tuple[str, str, str], int, Callable[[], Sequence[WitnessStep]]]]:
    """Overlaps that begin inside a phase's first chain: after the shortest run that starts
    the phase, what runs there (the others where their first chains left them, the phases
    before ended), each pair at the start of its later controller."""
    out: list[tuple[tuple[str, str, str], int, Callable[[], Sequence[WitnessStep]]]] = []
    idle = unstarted(ctx)
    for key, entry in ctx.entries.items():
        k = next((k for k in ctx.entry_pos if ctx.tree.entry(k) == key and k not in idle), None)
        if k is None:
            continue
        got = enter_targets(ctx, k)
        assert got is not None
        run = ctx.drive(sorted(got[0].items()))
        assert run is not None
        start = len(run) - len(entry)
        running: dict[str, set[str]] = {}
        for i, st in enumerate(run):
            kind, _, inst = st.label.partition("(")
            inst = inst[:-1]
            for r in resources_of.get(inst, ()):
                now = running.setdefault(r, set())
                if kind == "start":
                    if i >= start:
                        for y in now - {inst}:
                            a, b = sorted((inst, y))
                            out.append(((r, a, b), i + 1, partial(_cut, run, i + 1)))
                    now.add(inst)
                elif kind in ("stop", "done", "fail"):
                    now.discard(inst)
    return out


def _cut(run: list[WitnessStep], n: int) -> list[WitnessStep]:
    return run[:n]


def _local_users(
    local: Local,
) -> tuple[
    dict[str, tuple[int, int]], dict[str, tuple[int, int]], dict[tuple[str, str, str], tuple[int, int]]
]:
    model, lts = local.model, local.lts
    uses = {
        x: model.controller_type_of(x).uses for x in local.controllers if model.controller_type_of(x).uses
    }
    fa: dict[str, tuple[int, int]] = {}
    fs: dict[str, tuple[int, int]] = {}
    lp: dict[tuple[str, str, str], tuple[int, int]] = {}
    for s, info in enumerate(lts.states):
        d = local.dist(s)
        if d < 0:
            continue
        here = [x for x in info.running if x in uses]
        for x in here:
            if x not in fa or (d, s) < fa[x]:
                fa[x] = (d, s)
            if info.stable and (x not in fs or (d, s) < fs[x]):
                fs[x] = (d, s)
        for i, a in enumerate(sorted(here)):
            for b in sorted(here)[i + 1 :]:
                for r in set(uses[a]) & set(uses[b]):
                    key = (r, a, b)
                    if key not in lp or (d, s) < lp[key]:
                        lp[key] = (d, s)
    return fa, fs, lp
