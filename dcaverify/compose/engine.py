"""The compositional engine: the checks of a root whose term is a ``,`` of independent
operands, or a ``#`` whose sides are ``,`` chains of them (or a ``;`` or ``:`` of such
chains and such ``#`` s, part by part: :mod:`dcaverify.compose.seq`), decided from each
operand's LTS without their product.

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
* **properties** — ``never``/``always``/``only after`` over one operand's instances from
  that operand, ``never``/``always`` over several operands' from their valuations
  (:mod:`dcaverify.compose.props`); the others to the flat engine, with the reason in
  :attr:`Composed.note`.

Witnesses are flat runs: ``start(root)``, every operand's first chain, then the local
segments of the operands involved (:class:`~dcaverify.compose.local.Component`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import assert_never

from dcaverify.checks.dead_code import dead_code_results
from dcaverify.checks.preemption import check_preemption
from dcaverify.checks.resource_conflict import conflict_results
from dcaverify.checks.term_walk import nodes
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from dcaverify.witness import pos_span
from semantics.explore import explore
from semantics.lts import LabelKind, Lts
from semantics.model import Bin, Kind, Model
from semantics.operators import Op
from semantics.printer import show_term
from semantics.span import Span
from semantics.syntax import RunsForever

from .conflict import overlaps
from .context import Ctx, make_result
from .deadlock import compose_deadlock
from .dis import nested_preemption, root_preemption
from .ending import unstarted
from .fate import ROOT, Fate
from .local import Component, Local, first_chain, renamer
from .loop import loop_fates, through_both
from .nonterm import compose_nontermination
from .props import compose_part_properties, compose_properties
from .seq import end_run, ends, follow_up, merge, started_leaves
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
    #: the operators the root's term was split along, as the report names them
    split: str = "`,`"
    #: the product of the operands' LTS sizes (at most 10**18): what the flat LTS would be
    product: int = 0
    #: check -> why the engine left it to the flat engine (where that is not plain)
    fallback: Mapping[str, str] = field(default_factory=dict)

    @property
    def note(self) -> str:
        """The fall-backs in words ("" when every check was decided or none needs a why)."""
        if not self.fallback:
            return ""
        return "left to the flat engine: " + "; ".join(f"{c} ({why})" for c, why in self.fallback.items())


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
                return NotDecomposable(f"operand {k + 1} alone exceeds the state limit", too_large=True)
            init = first_chain(lts)
            if init is None:
                return NotDecomposable(f"operand {k + 1} ends or diverges in its first reaction")
            if init < len(dec.chain) + len(op.nest):
                return NotDecomposable(f"operand {k + 1}'s first reaction does not start its groups")
            found = (k, Local(sub, lts, init, dec.chain))
            reps[op.shape] = found
        rep_k, local = found
        ren = renaming(model, dec.group, dec.operands[rep_k], op) if rep_k != k else Renaming({}, {})
        comps.append(Component(local, ren, model, op.nest))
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
    idle = unstarted(ctx)
    for k, c in enumerate(ctx.comps):
        if k in idle:
            continue  # its phase never starts: nothing of it happens (dead code says so)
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
    idle = unstarted(ctx)
    for k, c in enumerate(ctx.comps):
        if k in idle:
            continue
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


def _started(ctx: Ctx) -> set[str]:
    started = set(ctx.dec.chain)
    idle = unstarted(ctx)
    for k, c in enumerate(ctx.comps):
        if k in idle:
            continue
        lts = c.local.lts
        started.update(
            c.ren.path(t.label.instance) for t in lts.transitions if t.label.kind is LabelKind.START
        )
    return started


_NO_DIS = "no `#` composite in the spec"


def _preemption(ctx: Ctx, covered: set[str]) -> list[CheckResult]:
    """The operands' own ``#`` composites (local to each), those of groups that no operand
    runs (outside ``covered``), and the root's ``#`` if any."""
    local = _local_union(ctx, CheckName.PREEMPTION, check_preemption, _NO_DIS)
    # the `#` s in the terms of operands whose phase never starts
    also = frozenset(
        f"{ctx.dec.operands[k].parent(ctx.group)}: {show_term(n)}"
        for k in unstarted(ctx)
        for n in nodes(ctx.dec.operands[k].term)
        if isinstance(n, Bin) and n.op is Op.DIS
    )
    unreached = _unreached_composites(ctx, covered, also)
    if unreached:
        local = [*(r for r in local if not (r.status is Status.PASS and r.message == _NO_DIS)), *unreached]
    mine = nested_preemption(ctx)
    if ctx.dec.dis is not None:
        mine = root_preemption(ctx) + mine
    if not mine:
        return local
    return mine + [r for r in local if not (r.status is Status.PASS and r.message == _NO_DIS)]


