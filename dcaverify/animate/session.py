"""An animation session: a run of a spec, one controller event at a time, with undo.

:class:`Session` is the animator's core, independent of any user interface (``dca sim``
drives it from a terminal or a script; a browser page can drive it the same way):

* :attr:`Session.events` — the controller events possible now, numbered from 1 in the
  explorer's order (controllers in pre-order, ``done`` before ``fail``), so that event
  ``n`` is the ``n``-th outgoing controller event of the LTS state;
* :attr:`Session.blocked` — the running controllers that cannot end now, and why
  (an input they need is not fed, and what would feed it; or they run forever);
* :meth:`Session.step` / :meth:`Session.fire` — do event ``n`` (or the event with that
  label) and its whole reaction; returns the :class:`Reaction`, each step with its rule
  (:mod:`dcaverify.animate.trace`);
* :meth:`Session.undo` — back to the previous stable configuration;
* :meth:`Session.tree` — the term tree with every node's status (:class:`Node`);
* :attr:`Session.state` — the LTS state (as ``dca-check --aut`` and the pictures number
  them) when the session was given the explored LTS; the session then checks that every
  reaction's labels are the LTS's chain, label for label.

Labels are written relative to the root, as ``dca equiv`` writes them: ``done(a)`` for
``main.a``, and ``start(main)``/``done(main)`` for the root. Configurations come from the
semantics' own reactor (:class:`semantics.rules.Reactor`), never from a second copy of
the rules.
"""

from __future__ import annotations

from dataclasses import dataclass

from dcaverify.animate.trace import Step, TracingReactor, explain, short_name, where_of
from semantics.enabled import StableEvents, stable_events
from semantics.lts import Lts
from semantics.model import Leaf as _ModelLeaf
from semantics.model import Model
from semantics.oneline import leaf_text
from semantics.operators import Op
from semantics.rules import Divergence
from semantics.terms import (
    FAILED,
    IDLE,
    K_DIS,
    K_GROUP,
    K_REC,
    OK,
    OP_KIND,
    RUNNING,
    STATUS_NAMES,
    Layout,
    build_layout,
)

__all__ = ["Blocked", "Event", "Node", "Reaction", "Session", "SessionError"]


class SessionError(Exception):
    """A request the session cannot do (no such event, nothing to undo): the message says why."""


@dataclass(frozen=True)
class Event:
    """A controller event possible now: number ``number`` (from 1), its ``label``."""

    number: int
    label: str
    instance: str
    ok: bool


@dataclass(frozen=True)
class Blocked:
    """A running controller that cannot end now, and ``reason`` why."""

    instance: str
    reason: str


@dataclass(frozen=True)
class Reaction:
    """What one step of the session did: the ``event`` (``None``: the first reaction) and
    every step of the reaction, the event first. ``diverged``: the reaction never ends
    (a livelock); the session then has no events."""

    event: str | None
    steps: tuple[Step, ...]
    diverged: bool = False

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(s.label for s in self.steps if s.label is not None)


@dataclass(frozen=True)
class Node:
    """A node of the term tree: an operator (``symbol``, its operands in ``children``; a
    chain of one reassociable operator is shown as one node with all its operands) or a
    name (``name``; a group's term is its one child). ``status``: ``idle``, ``running``,
    ``ok``, ``failed``; ``over``: an ancestor has ended (the status is not kept any more)."""

    text: str
    status: str
    children: tuple[Node, ...] = ()
    where: str | None = None
    is_group: bool = False
    over: bool = False


@dataclass(frozen=True)
class _Point:
    config: bytes
    reaction: Reaction
    state: int | None
    diverged: bool


_SYMBOL = {OP_KIND[op]: op.symbol for op in Op}


