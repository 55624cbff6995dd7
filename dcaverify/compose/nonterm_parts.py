"""The parts the non-termination product is made of (:mod:`dcaverify.compose.nonterm`): per
representative operand its local components and states with the flags the product needs
(:class:`Tables`), and the kinds of combination each form of finding looks for
(:func:`combos`)."""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

from dcaverify.checks.nontermination import _throughout
from dcaverify.graph.fairness import fair_events, unfair_obligations
from dcaverify.graph.reaction import is_divergent
from dcaverify.graph.scc import sccs
from dcaverify.graph.search import backward_closure
from semantics.lts import RootStatus

from .fate import Fate, State
from .local import Local

__all__ = ["ALL", "Combo", "LoopPart", "Part", "PartKind", "Tables", "combos"]

ALL = lambda _ti: True  # noqa: E731


class PartKind(enum.Enum):
    STATE = "state"
    CYCLE = "cycle"  # a non-trivial component with a stable state
    REACTION = "reaction"  # a non-trivial component without one (a divergent reaction)


@dataclass(frozen=True)
class Part:
    """A local state or component and the flags the product needs."""

    kind: PartKind
    states: frozenset[int]
    entry: int  # where the witness enters it (a stable state unless a reaction or unstable dead end)
    dist: int
    can_ok: bool  # a ✓ end of the operand is reachable (the same for every state of a component)
    can_fail: bool  # a ✗ end is
    dead: bool  # a state without successors
    stable: bool
    ended: bool
    quiet: bool  # no fair `done` owed: none enabled (a state), a fair cycle inside (a component)
    trivial: bool  # a state in no non-trivial component
    grouped: bool  # a declared group runs throughout
    loose: bool  # a controller runs throughout that no declared group running throughout covers
    controllers: frozenset[str]  # the controllers running throughout (local paths)
    groups: frozenset[str]  # the declared groups running throughout (local paths)


@dataclass(frozen=True)
class LoopPart(Part):
    """The one flat component through both phases of nest group ``group``'s ``P :; Q``
    (P's states that can reach a ✓ end, Q's that can reach an end, and the chains between
    them), as a part of the product: it has no local states; its entry is the group's first
    configuration (the head), its cycle P's nearest ✓ end, Q's nearest end and P again."""

    group: str = ""


class Tables:
    """The parts of one representative operand (computed once per shape)."""

    def __init__(self, local: Local, root: str) -> None:
        self.local, self.root = local, root
        model, lts = local.model, local.lts
        self.fair = fair_events(model, root)
        self.declared = frozenset(g for g in model.runs_forever if g not in local.chain)
        # the local LTS is complete: the states that reach a ✓ end, and a ✗ end, of the operand
        final = local.an.final
        self.ok = backward_closure(lts, (s for s in final if lts.states[s].root is RootStatus.DONE), None)
        self.fail = backward_closure(lts, (s for s in final if lts.states[s].root is RootStatus.FAILED), None)

    @cached_property
    def parts(self) -> list[Part]:
        local, lts = self.local, self.local.lts
        an = local.an
        out: list[Part] = []
        in_cycle: set[int] = set()
        for comp in sccs(lts, None):
            in_cycle |= comp
            reach = [s for s in comp if local.dist(s) >= 0]
            if not reach:
                continue
            divergent = is_divergent(lts, comp)
            cand = reach if divergent else [s for s in reach if lts.states[s].stable]
            entry = min(cand, key=lambda s: (local.dist(s), s))
            quiet = not unfair_obligations(lts, comp, ALL, self.fair)
            out.append(
                self._part(
                    PartKind.REACTION if divergent else PartKind.CYCLE, comp, entry, quiet, False, False
                )
            )
        for s in range(lts.n_states):
            if local.dist(s) < 0:
                continue
            quiet = not (an.enabled_done[s] & self.fair)
            out.append(
                self._part(PartKind.STATE, frozenset([s]), s, quiet, s not in in_cycle, not lts.out[s])
            )
        return out

    def _part(
        self, kind: PartKind, states: frozenset[int], entry: int, quiet: bool, trivial: bool, dead: bool
    ) -> Part:
        lts, model = self.local.lts, self.local.model
        groups, ctrl = _throughout(model, lts, states, self.declared)
        controllers = frozenset(ctrl)
        loose = any(not any(c.startswith(g + ".") for g in groups) for c in controllers)
        info = lts.states[entry]
        return Part(
            kind,
            states,
            entry,
            self.local.dist(entry),
            entry in self.ok,
            entry in self.fail,
            dead,
            info.stable,
            info.root.ended,
            quiet,
            trivial,
            bool(groups),
            loose,
            controllers,
            frozenset(groups),
        )


@dataclass(frozen=True)
class Combo:
    """One way the product can hold a finding: which parts an operand may contribute (and
    which of them are *special*: a non-trivial part, or the one unstable part) and how many
    special parts a finding has."""

    allowed: Callable[[Part], bool]
    special: Callable[[Part], bool]
    count: Callable[[int], bool]
    cyclic: bool

    def accept(self, st: State, form_a: bool, fate: Fate) -> bool:
        # a component through both parts of a `:;` is not a product of local components
        return (
            not st.final
            and st.doomed(fate) == form_a
            and self.count(st.special)
            and not (self.cyclic and st.merged(fate))
        )


def combos(form_a: bool) -> list[Combo]:
    if form_a:
        return [
            # a dead end: every operand stuck or ended, the root doomed
            Combo(lambda p: p.kind is PartKind.STATE and p.dead, lambda p: not p.stable,
                   lambda n: n <= 1, False),
            # a cycle: non-trivial parts, the others trivial stable states
            Combo(lambda p: p.kind is PartKind.CYCLE or (p.kind is PartKind.STATE and p.trivial and p.stable),
                   lambda p: p.kind is PartKind.CYCLE, lambda n: n >= 1, True),
            # one operand's divergent reaction, the others frozen in stable configurations
            Combo(lambda p: p.kind is PartKind.REACTION or (p.kind is PartKind.STATE and p.stable),
                   lambda p: p.kind is PartKind.REACTION, lambda n: n == 1, True),
        ]  # fmt: skip
    return [
        # a quiescent stable configuration: no fair `done` enabled anywhere
        Combo(lambda p: p.kind is PartKind.STATE and p.stable and p.quiet, lambda p: False,
               lambda n: True, False),
        Combo(lambda p: p.quiet and (
                   p.kind is PartKind.CYCLE or (p.kind is PartKind.STATE and p.trivial and p.stable)),
               lambda p: p.kind is PartKind.CYCLE, lambda n: n >= 1, True),
        Combo(lambda p: p.kind is PartKind.REACTION or (p.kind is PartKind.STATE and p.stable),
               lambda p: p.kind is PartKind.REACTION, lambda n: n == 1, True),
    ]  # fmt: skip