def _covered(ctx: Ctx) -> set[str]:
    """The instances that ``ctx``'s operands run (the chain, nest groups, their subtrees)."""
    covered: set[str] = set(ctx.dec.chain)
    idle = unstarted(ctx)
    for k, op in enumerate(ctx.dec.operands):
        if k in idle:
            continue  # never started: its composites are reached by no run
        covered.update(op.nest)
        for child in op.children:
            covered.update(ctx.model.descendants(child))
    return covered


def _unreached_composites(
    ctx: Ctx, covered: set[str], also: frozenset[str] = frozenset()
) -> list[CheckResult]:
    """The ``#`` composites of group instances outside ``covered`` (children of the split
    group or of a nest group that its term never names, or of a part of a `;` that never
    starts), and those with a subject in ``also`` (the split group's own ``#`` s in a part of a
    `;` that never starts): never reached, in the flat check's words (its verdicts on a
    composite that no run starts do not depend on the LTS)."""
    model = ctx.model
    idle = {
        g
        for g in model.descendants(ctx.root)
        if g not in covered and model.instances[g].kind is Kind.GROUP and model.term_of(g) is not None
    }
    if not idle and not also:
        return []
    lts = ctx.comps[0].local.lts
    return [
        r for r in check_preemption(model, lts) if r.subject.split(": ", 1)[0] in idle or r.subject in also
    ]


def _decide(
    ctx: Ctx, name: CheckName, max_states: int, covered: set[str], fate: Fate = ROOT
) -> list[CheckResult] | str | None:
    """One check of one decomposed term (a root's, or a part of a root `;`, with what its
    ends lead to: ``fate``): its verdicts, ``None`` (left to the flat engine), or why it is
    left to the flat engine."""
    if name is CheckName.DEADLOCK:
        return compose_deadlock(ctx)
    if name is CheckName.NON_TERMINATION:
        return compose_nontermination(ctx, fate)
    if name is CheckName.PREEMPTION:
        return _preemption(ctx, covered)
    if name is CheckName.CONCURRENT_USE:
        return _concurrent_use(ctx)
    if name is CheckName.RESOURCE_CONFLICT:
        found = overlaps(ctx)
        if found is None:
            return "a resource with many users in phases of a sequence nest group"
        return conflict_results(ctx.model, ctx.root, found, True)
    if name is CheckName.DEAD_CODE:
        return dead_code_results(ctx.model, ctx.root, _started(ctx), True)
    if name is CheckName.PROPERTY:
        return compose_properties(ctx, max_states)
    assert_never(name)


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
    if dec.phases:
        return _compose_sequence(model, dec, only, max_states, min_product)
    got = _components(model, dec, max_states)
    if isinstance(got, NotDecomposable):
        return got
    comps, locals_ = got
    if _capped_product(c.local.lts.n_states for c in comps) <= min_product:
        return NotDecomposable(
            f"small enough for the flat engine (the operands' product has at most {min_product:,} states)"
        )
    ctx = Ctx(model, dec, comps)
    results: dict[CheckName, list[CheckResult] | None] = {}
    fallback: dict[str, str] = {}
    covered = _covered(ctx)
    for name in CheckName:
        if only is None or name in only:
            got_r = _decide(ctx, name, max_states, covered)
            if isinstance(got_r, str):
                fallback[name.value] = got_r
            results[name] = None if isinstance(got_r, str) else got_r
    return Composed(
        results,
        operands=len(comps),
        distinct=len(locals_),
        states=sum(loc.lts.n_states for loc in locals_),
        transitions=sum(len(loc.lts.transitions) for loc in locals_),
        sides=1 if dec.dis is None else 2,
        split=("`,`" if dec.dis is None else "`#` and `,`")
        + (", nested `#`" if ctx.tree.has_dis else "")
        + (", nested `;`" if ctx.tree.seq else ""),
        product=_capped_product(c.local.lts.n_states for c in comps),
        fallback=fallback,
    )


