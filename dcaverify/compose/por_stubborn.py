"""Stubborn sets of controller events (Valmari), from the term structure and the reactions.

:class:`Stubborn` computes, for a stable configuration, a set ``T`` of controller events
such that exploring only the enabled events of ``T`` keeps every reachable deadlock
(a stable configuration with no controller event), and keeps its distance: Valmari's
conditions for the *strong* stubborn sets of deadlock preservation,

* **D1** — for ``t`` in ``T`` and any sequence ``u`` of events outside ``T``: if ``u t``
  runs from ``s``, so does ``t u``, to the same configuration, each event with the same
  reaction (so the two runs have the same length, chains included);
* **D2** — ``T`` holds an enabled *key* event that no sequence of events outside ``T``
  disables,

are met by construction. ``T`` is a set of running controllers (all their events); it
is closed under these rules, each conservative:

* **scope** — an enabled event's reaction (read from :class:`~semantics.reaction_memo.ReactionMemo`)
  changes nodes; the *scope nodes* are the nodes left running above them (the first
  unchanged ancestor of each changed node, of each leaf of the event's controller and of
  each instance its labels name; and a ``:;`` whose both sides it touched, since a restart
  can change and restore a subtree within one reaction). Every controller running in the
  subtree of a scope node joins ``T``: only they can change that subtree, and what the
  reaction does depends on that subtree alone (above the scope the walk only passes
  running nodes it leaves running, §4.2);
* **abort** — for each ``#`` above a scope node, the controllers running on its other
  side join ``T`` (that side ending aborts this one);
* **data** — a feed (§4.4) whose source or activator the reaction changes makes the fed
  port's controller join ``T`` (or, while it is not running, every controller that could
  start it); a controller of ``T`` blocked on an unfed port brings every controller that
  could start a leaf of a feed of that port (a disabled event of ``T`` stays disabled
  outside ``T``);
* **shared controllers** — a controller bound to several leaves (concurrent use) brings
  the controllers that could start its other leaves and those on the other side of every
  ``#`` above them;
* **key** — if every enabled event of ``T`` is a ``done`` with needed inputs, the feeds
  that feed one of them now are protected: the controllers that could stop their leaves
  join ``T``.

"Could start leaf ``l``" is: every controller running below the lowest running
ancestor of ``l`` (a running node that is not dirty is not walked into, so nothing else
reaches ``l``); an ended leaf with no ``:;`` above it never runs again. A divergent
reaction, a reaction that ends the root, or a group bound to several leaves (whose one
region several parents share) make ``T`` every enabled event: no reduction there.
"""

from __future__ import annotations

from dataclasses import dataclass

from semantics.reaction_memo import Outcome, ReactionMemo
from semantics.terms import K_CTRL, K_DIS, K_REC, RUNNING, Layout

__all__ = ["Event", "Stubborn", "Tables"]

#: A controller event: (instance index, ``done``?).
Event = tuple[int, bool]


