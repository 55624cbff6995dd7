"""Both forms of non-termination of a ``,`` of independent operands, from the operands' own
components (``docs/compositional.md``, "Non-termination").

The flat check (:mod:`dcaverify.checks.nontermination`) looks at the strongly connected
components and states of the root's LTS. For independent operands the root's reachable
stable configurations are the tuples of the operands' reachable stable configurations,
a chain moves one operand only, and (stable) tuple ``t`` reaches ``u`` iff every operand
reaches its part of ``u``. So the flat components are products:

* a non-trivial flat component is ``C1 × … × Ck`` where every ``Ci`` is a local
  component, at least one non-trivial and *not divergent*, the trivial ones stable states;
* or one operand's divergent reaction (a local component without stable state) with every
  other operand frozen in any reachable stable configuration (nothing else can move while
  the reaction goes on);
* a flat dead end is a tuple of local dead ends (at most one unstable).

The root can end iff every operand can, so a flat state is *doomed* iff one of its parts
is. Running throughout a product is the union of what runs throughout each part, so
"explained by `runs forever`" reads off per-part flags (some declared group runs
throughout; some controller runs throughout that no such group covers). Weak fairness is
judged in stable states only, and a fair event belongs to one operand: a product
component holds a fair cycle iff each non-trivial part does and no trivial part enables a
fair ``done``. The flat check reports, per form, the nearest unexplained and the nearest
explained finding; here a small dynamic programme over the operands (a few dozen flag
combinations) finds the nearest combination of each kind — the distance of a tuple is the
sum of its parts' local distances. The witness drives each operand to its part (the one
whose part is a reaction or unstable goes last), and the lasso's cycle is the parts' local
cycles one after the other. The entry of a non-trivial part is its nearest *stable* state,
so a witness can be a step or two longer than the flat engine's when the flat one enters
the cycle mid-reaction.

For a part of a root ``;``, ``:`` or ``:;``, "doomed" and "a component of its own" depend on
what the part's ends lead to: the part's :class:`~dcaverify.compose.fate.Fate`, which the
programme reads off per-side flags (every operand can end ✓, every operand can end, some
operand can end ✗: :class:`~dcaverify.compose.fate.State`) instead of "some operand is
doomed"; the component through both parts of a ``:;`` is :mod:`dcaverify.compose.loop`'s.
The step after which the root can no longer end ("after step N of the witness", the flat
check's words) is found by walking the witness and judging the combination after each
step; where the part's own start is already doomed it lies in the prefix, and the parts
before it (``Ctx.before``) are walked along their end runs, each with its own fate.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from dcaverify.checks.nontermination import (
    _any_cycle,
    _declaration_spans,
    recurrence_note,
    why_running,
)
from dcaverify.graph.fairness import fair_cycle
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from semantics.lts import Lts
from semantics.span import Span

from .context import Ctx
from .ending import all_end
from .fate import ROOT, Fate, State
from .local import Component
from .nonterm_fold import Pick, leaf_flags, nearest
from .nonterm_parts import ALL, Combo, LoopPart, Part, PartKind, Tables, combos
from .seq import end_targets

__all__ = ["compose_nontermination"]


def compose_nontermination(ctx: Ctx, fate: Fate = ROOT) -> list[CheckResult]:
    """Both forms for ``ctx``'s root (see the module docstring); ``fate``: what an end of
    ``ctx``'s term leads to, for a part of a root ``;``, ``:`` or ``:;``."""
    root, model = ctx.root, ctx.model
    cache: dict[int, Tables] = {}  # per exploration: operands of one shape share their tables
    for c in ctx.comps:
        if id(c.local) not in cache:
            cache[id(c.local)] = Tables(c.local, root)
    tables = [cache[id(c.local)] for c in ctx.comps]
    root_declared = any(g in model.runs_forever for g in ctx.dec.chain)
    explained: Callable[[State], bool] = lambda st: root_declared or (st.grouped and not st.loose)  # noqa: E731
    out: list[CheckResult] = []
    for form_a in (True, False):
        found: dict[bool, tuple[int, list[Pick], Combo]] = {}
        for combo in combos(form_a):
            for key, (d, parts) in nearest(ctx, tables, combo, form_a, explained, fate).items():
                if key not in found or d < found[key][0]:
                    found[key] = (d, parts, combo)
        for intended in (False, True):
            if intended in found:
                _d, parts, combo = found[intended]
                out.append(
                    _finding(ctx, tables, parts, combo.cyclic, form_a, intended, root_declared, fate, cache)
                )
    if not out:
        out.append(
            CheckResult(
                CheckName.NON_TERMINATION,
                Status.PASS,
                root,
                f"`{root}` can end from every reachable configuration, and every weakly fair run ends it",
            )
        )
    return out


