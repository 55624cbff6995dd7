"""What every composed check of one root shares: the operands as
:class:`~dcaverify.compose.local.Component` s, the sides of a root ``#``, and the flat
witness prefix (``start(root)`` and every operand's first chain, left to right)."""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property

from dcaverify.checks.term_walk import leaves
from dcaverify.verdict import CheckName, CheckResult, Status, WitnessStep
from dcaverify.witness import pos_span
from semantics.lts import RootStatus
from semantics.model import Kind, Model, TermNode

from .fate import Fate
from .local import Component
from .structure import Decomposition
from .tree import End, Unit, ends, nest_tree

__all__ = ["Ctx", "make_result"]


def make_result(
    check: CheckName,
    status: Status,
    subject: str,
    message: str,
    steps: list[WitnessStep] | None = None,
    **kw: object,
) -> CheckResult:
    """A result whose trace is ``steps``' labels."""
    st = tuple(steps or ())
    return CheckResult(check, status, subject, message, tuple(s.label for s in st), st, **kw)  # type: ignore[arg-type]


class Ctx:
    """One decomposed root: its operands, their sides (:meth:`Decomposition.side`) and the head."""

    def __init__(
        self,
        model: Model,
        dec: Decomposition,
        comps: list[Component],
        prefix: list[WitnessStep] | None = None,
    ) -> None:
        self.model, self.root, self.comps, self.dec = model, dec.root, comps, dec
        self.sides = [dec.side(k) for k in range(len(comps))]
        self.group = dec.group
        self.w = len(dec.chain)  # the starts of the root and of the groups down to the split one
        # the flat first chain: the chain's starts, then per operand the starts of its nest
        # groups not started yet (a nest group starts just before its first leaf) and its own
        # first reaction; head_pos[k][t]: where operand k's local transition t lies in it
        # ``prefix``: for a part of a root `;`, the flat run that ends the parts before it
        # (it starts with the chain's starts)
        self.head: list[WitnessStep] = list(prefix) if prefix else comps[0].first_steps()[: self.w]
        self.own = len(prefix) if prefix else 0  # where this part's own steps begin in the head
        self.then: list[WitnessStep] = []  # the next part's first chain (set by the caller)
        self.last = False  # the last part of a root `;` or `:`: its end ends the root (caller)
        self.cond = False  # a part of a root `:` but the last: its ✗ end ends the root (caller)
        self.part = False  # a part of a root `;`, `:` or `:;` (set by the caller): its end may go on
        # the parts of the root `;`, `:` or `:;` before this one, with their fates (set by the
        # caller): where this part's start is doomed, the root's fate was sealed in their end runs
        self.before: list[tuple[Ctx, Fate]] = []
        self.head_pos: list[list[int]] = [[] for _ in comps]
        self.tree = nest_tree(model, dec)
        # an instance of an operand's subtree -> the operand (to tell whose a segment is)
        self.op_of: dict[str, int] = {
            d: k for k, op in enumerate(dec.operands) for ch in op.children for d in model.descendants(ch)
        }
        # the first chain of each phase of a sequence nest group after the first (the starts
        # of its leaves that wait for that entry, as the head has the others'), and where each
        # such leaf's first-chain steps lie in it
        self.entries: dict[tuple[str, int], list[WitnessStep]] = {}
        self.entry_pos: dict[int, list[int]] = {}
        started: dict[str, int] = {}
        pieces = _pieces(dec, comps, self.w)
        # the head in the term's order (a cluster's first chain piece by piece)
        order = dec.slots if pieces else tuple((k, 0) for k in range(len(comps)))
        at_piece: dict[int, list[list[int]]] = {k: [[] for _ in p] for k, p in pieces.items()}
        for k, j in order:
            c = comps[k]
            at = self.tree.entry(k)
            if k in pieces:
                for st in pieces[k][j]:
                    at_piece[k][j].append(len(self.head))
                    self.head.append(st)
                self.head_pos[k] = [*range(self.w), *(i for p in at_piece[k] for i in p)]
                continue
            if at is None:
                self.head_pos[k] = self._chain(c, self.head, started, 0)
            else:
                depth = c.nest.index(at[0]) + 1  # the groups down to the sequence group run
                chain = self.entries.setdefault(at, [])
                self.entry_pos[k] = self._chain(c, chain, started, depth)
        self.enter_cache: dict[int, tuple[dict[int, int], int] | None] = {}
        # a `P :; Q` nest group's P again after Q's end: its first chain, afresh
        for g in self.tree.loop:
            again = self.entries[(g, 0)] = []
            fresh: dict[str, int] = {}
            for k, c in enumerate(comps):
                if g in c.nest and self.tree.levels(k) == self.tree.levels(g):
                    self._chain(c, again, fresh, c.nest.index(g) + 1)

    def _chain(self, c: Component, out: list[WitnessStep], started: dict[str, int], depth: int) -> list[int]:
        """Append operand ``c``'s first chain to ``out`` (the head, or a phase's entry): the
        starts of its nest groups from ``depth`` down not yet started, then its own first
        reaction; where each of its local first-chain steps lies in ``out``."""
        steps = c.first_steps()
        pos = list(range(self.w)) if depth == 0 else [-1] * (self.w + depth)
        for j, g in enumerate(c.nest):
            if j < depth:
                continue
            if g not in started:
                started[g] = len(out)
                out.append(steps[self.w + j])
            pos.append(started[g])
        for st in steps[self.w + len(c.nest) :]:
            pos.append(len(out))
            out.append(st)
        return pos

    def pending(self, k: int) -> bool:
        """Whether operand ``k`` waits for a phase of a sequence nest group (not in the head)."""
        return k in self.entry_pos

    def drive(self, at: list[tuple[int, int]]) -> list[WitnessStep] | None:
        """The flat run that moves each ``(operand, local state)`` there, in this order, an
        operand that waits for a phase preceded by the shortest run that starts that phase
        (the phases before it driven to their nearest ends); ``None``: a phase never starts."""
        from .ending import enter_targets  # here: ending reads Ctx

        seq: list[tuple[int, int]] = []
        moved: set[int] = set()
        for k, s in at:
            if self.pending(k):
                got = enter_targets(self, k)
                if got is None:
                    return None
                for k2, s2 in sorted(got[0].items()):
                    if k2 not in moved:
                        moved.add(k2)
                        seq.append((k2, s2))
            if k not in moved:
                moved.add(k)
                seq.append((k, s))
        return self.witness([self.comps[k].to_state(s) for k, s in seq])

    def run(
        self, k: int, path: list[int], settle: bool = False, comp: Component | None = None
    ) -> list[WitnessStep]:
        """The flat run of operand ``k``'s local ``path`` (from its initial state), the others
        staying where their first chain left them. ``settle``: ``path`` is followed to the end
        of its reaction, and so is the flat run (for a path to the end of the first chain: the
        whole first chain of the flat LTS, every operand's part). ``comp``: ``path`` is in
        that exploration of operand ``k`` (its own, not its shape's representative)."""
        c = self.comps[k] if comp is None else comp
        if self.pending(k):
            if len(path) <= c.local.init:
                # settled at the end of its first chain: the whole chain of its phase's entry
                return self._run_pending(k, c, path, whole=settle and len(path) == c.local.init)
            steps = self._run_pending(k, c, path)
        elif settle and len(path) == c.local.init:
            return list(self.head)
        elif len(path) <= c.local.init:
            return self.head[: self.head_pos[k][len(path) - 1] + 1] if path else []
        else:
            steps = self.witness([c.segment(path)])
        end = c.local.lts.states[c.local.lts.transitions[path[-1]].dst].root
        if (
            settle
            and end.ended
            and self._alone_ends_part(k)
            and (self.last or (self.cond and end is RootStatus.FAILED))
        ):
            # the last part of a root `;` ends (or a part of a root `:` ends ✗): so does the
            # root, with its result
            kind = "done" if end is RootStatus.DONE else "fail"
            steps.extend(
                WitnessStep(f"{kind}({g})", None, None, self.model.instances[g].span)
                for g in reversed(self.dec.chain)
            )
        elif settle and end.ended and self._alone_ends_part(k):
            steps.extend(self.then)  # a part of a root `;` ends: the next one starts in the chain
        if end.ended and self.dec.dis is not None and self._alone_ends_side(k):
            # the operand's end ends its side of the root's `#` (the others where their
            # first chain left them): it decides it
            steps.extend(self.decision(self.sides[k], end is RootStatus.DONE))
        return steps

    def _run_pending(self, k: int, c: Component, path: list[int], whole: bool = False) -> list[WitnessStep]:
        """:meth:`run` for an operand that waits for a phase: the run that starts its phase
        (cut where ``path`` leaves the first chain, unless ``whole``), then its segment."""
        from .ending import enter_targets  # here: ending reads Ctx

        got = enter_targets(self, k)
        assert got is not None, "a local finding of an operand whose phase never starts"
        entry = self.entries[self.tree.entry(k) or ("", 0)]
        before = self.witness([self.comps[k2].to_state(s) for k2, s in sorted(got[0].items())])
        if whole:
            return before
        if len(path) <= c.local.init:
            # the entry chain ends ``before``: cut it after this operand's step
            cut = len(before) - len(entry) + self.entry_pos[k][len(path) - 1] + 1 if path else 0
            return before[:cut]
        segs = [self.comps[k2].to_state(s) for k2, s in sorted(got[0].items())]
        return self.witness([*segs, c.segment(path)])

    def cost(self, k: int, s: int) -> int:
        """The flat steps that operand ``k``'s segment to its local state ``s`` adds: its local
        distance, less the ends of its nest groups and of the chain that its local run shows
        when it ends (the flat run has them once, where they happen: :meth:`arrange`)."""
        c = self.comps[k]
        d = c.local.dist(s)
        return d - len(self.dec.chain) - len(c.nest) if c.local.lts.states[s].root.ended else d

    def stop_count(self, group: str, side: int) -> int:
        """How many ``stop`` s a decision of nest group ``group``'s ``#`` against ``side``
        makes when that side's parts are where their first chains left them."""
        return sum(self._running_in(u) for u in self.tree.side_units(group, side))

    def _running_in(self, u: Unit) -> int:
        if isinstance(u, str):
            first = self.tree.side_units(u, 0) if u in self.tree.seq else self.tree.parts[u]
            return 1 + sum(self._running_in(p) for p in first)
        c = self.comps[u]
        outer = {*self.dec.chain, *c.nest}
        return sum(1 for x in c.local.lts.states[c.first_stable].running if c.ren.path(x) not in outer)

    def stoppable(self, k: int) -> bool:
        """Whether operand ``k`` lies below a nest group's ``#`` (whose decision may stop it)
        or waits for a phase of a sequence nest group (it does not run before)."""
        return any(g in self.tree.dis for g in self.comps[k].nest) or self.pending(k)

    def _alone_ends_part(self, k: int) -> bool:
        """Whether operand ``k``'s end, the others not ended, ends the whole (``,``) term."""
        ups = ends(self.tree, {}, k, True)
        if ups and ups[-1].enter is not None:
            return False
        top: Unit = ups[-1].group if ups else k
        return top not in self.tree.parent and len(self.tree.top) == 1

    def _alone_ends_side(self, k: int) -> bool:
        """Whether operand ``k``'s end, the others not ended, ends its root side."""
        ups = ends(self.tree, {}, k, True)
        if ups and ups[-1].enter is not None:
            return False
        top: Unit = ups[-1].group if ups else k
        if top in self.tree.parent:
            return False
        return sum(1 for u in self.tree.top if self.tree.side[u] == self.tree.side[top]) == 1

    def arrange(self, parts: list[list[WitnessStep]]) -> list[list[WitnessStep]]:
        """Local segments placed one after the other, with the nest groups' ends as the flat
        run has them (:mod:`dcaverify.compose.tree`): each operand's local run ends every
        nest group above it when it ends; only the ends that really follow are kept — a
        ``,`` group's where its last part ends, ✓ iff every part ended ✓ (§4.2, ``P , Q``); a
        ``#`` group's where every part of one side has ended, after the ``stop`` s of what
        runs of the other side."""
        tree = self.tree
        if not tree.parts:
            return parts
        running = set(self._head_running)
        ended: dict[Unit, bool] = {}
        out: list[list[WitnessStep]] = []
        for part in parts:
            seg: list[WitnessStep] = []
            k: int | None = None
            done_nest = False
            local_ends = {_split_label(st.label)[1]: st for st in part}
            for st in part:
                kind, inst = _split_label(st.label)
                if inst in tree.parts and kind in ("done", "fail"):
                    if not done_nest and k is not None:
                        done_nest = True  # the rest of this chain's nest ends are local
                        for e in ends(tree, ended, k, kind == "done"):
                            seg.extend(self._group_end(e, running, local_ends.get(e.group, st)))
                    continue
                if k is None:
                    k = self.op_of.get(inst)
                seg.append(st)
                _track(running, kind, inst)
            out.append(seg)
        return out

    @cached_property
    def _head_running(self) -> frozenset[str]:
        """What runs at the end of the head (each witness's segments start there)."""
        running: set[str] = set()
        for st in self.head:
            _track(running, *_split_label(st.label))
        return frozenset(running)

    def _group_end(self, e: End, running: set[str], like: WitnessStep) -> list[WitnessStep]:
        """The flat steps of nest group ``e.group``'s end: a ``#`` group's ``stop`` s of the
        losing side (post-order, the abort rule), then its ``done``/``fail``."""
        out: list[WitnessStep] = []
        if e.enter is not None:
            # a sequence group's next phase starts in the same chain
            entry = self.entries[(e.group, e.enter)]
            for st in entry:
                _track(running, *_split_label(st.label))
            return list(entry)
        if e.winner is not None:
            node = self.tree.dis[e.group]
            self._stops(e.group, node.right if e.winner == 0 else node.left, running, out)
        out.append(replace(like, label=f"{'done' if e.ok else 'fail'}({e.group})"))
        running.discard(e.group)
        return out

    def decision(self, side: int, ok: bool) -> list[WitnessStep]:
        """The end of the decision's chain once every operand of ``side`` has ended (the others
        where their first chain left them): :meth:`stops`, then what the end of the ``#``
        leads to in the same chain — ``done``/``fail`` of the split group (the winner's
        result, ``ok``) and of each group above it, or, for a part of a root ``;`` (a ``:``
        whose winner ended ✓) that is not the last, the next part's first chain (§4.2)."""
        out = self.stops(side)
        if self.part and not self.last and (ok or not self.cond):
            out.extend(self.then)
            return out
        end = "done" if ok else "fail"
        for g in reversed(self.dec.chain):
            out.append(WitnessStep(f"{end}({g})", None, None, self.model.instances[g].span))
        return out

    def stops(self, side: int) -> list[WitnessStep]:
        """``stop`` of every instance of the side other than ``side`` that runs where its
        operands' first chains left them (post-order, left to right: the abort rule)."""
        running: set[str] = set()
        losers = [k for k, s in enumerate(self.sides) if s != side and not self.pending(k)]
        for k in losers:
            c = self.comps[k]
            running.update(c.ren.path(x) for x in c.local.lts.states[c.first_stable].running)
        out: list[WitnessStep] = []
        dis = self.dec.dis
        assert dis is not None, "only for a `#` (the root's, or a part of a root `;` or `:`)"
        # the losing side's whole term (its operands may be nested groups' leaves)
        self._stops(self.group, dis.left if side == 1 else dis.right, running, out)
        return out

    def _stops(self, group: str, term: TermNode, running: set[str], out: list[WitnessStep]) -> None:
        model = self.model
        for leaf in leaves(term):
            path = f"{group}.{leaf.child}"
            if path not in running:
                continue
            running.discard(path)
            if model.instances[path].kind is Kind.GROUP:
                sub = model.term_of(path)
                if sub is not None:
                    self._stops(path, sub, running, out)
            out.append(WitnessStep(f"stop({path})", None, leaf.pos, pos_span(model, leaf.pos)))

    def flat_index(self, k: int, t: int, at: int) -> int:
        """Steps of the flat witness up to operand ``k``'s local transition ``t`` (its segment
        placed at flat step ``at``)."""
        init = self.comps[k].local.init
        if t < init:
            return self.head_pos[k][t] + 1
        return at + t - init + 1

    def head_upto(self, n: int) -> list[WitnessStep]:
        return self.head[:n]

    def through_states(self, at: list[tuple[Component, int]]) -> list[WitnessStep]:
        """The flat run that moves each ``(operand, local state)`` there, in this order (no
        operand that waits for a phase: :meth:`drive`)."""
        return self.witness([c.to_state(s) for c, s in at])

    def witness(self, parts: list[list[WitnessStep]]) -> list[WitnessStep]:
        """The head, then the segments in this order (:meth:`arrange`)."""
        out = list(self.head)
        for p in self.arrange(parts):
            out.extend(p)
        return out