@dataclass(frozen=True)
class Tables:
    """Static facts of one layout that the closure asks about: per node its parent across
    regions (``-1`` above the root) and its ancestors (itself included); per node the
    other sides of the ``#`` nodes above it; per port its feeds; whether some group is bound
    to several leaves (then nothing is reduced)."""

    parent: tuple[int, ...]
    anc: tuple[frozenset[int], ...]
    dis_other: tuple[tuple[int, ...], ...]
    rec_above: tuple[bool, ...]
    port_feeds: dict[str, tuple[int, ...]]  # port -> indices into layout.feeds
    feed_owner: tuple[int, ...]  # per feed: the instance whose input it feeds
    shared_group: bool

    @staticmethod
    def of(lay: Layout) -> Tables:
        n = lay.size
        parent = [-1] * n
        shared_group = False
        for m in range(n):
            if lay.up[m] >= 0:
                parent[m] = lay.up[m]
            elif lay.owner[m] >= 0:
                leaves = lay.inst_leaves[lay.owner[m]]
                parent[m] = leaves[0] if leaves else -1
                shared_group = shared_group or len(leaves) > 1
        anc: list[frozenset[int]] = []
        dis_other: list[tuple[int, ...]] = []
        rec_above: list[bool] = []
        # Regions are laid out after the region holding their group's leaf and in pre-order
        # within, so a parent always comes before its children.
        for m in range(n):
            p = parent[m]
            if p < 0:
                anc.append(frozenset((m,)))
                dis_other.append(())
                rec_above.append(False)
                continue
            anc.append(anc[p] | {m})
            other: tuple[int, ...] = ()
            if lay.kind[p] == K_DIS:
                other = (lay.right[p] if lay.left[p] == m else lay.left[p],)
            dis_other.append(dis_other[p] + other)
            rec_above.append(rec_above[p] or lay.kind[p] == K_REC)
        port_feeds: dict[str, list[int]] = {}
        for i, f in enumerate(lay.feeds):
            port_feeds.setdefault(f.port, []).append(i)
        index = {p: i for i, p in enumerate(lay.instances)}
        return Tables(
            parent=tuple(parent),
            anc=tuple(anc),
            dis_other=tuple(dis_other),
            rec_above=tuple(rec_above),
            port_feeds={p: tuple(v) for p, v in port_feeds.items()},
            feed_owner=tuple(index[f.port.rsplit(".", 1)[0]] for f in lay.feeds),
            shared_group=shared_group,
        )


class _All(Exception):
    """The closure gave up: every enabled event is stubborn."""