def _compose_sequence(
    model: Model,
    dec: Decomposition,
    only: frozenset[CheckName] | None,
    max_states: int,
    min_product: int,
) -> Composed | NotDecomposable:
    """A root ``P1 ; … ; Pm`` (or ``P1 : … : Pm``, or ``P :; Q``) from its parts
    (:mod:`dcaverify.compose.seq`): each reachable part decided with the end runs (✓-end
    runs) of the parts before it as its witnesses' prefix. ``P :; Q`` is ``P : Q`` whose Q
    ends into P's first chain again (round one holds every shortest witness); its
    non-termination adds the component through both parts (:mod:`dcaverify.compose.loop`)."""
    joint = ":;" if dec.loop else ":" if dec.cond else ";"
    ctxs: list[Ctx] = []
    locals_: list[Local] = []
    prefix: list[WitnessStep] | None = None
    stuck = False  # some part never ends: the later ones never start
    for i, part in enumerate(dec.phases):
        got = _components(model, part, max_states)
        if isinstance(got, NotDecomposable):
            return NotDecomposable(f"part {i + 1} of `{joint}`: {got.reason}")
        ctx = Ctx(model, part, got[0], prefix)
        if ctxs and prefix is not None:
            ctxs[-1].then = ctx.head[len(prefix) :]
        ctxs.append(ctx)
        locals_.extend(got[1])
        ctx.part = True
        # the last part's end ends the root (for `:;`: starts the first again)
        ctx.last = i == len(dec.phases) - 1 and not dec.loop
        ctx.cond = dec.cond and i < len(dec.phases) - 1
        prefix = end_run(ctx, ok_only=dec.cond)
        if prefix is None:
            stuck = True
            break
    if dec.loop and len(ctxs) == 2:
        ctxs[1].then = ctxs[0].head[ctxs[0].w :]  # Q's end: P's first chain again (fresh)
    size = min(sum(_capped_product(c.local.lts.n_states for c in x.comps) for x in ctxs), 10**18)
    if size <= min_product:
        return NotDecomposable(
            f"small enough for the flat engine (the parts' products have at most {min_product:,} states)"
        )
    covered: set[str] = set().union(*(_covered(x) for x in ctxs))
    results: dict[CheckName, list[CheckResult] | None] = {}
    fallback: dict[str, str] = {}
    # a property of a group in a part that never starts is decided too (it holds vacuously
    # or is violated in the configurations where nothing of it runs)
    below = set(model.descendants(dec.root))
    has_props = any(p.group in below and not isinstance(p.decl.prop, RunsForever) for p in model.properties)
    fates: list[Fate]
    if dec.loop:
        fates = loop_fates(ctxs)
    elif dec.cond:
        fates = _cond_fates(dec, ctxs)
    else:
        # a part after which some part never ends: nothing in it can end the root
        fates = [Fate(False, False) if stuck and i < len(ctxs) - 1 else ROOT for i in range(len(ctxs))]
    for i, x in enumerate(ctxs):
        x.before = list(zip(ctxs[:i], fates[:i], strict=True))
    for name in CheckName:
        if only is not None and name not in only:
            continue
        if name is CheckName.PROPERTY:
            got_p = compose_part_properties(ctxs, dec.phases, max_states) if has_props else []
            results[name] = None if isinstance(got_p, str) else got_p
            if isinstance(got_p, str):
                fallback[name.value] = got_p
            continue
        if name is CheckName.DEAD_CODE:
            started = set().union(*(_started(x) for x in ctxs))
            results[name] = dead_code_results(model, dec.root, started, True)
            continue
        if name is CheckName.PREEMPTION and len(ctxs) < len(dec.phases):
            # the split group's own `#` s in the parts that never start
            also = frozenset(
                f"{dec.group}: {show_term(n)}"
                for part in dec.phases[len(ctxs) :]
                for n in _own_composites(dec.group, part)
            )
            extra = _unreached_composites(ctxs[0], covered | set(model.descendants(dec.root)), also)
        else:
            extra = []
        if name is CheckName.RESOURCE_CONFLICT:
            each = [overlaps(x) for x in ctxs]
            if any(got_o is None for got_o in each):
                results[name] = None
                continue
            found = [o for got_o in each if got_o is not None for o in got_o]
            results[name] = conflict_results(model, dec.root, found, True)
            continue
        parts: list[list[CheckResult]] = []
        everything = set(model.descendants(dec.root))
        for i, x in enumerate(ctxs):
            # the groups that no part runs are reported once, with the first part
            seen = covered if i == 0 else everything
            got_r = _decide(x, name, max_states, seen, fates[i])
            if not isinstance(got_r, list):
                parts = []
                results[name] = None
                break
            parts.append(got_r)
        else:
            if extra:
                parts.append(extra)
            if name is CheckName.NON_TERMINATION and dec.loop:
                parts.append(through_both(ctxs))
            merged = merge(name, dec.root, parts)
            if name is CheckName.PREEMPTION:
                begun = started_leaves(ctxs)
                merged = [follow_up(model, dec.group, r, begun) for r in merged]
            results[name] = merged
    return Composed(
        results,
        operands=sum(len(x.comps) for x in ctxs),
        distinct=len(locals_),
        states=sum(loc.lts.n_states for loc in locals_),
        transitions=sum(len(loc.lts.transitions) for loc in locals_),
        split=f"`{joint}`{', `#`' if any(p.dis is not None for p in dec.phases) else ''} and `,`"
        + (", nested `#`" if any(x.tree.has_dis for x in ctxs) else "")
        + (", nested `;`" if any(x.tree.seq for x in ctxs) else ""),
        product=size,
        fallback=fallback,
    )