def _finding(
    ctx: Ctx,
    tables: Sequence[Tables],
    picks: list[Pick],
    cyclic: bool,
    form_a: bool,
    intended: bool,
    root_declared: bool,
    fate: Fate,
    cache: dict[int, Tables],
) -> CheckResult:
    root, model = ctx.root, ctx.model
    # unstable parts (a reaction, an unstable dead end) last: nothing else moves after them
    # the operands that take part (not those a decided `#` nest group stopped), by index
    parts: dict[int, Part] = {k: p for k, p in enumerate(picks) if p is not None}
    comps = [ctx.comps[k] for k in parts]
    order = sorted(parts, key=lambda k: (not parts[k].stable, k))
    # the component through both phases of a `P :; Q` nest group is entered at the head
    entry = {k: ctx.comps[k].first_stable if isinstance(p, LoopPart) else p.entry for k, p in parts.items()}
    paths = {k: ctx.comps[k].local.an.path_to(entry[k]) for k in order}
    segments = ctx.arrange([ctx.comps[k].segment(paths[k]) for k in order])
    sealed = _sealed(ctx, tables, fate, order, paths, [len(seg) for seg in segments], cache)
    steps = [*ctx.head, *(st for seg in segments for st in seg)]  # already arranged
    cycle: list[WitnessStep] = []
    if cyclic:
        for k in order:
            comp, part, t = ctx.comps[k], parts[k], tables[k]
            if part.kind is PartKind.STATE:
                continue
            if isinstance(part, LoopPart):
                cycle.extend(_round(ctx, part.group))
                continue
            lts = comp.local.lts
            loop = (
                fair_cycle(lts, part.states, part.entry, ALL, t.fair)
                if not form_a and part.kind is PartKind.CYCLE
                else _any_cycle(lts, part.states, part.entry)
            )
            cycle.extend(comp.steps(loop))
    running = _running(comps, list(parts.values()))
    spans: list[Span | None] = []
    note = ""
    if cyclic:
        # the groups running throughout the product: each part's (the chain's in all), read
        # in the whole model, whose terms hold what the operands' sub-models cut away
        throughout: set[str] = set()
        for comp, p in zip(comps, parts.values(), strict=True):
            if isinstance(p, LoopPart):
                # nothing of the group runs throughout its rounds but itself and what is above
                throughout.update(comp.nest[: comp.nest.index(p.group) + 1])
                continue
            states = comp.local.lts.states
            throughout.update(
                comp.ren.path(g) for g in frozenset.intersection(*(states[s].running for s in p.states))
            )
        note, spans = recurrence_note(model, throughout)
    if form_a:
        when = "on any run" if not sealed else f"after step {sealed} of the witness"
        msg = f"`{root}` can never end {when}"
        if cyclic:
            if any(p.kind is PartKind.REACTION for p in parts.values()):
                msg += (
                    ": the supervisors livelock, repeating a reaction for ever with no controller event "
                    "taking part"
                )
            else:
                msg += ": the run cycles for ever"
            msg += f" ({note})" if note else ""
        else:
            stuck = any(ctx.comps[k].local.lts.states[p.entry].blocked for k, p in parts.items())
            msg += ": it gets stuck" if stuck else ": nothing more can happen"
        if running:
            msg += f"; {running}"
    elif cyclic:
        msg = f"`{root}` may never end: a weakly fair run repeats the cycle of this witness for ever"
        msg += f" ({note})" if note else ""
    else:
        msg = (
            f"`{root}` may never end: in the last configuration of this witness no controller that "
            f"`terminates` can end, so nothing has to happen"
        )
        if running:
            msg += f"; {running}"
    if not form_a:
        msg += f", although `{root}` could still end from there"
    status = Status.WARN if intended else Status.FAIL
    if intended:
        groups = _explaining(comps, list(parts.values()), root if root_declared else None)
        msg += f"; declared intended: {', '.join(f'`{g}`' for g in groups)} `runs forever`"
        spans.extend(_declaration_spans(model, groups))
    else:
        loose = sorted(
            ctx.comps[k].ren.path(c)
            for k, p in parts.items()
            for c in p.controllers
            if not any(c.startswith(g + ".") for g in p.groups)
        )
        if loose and any(model.runs_forever & set(model.descendants(root))):
            msg += "; no `runs forever` declaration covers " + ", ".join(f"`{c}`" for c in loose)
    uniq = tuple(dict.fromkeys(s for s in spans if s is not None and s != Span.unknown()))
    full = [*steps, *cycle]
    return CheckResult(
        CheckName.NON_TERMINATION,
        status,
        root,
        msg,
        tuple(s.label for s in full),
        tuple(full),
        uniq,
        intended=intended,
        cycle_start=len(steps) if cycle else None,
    )


