"""The compositional engine: the checks of a root whose term is a ``,`` of independent
operands, or a ``#`` whose sides are ``,`` chains of them, decided from each operand's LTS
without their product.

:func:`compose_root` explores each operand shape once (:mod:`dcaverify.compose.structure`),
then decides each check it can decide exactly (docs/compositional.md says why each is
exact) and returns ``None`` for the others, which the caller leaves to the flat engine:

* **concurrent use**, **dead code** — local to an operand: the union of the operands'
  verdicts;
* **preemption** — a ``#`` inside an operand is local to it (the union); the root's own
  ``#`` from which side's operands can all end (:mod:`dcaverify.compose.dis`);
* **resource conflict** — pairs inside an operand from its LTS; pairs across operands
  ``a`` in one, ``b`` in another, when one runs in some stable state and the other in
  some state of its own (any interleaving of independent operands is a flat run);
* **deadlock** — every operand stuck or ended, the root not ended, one controller blocked
  (:mod:`dcaverify.compose.deadlock`);
* **non-termination**, both forms, intended or not — from the products of the operands'
  components (:mod:`dcaverify.compose.nonterm`);
* **properties** — left to the flat engine (a root with properties is not decomposed).

Witnesses are flat runs: ``start(root)``, every operand's first chain, then the local
segments of the operands involved (:class:`~dcaverify.compose.local.Component`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import partial

from dcaverify.checks.dead_code import dead_code_results
from dcaverify.checks.preemption import check_preemption
from dcaverify.checks.resource_conflict import Overlap, conflict_results
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from dcaverify.witness import pos_span
from semantics.explore import explore
from semantics.lts import LabelKind, Lts
from semantics.model import Kind, Model
from semantics.span import Span

from .context import Ctx, make_result
from .deadlock import compose_deadlock
from .dis import root_preemption
from .local import Component, Local, first_chain, renamer
from .nonterm import compose_nontermination
from .structure import Decomposition, NotDecomposable, Renaming, operand_model, renaming

__all__ = ["Composed", "compose_root"]


@dataclass(frozen=True)
class Composed:
    """What the engine decided for one root: results per check (``None``: left to the flat
    engine) and how much it explored."""

    results: Mapping[CheckName, list[CheckResult] | None]
    operands: int
    distinct: int
    states: int
    transitions: int
    sides: int = 1  # 2 for a root `L # R`


def _components(
    model: Model, dec: Decomposition, max_states: int
) -> tuple[list[Component], list[Local]] | NotDecomposable:
    reps: dict[tuple[object, ...], tuple[int, Local]] = {}
    comps: list[Component] = []
    for k, op in enumerate(dec.operands):
        found = reps.get(op.shape)
        if found is None:
            sub = operand_model(model, dec, op)
            lts = explore(sub, dec.root, max_states=max_states)
            if not lts.complete:
                return NotDecomposable(f"operand {k + 1} alone exceeds the state limit")
            init = first_chain(lts)
            if init is None:
                return NotDecomposable(f"operand {k + 1} ends or diverges in its first reaction")
            found = (k, Local(sub, lts, init, dec.chain))
            reps[op.shape] = found
        rep_k, local = found
        ren = renaming(model, dec.group, dec.operands[rep_k], op) if rep_k != k else Renaming({}, {})
        comps.append(Component(local, ren, model))
    return comps, [loc for _, loc in reps.values()]


def _translate(ctx: Ctx, k: int, r: CheckResult) -> CheckResult:
    """A local result as a result of the whole: renamed, its witness a flat run."""
    c = ctx.comps[k]
    rn = renamer(c)
    steps: list[WitnessStep] = []
    if r.steps:
        path = [s.transition for s in r.steps if s.transition is not None]
        steps = ctx.run(k, path, settle=r.check is CheckName.PREEMPTION)
    cycle = None
    if r.cycle_start is not None:
        cycle = len(steps) - (len(r.steps) - r.cycle_start)
    return replace(
        r,
        subject=rn(r.subject),
        message=rn(r.message),
        trace=tuple(s.label for s in steps),
        steps=tuple(steps),
        cycle_start=cycle,
    )


def _local_union(
    ctx: Ctx, check_name: CheckName, check: Callable[[Model, Lts], list[CheckResult]], none_text: str
) -> list[CheckResult]:
    """The union of a local check's findings over the operands (each shape checked once)."""
    out: list[CheckResult] = []
    cache: dict[int, list[CheckResult]] = {}
    for k, c in enumerate(ctx.comps):
        key = id(c.local)
        if key not in cache:
            cache[key] = check(c.local.model, c.local.lts)
        for r in cache[key]:
            if r.status is Status.PASS and r.subject == ctx.root and not r.steps:
                continue
            out.append(_translate(ctx, k, r))
    if not out:
        return [make_result(check_name, Status.PASS, ctx.root, none_text)]
    return out