def _own_composites(group: str, part: Decomposition) -> list[Bin]:
    """The ``#`` composites of ``group``'s own term in ``part``: the part's own ``#`` (a
    watchdog around the phase) and those inside its operands that ``group`` runs directly."""
    own = [n for op in part.operands if op.parent(group) == group for n in nodes(op.term)]
    if part.dis is not None:
        own.append(part.dis)
    return [n for n in own if isinstance(n, Bin) and n.op is Op.DIS]


def _cond_fates(dec: Decomposition, ctxs: list[Ctx]) -> list[Fate]:
    """For a root ``P1 : … : Pm`` (the reached parts ``ctxs``): per part, what its ends lead
    to. A ✗ end ends the root; a ✓ end goes on into the next part, from whose start the root
    can end iff that part can end ✗, or end ✓ and the root can end from the start of the
    one after (the last part: any end). The last reached part of a shorter list cannot end
    ✓ (the next never starts)."""
    kinds = [ends(x) for x in ctxs]
    n = len(ctxs)
    can_end = [False] * n  # from the part's start, some run ends the root
    for i in reversed(range(n)):
        ok, fail = kinds[i]
        if i == n - 1:
            can_end[i] = (ok or fail) if n == len(dec.phases) else fail
        else:
            can_end[i] = fail or (ok and can_end[i + 1])
    fates = [Fate(ok_ends=can_end[i + 1]) for i in range(n - 1)]
    fates.append(ROOT if n == len(dec.phases) else Fate(ok_ends=False))
    return fates


def _capped_product(sizes: Iterable[int], cap: int = 10**18) -> int:
    out = 1
    for n in sizes:
        out = min(out * n, cap)
    return out