def _split_label(label: str) -> tuple[str, str]:
    """``kind(instance)`` -> (kind, instance); a τ or world label: (label, "")."""
    kind, paren, inst = label.partition("(")
    return (kind, inst[:-1]) if paren else (label, "")


def _track(running: set[str], kind: str, inst: str) -> None:
    if kind == "start":
        running.add(inst)
    elif kind in ("done", "fail", "stop"):
        running.discard(inst)


def _pieces(dec: Decomposition, comps: list[Component], w: int) -> dict[int, list[list[WitnessStep]]]:
    """Where a cluster of operands that interact (one operand, :attr:`Operand.members`)
    has operands that do not stand next to each other in the term, its first reaction split
    into theirs (it reacts them left to right, each step at a term position of one), so that
    the head can have them in the term's order (:attr:`Decomposition.slots`); ``{}`` when no
    cluster is apart."""
    out: dict[int, list[list[WitnessStep]]] = {}
    if not any(j for _k, j in dec.slots):
        return out
    for k, op in enumerate(dec.operands):
        if not op.members:
            continue
        split: list[list[WitnessStep]] = [[] for _ in op.members]
        j = 0
        for st in comps[k].first_steps()[w:]:
            mine = [i for i, at in enumerate(op.members) if st.pos in at]
            j = mine[0] if mine else j  # a step at no position of its own: the reaction it is in
            split[j].append(st)
        out[k] = split
    return out