def _sealed(
    ctx: Ctx,
    tables: Sequence[Tables],
    fate: Fate,
    order: Sequence[int],
    paths: dict[int, list[int]],
    lengths: Sequence[int],
    cache: dict[int, Tables],
) -> int:
    """The step of the witness after which the root can no longer end (0: on any run): the
    operands moved along their paths in ``order`` (their arranged segments ``lengths`` long),
    the combination judged after each step as the product judges it."""
    cur = [c.first_stable for c in ctx.comps]

    def doomed() -> bool:
        return leaf_flags(ctx, tables, cur).doomed(fate)

    if doomed():
        return _sealed_before(ctx, cache)
    at = len(ctx.head)
    for k, n in zip(order, lengths, strict=True):
        local = ctx.comps[k].local
        for i in range(local.init, len(paths[k])):
            cur[k] = local.lts.transitions[paths[k][i]].dst
            if doomed():
                return ctx.flat_index(k, i, at)
        at += n
    return 0


def _round(ctx: Ctx, g: str) -> list[WitnessStep]:
    """One round of ``P :; Q`` nest group ``g`` from its first configuration back to it: P
    driven to its nearest ✓ end, Q's first chain, Q driven to its nearest end, P's first
    chain afresh (each part's shortest run: :meth:`Ctx.arrange` writes the chains)."""
    p = all_end(ctx, ctx.tree.side_units(g, 0), ok_only=True)
    q = all_end(ctx, ctx.tree.side_units(g, 1))
    assert p is not None and q is not None, "a component through both phases"
    segs = [ctx.comps[k].to_state(s) for k, s in [*sorted(p[0].items()), *sorted(q[0].items())]]
    return [st for seg in ctx.arrange(segs) for st in seg]


