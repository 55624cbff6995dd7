"""Resource conflict of a decomposed root: the overlaps of two users of one resource.

Two controllers of one operand overlap where they do in its LTS. A controller ``a`` of one
operand and ``b`` of another overlap exactly when one runs in some stable local
configuration and the other in some local state (chain states included): drive the first
operand there, then the second (any interleaving of independent operands is a flat run);
the shortest such run is the cheaper of the two orders. Overlaps inside the flat first
chain are read off the head itself. ``docs/compositional.md``, "Per check".
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

from dcaverify.checks.resource_conflict import Counted, Overlap
from dcaverify.verdict import WitnessStep
from semantics.model import Kind

from .conflict_count import COUNT_ABOVE, User, counted, cross_total
from .context import Ctx
from .local import Local

__all__ = ["overlaps"]


def overlaps(ctx: Ctx) -> list[Overlap | Counted]:
    """Every overlap of two users of a resource that ``ctx``'s operands can reach (the
    nearest run to each, pair by pair), or, for a resource with more than
    :data:`~dcaverify.compose.conflict_count.COUNT_ABOVE` pairs, their count and the nearest
    (:class:`Counted`); :func:`conflict_results` states the verdicts."""
    model = ctx.model
    # per controller that uses something: (component, nearest any state, nearest stable state)
    first_any: dict[str, tuple[int, int, int]] = {}  # ctrl -> (dist, comp, state)
    first_stable: dict[str, tuple[int, int, int]] = {}
    local_pairs: dict[tuple[str, str, str], tuple[int, int, int]] = {}  # (r, a, b) -> (dist, comp, state)
    seen: dict[
        int,
        tuple[
            dict[str, tuple[int, int]],
            dict[str, tuple[int, int]],
            dict[tuple[str, str, str], tuple[int, int]],
        ],
    ] = {}
    for k, c in enumerate(ctx.comps):
        key = id(c.local)
        if key not in seen:
            seen[key] = _local_users(c.local)
        fa, fs, lp = seen[key]
        for x, (d, s) in fa.items():
            first_any[c.ren.path(x)] = (d, k, s)
        for x, (d, s) in fs.items():
            first_stable[c.ren.path(x)] = (d, k, s)
        for (r, a, b), (d, s) in lp.items():
            a2, b2 = sorted((c.ren.path(a), c.ren.path(b)))
            local_pairs[(c.ren.resource(r), a2, b2)] = (d, k, s)
    users: dict[str, list[str]] = {}
    for x in model.descendants(ctx.root):
        if model.instances[x].kind is Kind.CONTROLLER:
            for r in model.controller_type_of(x).uses:
                users.setdefault(r, []).append(x)

    # overlaps inside the flat first chain (a prefix of every run): the head's own prefix
    # (a pair starts to overlap when its later controller starts)
    head_first: dict[tuple[str, str, str], int] = {}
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
    found: list[Overlap | Counted] = []
    for r, us in users.items():
        if len(us) < 2:
            continue
        heads = [
            Overlap(r, a, b, n, partial(ctx.head_upto, n)) for (rr, a, b), n in head_first.items() if rr == r
        ]
        users_of_r = [
            User(x, first_any[x][1], first_any[x][0], _dist(first_stable.get(x)))
            for x in us
            if x in first_any
        ]
        if cross_total(users_of_r) + len(heads) + len(local_pairs) <= COUNT_ABOVE:
            found.extend(heads)
            found.extend(_overlaps(ctx, r, us, first_any, first_stable, local_pairs))
        else:
            found.append(_counted(ctx, r, users_of_r, heads, first_any, first_stable, local_pairs))
    return found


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
            explicit[(a, b)] = (head + d, partial(ctx.through_states, [(ctx.comps[k], s)]))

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
) -> list[Overlap]:
    """The pairs of ``r``'s users that overlap: inside one operand (from its LTS), or across
    two — ``a`` in some stable state of its operand and ``b`` in some state of its own,
    either order (the cheaper one is the shortest flat run to the overlap)."""
    out: list[Overlap] = []
    head = len(ctx.head)
    for (rr, a, b), (d, k, s) in local_pairs.items():
        if rr == r:
            c = ctx.comps[k]
            out.append(Overlap(r, a, b, head + d, partial(ctx.through_states, [(c, s)])))
    running = sorted(x for x in us if x in first_any)
    anys = [first_any[x] for x in running]
    stables = [first_stable.get(x) for x in running]
    through = _through2
    for i, a in enumerate(running):
        da, ka, sa = anys[i]
        sta = stables[i]
        for j in range(i + 1, len(running)):
            db, kb, sb = anys[j]
            if ka == kb:
                continue
            stb = stables[j]
            # a stable, then b anywhere; or b stable, then a anywhere
            c1 = sta[0] + db if sta is not None else None
            c2 = stb[0] + da if stb is not None else None
            if c1 is not None and (c2 is None or c1 <= c2):
                assert sta is not None
                out.append(Overlap(r, a, running[j], head + c1, partial(through, ctx, ka, sta[2], kb, sb)))
            elif c2 is not None:
                assert stb is not None
                out.append(Overlap(r, a, running[j], head + c2, partial(through, ctx, kb, stb[2], ka, sa)))
    return out


def _through2(ctx: Ctx, k1: int, s1: int, k2: int, s2: int) -> list[WitnessStep]:
    return ctx.through_states([(ctx.comps[k1], s1), (ctx.comps[k2], s2)])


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