def _concurrent_use(ctx: Ctx) -> list[CheckResult]:
    """Instances started while running: each operand's own (its instances are its own)."""
    found: dict[str, tuple[int, int]] = {}  # instance -> (operand, local transition)
    for k, c in enumerate(ctx.comps):
        an = c.local.an
        by: dict[str, list[int]] = {}
        for cs in c.local.lts.concurrent_starts:
            by.setdefault(cs.instance, []).append(cs.transition)
        for inst, tis in by.items():
            ti = an.nearest_transition(tis)
            if ti is not None:
                found[c.ren.path(inst)] = (k, ti)
    if not found:
        return [
            make_result(
                CheckName.CONCURRENT_USE, Status.PASS, ctx.root, "no instance is started while running"
            )
        ]
    out: list[CheckResult] = []
    for inst in sorted(found):
        k, ti = found[inst]
        c = ctx.comps[k]
        where = pos_span(ctx.model, c.ren.pos(c.local.lts.transitions[ti].pos))
        at = f" at {where}" if where is not None else ""
        msg = (
            f"`{inst}` is started{at} while it is already running: one instance cannot run twice at once "
            f"(declare a second instance of its type for the second use)"
        )
        decl = ctx.model.instances[inst].span if inst in ctx.model.instances else None
        spans = tuple(dict.fromkeys(s for s in (where, decl) if s is not None and s != Span.unknown()))
        steps = ctx.run(k, c.local.an.path_through(ti))
        out.append(make_result(CheckName.CONCURRENT_USE, Status.FAIL, inst, msg, steps, spans=spans))
    return out


def _dead_code(ctx: Ctx) -> list[CheckResult]:
    started = set(ctx.dec.chain)
    for c in ctx.comps:
        lts = c.local.lts
        started.update(
            c.ren.path(t.label.instance) for t in lts.transitions if t.label.kind is LabelKind.START
        )
    return dead_code_results(ctx.model, ctx.root, started, True)


def _resource_conflict(ctx: Ctx) -> list[CheckResult]:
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
            local_pairs[(r, a2, b2)] = (d, k, s)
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
                    head_first.setdefault((r, a, b), i + 1)
                now.add(inst)
            elif kind in ("stop", "done", "fail"):
                now.discard(inst)
    overlaps: list[Overlap] = [
        Overlap(r, a, b, n, partial(ctx.head_upto, n)) for (r, a, b), n in head_first.items()
    ]
    for r, us in users.items():
        if len(us) < 2:
            continue
        overlaps.extend(_overlaps(ctx, r, us, first_any, first_stable, local_pairs))
    return conflict_results(model, ctx.root, overlaps, True)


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


def _preemption(ctx: Ctx) -> list[CheckResult]:
    """The operands' own ``#`` composites (local to each), and the root's ``#`` if any."""
    none = "no `#` composite in the spec"
    local = _local_union(ctx, CheckName.PREEMPTION, check_preemption, none)
    if ctx.dec.dis is None:
        return local
    mine = root_preemption(ctx)
    return mine + [r for r in local if not (r.status is Status.PASS and r.message == none)]


def compose_root(
    model: Model,
    dec: Decomposition,
    only: frozenset[CheckName] | None,
    max_states: int,
    min_product: int = 0,
) -> Composed | NotDecomposable:
    """The checks of ``dec.root`` decided compositionally (see the module docstring); not
    when the product of the operands' LTS sizes is at most ``min_product`` (the flat engine
    is then cheap, and its witnesses are the reference)."""
    got = _components(model, dec, max_states)
    if isinstance(got, NotDecomposable):
        return got
    comps, locals_ = got
    prod = 1
    for c in comps:
        prod *= c.local.lts.n_states
        if prod > min_product:
            break
    if prod <= min_product:
        return NotDecomposable(
            f"small enough for the flat engine (the operands' product has at most {min_product:,} states)"
        )
    ctx = Ctx(model, dec, comps)
    want = lambda c: only is None or c in only  # noqa: E731
    results: dict[CheckName, list[CheckResult] | None] = {}
    for name in CheckName:
        if not want(name):
            continue
        if name is CheckName.DEADLOCK:
            results[name] = compose_deadlock(ctx)
        elif name is CheckName.NON_TERMINATION:
            results[name] = compose_nontermination(ctx)
        elif name is CheckName.PREEMPTION:
            results[name] = _preemption(ctx)
        elif name is CheckName.CONCURRENT_USE:
            results[name] = _concurrent_use(ctx)
        elif name is CheckName.RESOURCE_CONFLICT:
            results[name] = _resource_conflict(ctx)
        elif name is CheckName.DEAD_CODE:
            results[name] = _dead_code(ctx)
        elif name is CheckName.PROPERTY:
            results[name] = [] if not model.properties else None
    return Composed(
        results,
        operands=len(comps),
        distinct=len(locals_),
        states=sum(loc.lts.n_states for loc in locals_),
        transitions=sum(len(loc.lts.transitions) for loc in locals_),
        sides=1 if dec.dis is None else 2,
    )