def _sealed_before(ctx: Ctx, cache: dict[int, Tables]) -> int:
    """The step of the witness after which the root can no longer end, for a part whose own
    start is doomed (0: on any run): the parts before it walked along their end runs — the
    prefix of its witnesses — each judged after each step from its local states and its
    fate, as the flat check judges the states of its witness (``cache``: the operands'
    tables by their explorations, shared by the findings of one part)."""
    for j, (x, fate) in enumerate(ctx.before):
        for c in x.comps:
            if id(c.local) not in cache:
                cache[id(c.local)] = Tables(c.local, x.root)
        tables = [cache[id(c.local)] for c in x.comps]
        cur = [c.first_stable for c in x.comps]
        if _part_doomed(x, tables, cur, fate):
            # the chain into this part's start (the end of the part before) sealed it
            return x.own if j else 0
        targets = end_targets(x, ok_only=x.cond)
        assert targets is not None, "a part before another ends"
        paths = [(k, x.comps[k].local.an.path_to(s)) for k, s in targets]
        segments = x.arrange([x.comps[k].segment(path) for k, path in paths])
        at = len(x.head)
        for (k, path), seg in zip(paths, segments, strict=True):
            local = x.comps[k].local
            for i in range(local.init, len(path)):
                cur[k] = local.lts.transitions[path[i]].dst
                if _part_doomed(x, tables, cur, fate):
                    return x.flat_index(k, i, at)
            at += len(seg)
    # the chain from the end of the part before into this part's start (none: its first chain)
    return ctx.own


def _part_doomed(ctx: Ctx, tables: Sequence[Tables], cur: Sequence[int], fate: Fate) -> bool:
    """Whether no end of ``ctx``'s part that leaves the root able to end is reachable when
    each operand ``k`` is in local state ``cur[k]``. A state inside a reaction is judged at
    the reaction's end (the flat state there can end the root iff that end can: a
    reaction goes one way), and a part one of whose sides has ended has ended (a ``#``
    decided), with that side's result."""
    settled = [_settle(c.local.lts, s) for c, s in zip(ctx.comps, cur, strict=True)]
    st = leaf_flags(ctx, tables, settled)
    for side in (0, 1):
        if st.ended[side]:
            return not (fate.ok_ends if st.ok[side] else fate.fail_ends)
    return st.doomed(fate)


def _settle(lts: Lts, s: int) -> int:
    """``s``, or the end of the reaction it lies in (where the operand is stable or has ended)."""
    seen: set[int] = set()
    while s not in seen and not (lts.states[s].stable or lts.states[s].root.ended) and len(lts.out[s]) == 1:
        seen.add(s)
        s = lts.transitions[lts.out[s][0]].dst
    return s


def _running(comps: Sequence[Component], parts: list[Part]) -> str:
    """What runs throughout the combination and why it does not end (the flat wording)."""
    items: list[tuple[str, str]] = []
    reaction = any(p.kind is PartKind.REACTION for p in parts)
    for comp, p in zip(comps, parts, strict=True):
        lts, model = comp.local.lts, comp.local.model
        stable = next((s for s in sorted(p.states) if lts.states[s].stable), None)
        for c in sorted(p.controllers):
            why = why_running(model, lts, stable, c) if stable is not None else ""
            items.append((comp.ren.path(c), why))
    if not items:
        return ""
    items.sort()
    if reaction:
        return "still running, and unable to act while the reaction goes on: " + ", ".join(
            f"`{c}`" for c, _ in items
        )
    return "still running: " + ", ".join(f"`{c}` ({why})" for c, why in items)


def _explaining(comps: Sequence[Component], parts: list[Part], root: str | None) -> list[str]:
    """The innermost declared group of each controller running throughout (the flat wording)."""
    used: set[str] = set()
    every: set[str] = set() if root is None else {root}
    for comp, p in zip(comps, parts, strict=True):
        groups = set(p.groups) | ({root} if root else set())
        every |= {comp.ren.path(g) for g in p.groups}
        for c in p.controllers:
            inner = max((g for g in groups if c.startswith(g + ".")), key=lambda g: g.count("."))
            used.add(comp.ren.path(inner) if inner != root else inner)
    return sorted(used or every, key=lambda g: (g.count("."), g))