class Session:
    """An animation of ``model`` from ``root`` (default: its first root); see the module
    docstring. ``lts``: the explored LTS of the same model and root, to number states."""

    def __init__(self, model: Model, root: str | None = None, lts: Lts | None = None) -> None:
        if root is None:
            if not model.roots:
                raise SessionError("the model has no root process to animate")
            root = model.roots[0]
        self.model = model
        self.layout: Layout = build_layout(model, root)
        self.root = root
        self.lts = lts
        self._reactor = TracingReactor(self.layout)
        self._history: list[_Point] = []
        self._begin()

    # ------------------------------------------------------------ reading
    @property
    def config(self) -> bytes:
        return self._history[-1].config

    @property
    def last(self) -> Reaction:
        """The reaction that led here."""
        return self._history[-1].reaction

    @property
    def state(self) -> int | None:
        """The LTS state of the current configuration (``None`` without an LTS)."""
        return self._history[-1].state

    @property
    def depth(self) -> int:
        """How many events have been done (what :meth:`undo` can take back)."""
        return len(self._history) - 1

    @property
    def diverged(self) -> bool:
        return self._history[-1].diverged

    @property
    def root_status(self) -> str:
        return STATUS_NAMES[self.config[0]]

    @property
    def ended(self) -> bool:
        return self.config[0] >= OK

    @property
    def trace(self) -> list[str]:
        """Every label from the start of the run to here."""
        return [label for p in self._history for label in p.reaction.labels]

    def name(self, path: str) -> str:
        return short_name(path, self.root)

    def _fed(self) -> frozenset[str]:
        return self.layout.fed(self.config)

    def _stable(self) -> StableEvents:
        """The controller events of the current configuration (§4.3, :mod:`semantics.enabled`)."""
        lay = self.layout
        return stable_events(lay, lay.running(self.config), self._fed())

    @property
    def events(self) -> tuple[Event, ...]:
        """The controller events possible now (none once the run has ended or diverged)."""
        if self.ended or self.diverged:
            return ()
        names = self.layout.instances
        return tuple(
            Event(n, f"{'done' if ok else 'fail'}({self.name(names[x])})", names[x], ok)
            for n, (x, ok) in enumerate(self._stable().events, 1)
        )

    @property
    def blocked(self) -> tuple[Blocked, ...]:
        """Running controllers that cannot end now, with the reason: those that run forever
        and those that are blocked (§4.3: an input they need is not fed)."""
        if self.ended or self.diverged:
            return ()
        lay, fed = self.layout, self._fed()
        stuck = set(stable_events(lay, lay.running(self.config), fed).blocked)
        out: list[Blocked] = []
        for x in lay.running(self.config):
            if lay.inst_is_group[x]:
                continue
            name = self.name(lay.instances[x])
            if not lay.can_done[x]:
                tail = " (it may still fail)" if lay.may_fail[x] else ""
                out.append(Blocked(name, f"runs forever: it never ends by itself{tail}"))
            elif x in stuck:
                missing = [p for p in lay.needs[x] if p not in fed]
                out.append(Blocked(name, "; ".join(self._why_unfed(p) for p in missing)))
        return tuple(out)

    def _why_unfed(self, port: str) -> str:
        lay = self.layout
        short = self.name(port.rsplit(".", 1)[0]) + "." + port.rsplit(".", 1)[1]
        feeds = [f for f in lay.feeds if f.port == port]
        if not feeds:
            return f"waiting for input {short}, which no connection feeds"
        reasons = []
        for f in feeds:
            src = self.name(lay.instances[lay.inst[f.sources[0]]])
            owner = self.name(lay.instances[lay.inst[f.activators[0]]])
            if not any(self.config[a] == RUNNING for a in f.activators):
                reasons.append(f"the connection set that feeds it is active only while {owner} runs")
            elif not any(self.config[s] == RUNNING for s in f.sources):
                reasons.append(f"{src}, which would feed it, is not running")
        return f"waiting for input {short}: " + "; ".join(dict.fromkeys(reasons))

    # ------------------------------------------------------------ acting
    def _begin(self) -> None:
        r = self._reactor
        r.reset_trace()
        try:
            config = r.initial()
            diverged = False
        except Divergence:
            config, diverged = bytes(r.s), True
        steps = explain(r, self.model, None, self._concurrent())
        reaction = Reaction(None, tuple(steps), diverged)
        state = self._follow(self.lts.initial, reaction.labels) if self.lts is not None else None
        self._history.append(_Point(config, reaction, state, diverged))

    def _concurrent(self) -> frozenset[int]:
        return frozenset(c.at for c in self._reactor.concurrent)

    def step(self, number: int) -> Reaction:
        """Do event ``number`` (from 1, as :attr:`events` numbers them) and its reaction."""
        events = self.events
        if not events:
            raise SessionError(
                "no event is possible: " + ("the run has ended" if self.ended else "nothing can happen")
            )
        if not 1 <= number <= len(events):
            raise SessionError(f"no event {number}: choose 1 to {len(events)}")
        return self._do(events[number - 1])

    def fire(self, label: str) -> Reaction:
        """Do the event written ``label`` (``done(a)``; the full path works too)."""
        want = label.replace(" ", "")
        for e in self.events:
            full = f"{'done' if e.ok else 'fail'}({e.instance})"
            if want in (e.label, full):
                return self._do(e)
        possible = ", ".join(e.label for e in self.events) or "none"
        raise SessionError(f"{label} is not possible now (possible: {possible})")

    def _do(self, e: Event) -> Reaction:
        r = self._reactor
        inst = self.layout.instances.index(e.instance)
        r.reset_trace()
        try:
            config = r.event(self.config, inst, e.ok)
            diverged = False
        except Divergence:
            config, diverged = bytes(r.s), True
        steps = explain(r, self.model, (inst, e.ok), self._concurrent())
        reaction = Reaction(e.label, tuple(steps), diverged)
        state = None
        if self.lts is not None and self.state is not None:
            state = self._follow(self.state, reaction.labels, world=True)
        self._history.append(_Point(config, reaction, state, diverged))
        return reaction

    def undo(self) -> Reaction:
        """Take the last event back; returns the reaction that led to where the session is now."""
        if len(self._history) == 1:
            raise SessionError("nothing to undo: this is the start of the run")
        self._history.pop()
        return self.last

    # ------------------------------------------------------------ the LTS
    def _follow(self, state: int, labels: tuple[str, ...], world: bool = False) -> int | None:
        """Follow ``labels`` from ``state`` in the LTS (the first one a controller event when
        ``world``); ``None`` where the LTS was not explored that far. A label the LTS does
        not have is a bug: the reactor and the explorer disagree."""
        assert self.lts is not None
        lts = self.lts
        cur = state
        for i, label in enumerate(labels):
            full = self._full(label)
            outs = lts.out[cur]
            if not outs:
                if not lts.complete:
                    return None
            nxt = [lts.transitions[t] for t in outs if str(lts.transitions[t].label) == full]
            if world and i == 0:
                nxt = [t for t in nxt if t.world]
            if not nxt:
                raise AssertionError(
                    f"the LTS has no {full} from state {cur}: animator and explorer disagree"
                )
            cur = nxt[0].dst
        return cur

    def _full(self, label: str) -> str:
        kind, _, rest = label.partition("(")
        path = rest[:-1]
        full = self.root if path == "main" else f"{self.root}.{path}"
        return f"{kind}({full})"

    # ------------------------------------------------------------ the tree
    def tree(self) -> Node:
        """The term tree from the root, with the statuses of the current configuration."""
        return self._leaf(0, over=False)

    def _status(self, n: int) -> str:
        return STATUS_NAMES[self.config[n]]

    def _where(self, n: int) -> str | None:
        return where_of(self.layout, self.model, n)

    def _leaf(self, n: int, over: bool) -> Node:
        lay = self.layout
        inst = lay.inst[n]
        children: tuple[Node, ...] = ()
        if lay.kind[n] == K_GROUP and lay.term_root[inst] >= 0:
            ended = self.config[n] in (OK, FAILED)
            children = (self._node(lay.term_root[inst], over or ended or self.config[n] == IDLE),)
        text = self.name(lay.instances[inst])
        if n > 0:
            pos = lay.pos[n]
            if pos is not None:
                text = self._leaf_texts().get(pos, text)
        return Node(text, self._status(n), children, self._where(n), lay.kind[n] == K_GROUP, over)

    def _leaf_texts(self) -> dict[int, str]:
        cached: dict[int, str] | None = getattr(self, "_texts", None)
        if cached is None:
            cached = {}
            for g in self.model.group_types.values():
                todo = [g.term] if g.term is not None else []
                while todo:
                    t = todo.pop()
                    if isinstance(t, _ModelLeaf):
                        cached[t.pos] = leaf_text(t)
                    else:
                        todo += [t.left, t.right]
            self._texts = cached
        return cached

    def _node(self, n: int, over: bool) -> Node:
        lay = self.layout
        k = lay.kind[n]
        if k <= K_GROUP:
            return self._leaf(n, over)
        ended = self.config[n] in (OK, FAILED)
        below = over or ended
        operands: list[int] = []
        todo = [n]
        while todo:
            m = todo.pop()
            # A balanced chain's inner nodes carry the chain's position: one n-ary node.
            if m == n or (lay.kind[m] == k and lay.pos[m] == lay.pos[n] and k not in (K_DIS, K_REC)):
                todo += [lay.right[m], lay.left[m]]
            else:
                operands.append(m)
        children = tuple(self._node(m, below) for m in operands)
        return Node(_SYMBOL[k], self._status(n), children, self._where(n), False, over)