class Stubborn:
    """The stubborn sets of one stable configuration (``config``, its status ``vec``, the
    fed ports, the enabled events). Outcomes are computed through ``memo`` and kept, so
    that the explorer reuses them for the successors."""

    def __init__(
        self,
        lay: Layout,
        tab: Tables,
        memo: ReactionMemo,
        config: int,
        vec: bytes,
        fed: frozenset[str],
        enabled: tuple[Event, ...],
    ) -> None:
        self.lay, self.tab, self.memo = lay, tab, memo
        self.config, self.vec, self.fed = config, vec, fed
        self.enabled = enabled
        self.outcomes: dict[Event, Outcome] = {}
        self._by_inst: dict[int, list[Event]] = {}
        for ev in enabled:
            self._by_inst.setdefault(ev[0], []).append(ev)
        # live controller leaves: (leaf, instance)
        self._live = [(m, lay.inst[m]) for m in lay.leaves if lay.kind[m] == K_CTRL and vec[m] == RUNNING]
        self._running = {x for _m, x in self._live}
        self._rule_cache: dict[int, frozenset[int] | None] = {}

    def outcome(self, ev: Event) -> Outcome:
        out = self.outcomes.get(ev)
        if out is None:
            out = self.outcomes[ev] = self.memo.event(self.config, ev[0], ev[1])
        return out

    def reduced(self) -> tuple[Event, ...]:
        """The enabled events of the smallest stubborn set found from each seed, in the
        order of ``enabled``; all of them when no reduction applies."""
        if len(self.enabled) <= 1 or self.tab.shared_group:
            return self.enabled
        best: set[int] | None = None
        for seed in dict.fromkeys(x for x, _ok in self.enabled):
            if best is not None and seed in best:
                continue  # the closure of a member of a closed set lies within it
            try:
                ctrls = self._closure(seed)
            except _All:
                continue
            n = sum(1 for x, _ok in self.enabled if x in ctrls)
            if best is None or n < sum(1 for x, _ok in self.enabled if x in best):
                best = ctrls
            if n == 1:
                break
        if best is None:
            return self.enabled
        return tuple(ev for ev in self.enabled if ev[0] in best)

    def closed(self, seeds: set[int]) -> tuple[Event, ...] | None:
        """The enabled events of the smallest set of controllers holding ``seeds`` that is
        closed under the rules (**D1**; no key is sought: the goal-directed reduction of
        :mod:`dcaverify.compose.por_preemption` replaces D2 by its up-sets), in the order of
        ``enabled``; ``None`` where the rules give up (then every enabled event is taken)."""
        if self.tab.shared_group:
            return None
        T: set[int] = set()
        work = list(seeds)
        try:
            while work:
                x = work.pop()
                if x in T:
                    continue
                T.add(x)
                work.extend(self._rules_of(x) - T)
        except _All:
            return None
        return tuple(ev for ev in self.enabled if ev[0] in T)

    def below(self, node: int, out: set[int]) -> None:
        """Add every controller running in the subtree of ``node`` (across regions) to ``out``."""
        self._below(node, out)

    def guards(self, node: int, out: set[int]) -> None:
        """Add the controllers running on the other side of each ``#`` above ``node``."""
        self._dis_guards(node, out)

    def could_start(self, nodes: list[int], out: set[int]) -> bool:
        """Add every controller whose event could be the first step of a run that starts a
        leaf below one of ``nodes`` (each idle, or ended below a ``:;``): those running
        below its lowest running ancestor, and the other sides of the ``#`` s above that
        one where a ``:;`` could restart it. ``False`` where that ancestor would lie above
        the root (nothing bounds the set)."""
        tops: dict[int, bool] = {}  # lowest running ancestor -> whether a `:;` may restart below it
        try:
            for n in nodes:
                p = self._lowest_running(n)
                if p is not None:
                    tops[p] = tops.get(p, False) or self.tab.rec_above[n]
        except _All:
            return False
        for p, rec in tops.items():
            self._below(p, out)
            if rec:
                self._dis_guards(p, out)
        return True

    # ------------------------------------------------------------ the closure
    def _closure(self, seed: int) -> set[int]:
        T: set[int] = set()
        work = [seed]
        keyed = False
        while True:
            while work:
                x = work.pop()
                if x in T:
                    continue
                T.add(x)
                work.extend(self._rules_of(x) - T)
            if keyed or self._has_key(T):
                return T
            keyed = True
            work.extend(self._protect_key(T) - T)
            if not work:
                return T

    def _rules_of(self, x: int) -> frozenset[int]:
        """:meth:`_rules`, once per controller (they depend on the configuration only, so the
        closures from several seeds share them); ``None`` marks one that gave up."""
        if x in self._rule_cache:
            got = self._rule_cache[x]
            if got is None:
                raise _All
            return got
        try:
            got = frozenset(self._rules(x))
        except _All:
            self._rule_cache[x] = None
            raise
        self._rule_cache[x] = got
        return got

    def _rules(self, x: int) -> set[int]:
        """What running controller ``x`` in ``T`` brings into ``T``."""
        lay, tab, vec = self.lay, self.tab, self.vec
        out: set[int] = set()
        if len(lay.inst_leaves[x]) > 1:
            self._shared(x, out)
        if lay.can_done[x] and not any(ev == (x, True) for ev in self._by_inst.get(x, ())):
            # blocked: whatever could feed an unfed port must be stubborn too
            for p in lay.needs[x]:
                if p in self.fed:
                    continue
                for fi in tab.port_feeds.get(p, ()):
                    f = lay.feeds[fi]
                    for leaf in (*f.activators, *f.sources):
                        if vec[leaf] != RUNNING:
                            self._starters(leaf, out)
        for ev in self._by_inst.get(x, ()):
            self._event_rules(ev, out)
        return out

    def _event_rules(self, ev: Event, out: set[int]) -> None:
        lay, tab = self.lay, self.tab
        o = self.outcome(ev)
        if o.cycle_start is not None:
            raise _All
        after = (self.config & o.keep) | o.bits
        changed = _changed(self.config ^ after)
        touched = set(changed)
        touched.update(lay.inst_leaves[ev[0]])
        for _k, i, _pos in o.labels:
            touched.update(lay.inst_leaves[i])
            if not lay.inst_is_group[i] and len(lay.inst_leaves[i]) > 1:
                self._shared(i, out)
        parent = tab.parent
        scopes: set[int] = set()
        for m in touched:
            p = parent[m]
            if p < 0:
                raise _All  # the root itself changes
            if p not in changed:
                scopes.add(p)
        # a `:;` whose both sides were touched may have been restarted within the reaction
        recs: dict[int, int] = {}
        for m in touched:
            for a in tab.anc[m]:
                if lay.kind[a] == K_REC and a != m:
                    side = 1 if lay.left[a] in tab.anc[m] else 2
                    recs[a] = recs.get(a, 0) | side
        scopes.update(a for a, sides in recs.items() if sides == 3)
        for p in scopes:
            self._below(p, out)
            self._dis_guards(p, out)
        for fi, f in enumerate(lay.feeds):
            if any(m in changed for m in (*f.activators, *f.sources)):
                c = tab.feed_owner[fi]
                if c in self._running:
                    out.add(c)
                else:
                    for leaf in lay.inst_leaves[c]:
                        self._starters(leaf, out)

    def _has_key(self, T: set[int]) -> bool:
        """Whether ``T`` holds an enabled event that no event outside it disables: a
        ``fail``, or a ``done`` that needs no input (its leaves are protected by the scope
        and abort rules, which every enabled event of ``T`` has brought in)."""
        lay = self.lay
        return any(x in T and (not ok or not lay.needs[x]) for x, ok in self.enabled)

    def _protect_key(self, T: set[int]) -> set[int]:
        """Protect the feeds of the first enabled ``done`` of ``T``: whatever could stop a
        running leaf of a feed that feeds one of its ports now."""
        lay, tab, vec = self.lay, self.tab, self.vec
        out: set[int] = set()
        x = next(x for x, ok in self.enabled if x in T and ok)
        for p in lay.needs[x]:
            for fi in tab.port_feeds.get(p, ()):
                f = lay.feeds[fi]
                live_a = [m for m in f.activators if vec[m] == RUNNING]
                live_s = [m for m in f.sources if vec[m] == RUNNING]
                if not live_a or not live_s:
                    continue
                for leaf in (*live_a, *live_s):
                    self._below(leaf, out)
                    self._dis_guards(leaf, out)
                    i = lay.inst[leaf]
                    if not lay.inst_is_group[i] and len(lay.inst_leaves[i]) > 1:
                        self._shared(i, out)
        return out

    # ------------------------------------------------------------ helpers
    def _below(self, node: int, out: set[int]) -> None:
        """Every controller running in the subtree of ``node`` (across regions)."""
        anc = self.tab.anc
        for m, x in self._live:
            if node in anc[m]:
                out.add(x)

    def _dis_guards(self, node: int, out: set[int]) -> None:
        """The controllers running on the other side of each ``#`` above ``node``."""
        for o in self.tab.dis_other[node]:
            self._below(o, out)

    def _starters(self, leaf: int, out: set[int]) -> None:
        """Every controller that could start ``leaf`` (not running now)."""
        p = self._lowest_running(leaf)
        if p is None:
            return
        self._below(p, out)
        if self.tab.rec_above[leaf]:
            # an abort of `p` from the other side of a `#` above it, then a `:;` above
            # restarting what holds `leaf`: that abort is the first step towards the start
            self._dis_guards(p, out)

    def _lowest_running(self, leaf: int) -> int | None:
        """The lowest running proper ancestor of ``leaf``, whose subtree must change before
        ``leaf`` starts; ``None`` when ``leaf`` has ended and nothing above it restarts."""
        tab, vec = self.tab, self.vec
        if vec[leaf] != 0 and not tab.rec_above[leaf]:
            return None  # ended, and nothing above it restarts
        p = tab.parent[leaf]
        while p >= 0 and vec[p] != RUNNING:
            p = tab.parent[p]
        if p < 0:
            raise _All
        return p

    def _shared(self, x: int, out: set[int]) -> None:
        """Controller ``x`` is bound to several leaves: what could start the ones not running
        (its events then end them too), and what could abort the running ones."""
        vec = self.vec
        if x in self._running:
            out.add(x)
        for leaf in self.lay.inst_leaves[x]:
            if vec[leaf] == RUNNING:
                self._dis_guards(leaf, out)
            else:
                self._starters(leaf, out)


def _changed(diff: int) -> list[int]:
    """The nodes (bytes) at which ``diff`` (an XOR of two configurations) is not zero."""
    out: list[int] = []
    while diff:
        low = (diff & -diff).bit_length() - 1
        n = low >> 3
        out.append(n)
        diff &= ~(0xFF << (n << 3))
    return out
