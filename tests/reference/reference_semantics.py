"""The one reference interpreter of the DCA semantics (§4 of ``docs/language.md``),
written from the language document and ``docs/decisions.md`` only — not from
``semantics/terms.py``, ``rules.py`` or ``explore.py`` — to cross-check ``semantics.explore``.

It is deliberately naive: a configuration is a mutable tree of :class:`Node` objects,
deep-copied for every controller event; every walk visits the whole tree; a reaction
repeats whole walks from the root until one changes nothing; configurations are keyed
by their full text (:meth:`Node.key`). Nothing is cached, balanced or dirty-marked.

§4 leaves one thing open: how two running occurrences of one instance interact
(*concurrent use*, ``a, a``). That is the :class:`Policy` parameter:

* :attr:`Policy.SHARED` — the explorer's decision (``docs/decisions.md``, "Concurrent
  use"): an instance is *one* process. A second ``start(x)`` while x runs is emitted and
  binds the new leaf to the running process; a group's term is not restarted (the new
  leaf shares the running term). Every event of the process ends every leaf bound to it
  at once: its ``done``/``fail`` (a controller's event, or a group's term ending) ends
  them ✓/✗, and a ``stop`` reaching any of them ends them all ✗, emitted once. A leaf
  ended that way behind the walk is seen by its operators on the next walk from the root
  (the reaction repeats walks until nothing changes); one ahead of the walk is simply
  found ended.
* :attr:`Policy.INDEPENDENT` — each leaf occurrence is a process of its own (a group
  occurrence has its own copy of the term). A controller's ``done(x)``/``fail(x)`` is an
  event of the instance and ends every running occurrence of x at once; an abort ends
  only the occurrences in the aborted part (``stop(x)`` once per instance); a group
  occurrence's term ending ends only that occurrence.

Without concurrent use the two policies coincide (a test holds them to it).

Other decisions, as §4 states them:

* the reaction rules of §4.2, one per operator, ``P :; Q`` read as ``P : (Q ; (P :; Q))``;
* an abort emits ``stop(x)`` for every running instance in the aborted part, in
  post-order (a group's running children before the group), left to right;
* a controller event is enabled as §4.3/§4.4 say; the root is an instance like any
  group: the initial state is the idle root, and its ``done``/``fail`` leads to a final
  state (one per outcome) without successors (§4.5);
* states inside a chain are fresh (never shared); stable configurations are shared;
* a reaction that never ends (a ``:;`` whose sides both end at once, for ever) is found
  when one visit of a ``:;`` restarts from a configuration it restarted from before:
  the labels since then repeat for ever, and the chain closes into that cycle.
"""

from __future__ import annotations

import copy
import enum
from collections import deque
from dataclasses import dataclass, field

from dcaverify.bisim.generic import GenericLts
from semantics.model import Bin, Kind, Leaf, Model, PortRef, TermNode
from semantics.operators import Op

MAX_WALKS = 1_000  # walks of one reaction; more means the fixed point is never reached


class ReferenceError_(Exception):
    """The reference interpreter cannot go on (state limit, a reaction without fixed point)."""


class Policy(enum.Enum):
    """How two running occurrences of one instance interact (see the module docstring)."""

    SHARED = "shared"  #: one process per instance (the explorer's, docs/decisions.md)
    INDEPENDENT = "independent"  #: one process per leaf occurrence


class Status(enum.Enum):
    """A node's status: not started, running, ended ✓ or ended ✗."""

    IDLE = "idle"
    RUN = "run"
    OK = "ok"
    FAIL = "fail"

    @property
    def ended(self) -> bool:
        return self is Status.OK or self is Status.FAIL


IDLE, RUN, OK, FAIL = Status.IDLE, Status.RUN, Status.OK, Status.FAIL


@dataclass(eq=False)
class Node:
    """A node of a configuration: a leaf (``op is None``) or a binary operator.

    A leaf names instance ``path`` with the connection-set ``labels`` it activates; a
    running group leaf holds its term's configuration in ``sub`` (``None`` for an empty
    term). An operator keeps the model node it was made from (``term``) and the group
    whose term it belongs to, so that ``:;`` can make fresh copies. An ended node drops
    its children: nothing in it can act any more.
    """

    op: Op | None
    term: TermNode
    group: str
    status: Status = IDLE
    left: Node | None = None
    right: Node | None = None
    path: str = ""
    labels: tuple[str, ...] = ()
    is_group: bool = False
    sub: Node | None = None

    def __deepcopy__(self, memo: dict[int, object]) -> Node:
        # The model's term nodes are immutable: share them; copy only the configuration
        # (``memo`` keeps a term shared by several leaves shared in the copy).
        clone = copy.copy(self)
        memo[id(self)] = clone
        for name in ("left", "right", "sub"):
            child = getattr(self, name)
            if child is not None:
                setattr(clone, name, copy.deepcopy(child, memo))
        return clone

    def key(self) -> str:
        """The full text of this configuration (equal texts, equal configurations)."""
        if self.status.ended:
            return self.status.value
        if self.op is None:
            inner = self.sub.key() if self.sub is not None else ""
            return f"{self.path}[{','.join(self.labels)}]:{self.status.value}{{{inner}}}"
        assert self.left is not None and self.right is not None
        return f"({self.left.key()} {self.op.value} {self.right.key()})"

    def leaves(self) -> list[Node]:
        """Every leaf in this configuration, group terms included, pre-order."""
        out: list[Node] = []
        todo = [self]
        seen: set[int] = set()  # a shared term is reached through every leaf bound to it
        while todo:
            n = todo.pop()
            if id(n) in seen:
                continue
            seen.add(id(n))
            if n.op is None:
                out.append(n)
                if n.sub is not None:
                    todo.append(n.sub)
            else:
                todo.extend(c for c in (n.right, n.left) if c is not None)
        return out


class Divergent(Exception):
    """The reaction repeats for ever: its labels from index ``cycle_start`` on repeat."""

    def __init__(self, cycle_start: int) -> None:
        super().__init__(cycle_start)
        self.cycle_start = cycle_start


@dataclass
class _Reaction:
    """One reaction in progress on configuration ``top``."""

    top: Node
    labels: list[str] = field(default_factory=list)


class Reference:
    """The reference semantics of one model and root, under one concurrent-use policy."""

    def __init__(self, model: Model, root: str | None = None, policy: Policy = Policy.SHARED) -> None:
        self.model = model
        self.root = root if root is not None else model.roots[0]
        self.policy = policy
        self.concurrent_use = False  # set when an instance is started while it runs

    # ------------------------------------------------------------ fresh terms
    def fresh(self, term: TermNode, group: str) -> Node:
        """The idle configuration of a term of group ``group`` (a fresh copy, §4.1)."""
        if isinstance(term, Leaf):
            path = f"{group}.{term.child}"
            is_group = self.model.instances[path].kind is Kind.GROUP
            return Node(None, term, group, path=path, labels=tuple(term.labels), is_group=is_group)
        assert isinstance(term, Bin)
        left, right = self.fresh(term.left, group), self.fresh(term.right, group)
        return Node(term.op, term, group, left=left, right=right)

    # ------------------------------------------------------------ ending instances
    def _running_leaves(self, r: _Reaction, path: str) -> list[Node]:
        return [n for n in r.top.leaves() if n.path == path and n.status is RUN]

    def _end_leaf(self, n: Node, status: Status) -> None:
        n.status = status
        n.sub = None

    def _end_process(self, r: _Reaction, leaf: Node, status: Status) -> None:
        """The process bound to ``leaf`` has ended (its term ended, or it was stopped)."""
        if self.policy is Policy.SHARED:
            for m in self._running_leaves(r, leaf.path):
                self._end_leaf(m, status)
        else:
            self._end_leaf(leaf, status)

    def _end_instance(self, r: _Reaction, path: str, ok: bool) -> None:
        """A controller event of instance ``path`` (§4.3): every running occurrence ends."""
        for m in self._running_leaves(r, path):
            self._end_leaf(m, OK if ok else FAIL)

    # ------------------------------------------------------------ §4.2 reaction
    def react(self, r: _Reaction, n: Node) -> Status:
        """React node ``n``; its status afterwards."""
        if n.status.ended:
            return n.status
        if n.op is None:
            return self._react_leaf(r, n)
        assert n.left is not None and n.right is not None
        if n.op is Op.PAR:
            a = self.react(r, n.left)
            b = self.react(r, n.right)
            if a.ended and b.ended:
                return self._end(n, OK if a is OK and b is OK else FAIL)
            n.status = RUN
        elif n.op is Op.SEQ:
            if self.react(r, n.left).ended:  # however P ended, the whole continues as Q
                b = self.react(r, n.right)
                if b.ended:
                    return self._end(n, b)
            n.status = RUN
        elif n.op is Op.COND:
            a = self.react(r, n.left)
            if a is FAIL:
                return self._end(n, FAIL)  # Q never starts
            if a is OK:
                b = self.react(r, n.right)
                if b.ended:
                    return self._end(n, b)
            n.status = RUN
        elif n.op is Op.DIS:
            a = self.react(r, n.left)
            if a.ended:
                self.abort(r, n.right)
                return self._end(n, a)
            b = self.react(r, n.right)
            if b.ended:
                self.abort(r, n.left)
                return self._end(n, b)
            n.status = RUN
        elif n.op is Op.REC:
            return self._react_rec(r, n)
        else:  # pragma: no cover - every operator is handled above
            raise AssertionError(f"unknown operator {n.op}")
        return n.status

    def _react_rec(self, r: _Reaction, n: Node) -> Status:
        """``P :; Q`` = ``P : (Q ; (P :; Q))``: each time Q ends, a fresh copy of the whole."""
        assert isinstance(n.term, Bin)
        restarts: dict[str, int] = {}
        while True:
            assert n.left is not None and n.right is not None
            a = self.react(r, n.left)
            if a is FAIL:
                return self._end(n, FAIL)
            if a is RUN:
                n.status = RUN
                return RUN
            if self.react(r, n.right) is RUN:
                n.status = RUN
                return RUN
            n.left = self.fresh(n.term.left, n.group)
            n.right = self.fresh(n.term.right, n.group)
            n.status = RUN
            # Within this visit everything outside ``n`` is as it was (the walk is inside
            # n), so the whole configuration and this point of the walk determine the rest.
            key = r.top.key()
            if key in restarts:
                raise Divergent(restarts[key])
            restarts[key] = len(r.labels)

    def _end(self, n: Node, status: Status) -> Status:
        n.status = status
        n.left = n.right = n.sub = None
        return status

    def _react_leaf(self, r: _Reaction, n: Node) -> Status:
        model = self.model
        if n.status is IDLE:
            bound = self._running_leaves(r, n.path)
            if bound:
                self.concurrent_use = True
            r.labels.append(f"start({n.path})")
            n.status = RUN
            if n.is_group:
                if bound and self.policy is Policy.SHARED:
                    n.sub = bound[0].sub  # the running process's term, not restarted
                else:
                    term = model.term_of(n.path)
                    n.sub = None if term is None else self.fresh(term, n.path)
                    if term is None:  # an empty term ends ✓ at once
                        r.labels.append(f"done({n.path})")
                        self._end_process(r, n, OK)
                        return n.status
        if not n.is_group:
            return n.status
        assert n.sub is not None
        ts = self.react(r, n.sub)
        if ts.ended and n.status is RUN:
            r.labels.append(f"{'done' if ts is OK else 'fail'}({n.path})")
            self._end_process(r, n, ts)
        return n.status

    def abort(self, r: _Reaction, n: Node) -> None:
        """``stop(x)`` for every running instance in ``n``, post-order, left to right;
        whatever in it has not started never starts (its enclosing node ends)."""
        stopped: set[str] = set()

        def walk(m: Node) -> None:
            if m.status is not RUN:
                return
            if m.op is not None:
                assert m.left is not None and m.right is not None
                walk(m.left)
                walk(m.right)
                return
            if m.sub is not None:
                walk(m.sub)
            if m.status is not RUN:  # a shared process, stopped through another leaf
                return
            if m.path not in stopped:
                stopped.add(m.path)
                r.labels.append(f"stop({m.path})")
            self._end_process(r, m, FAIL)

        walk(n)

    def settle(self, r: _Reaction) -> None:
        """Walk from the root until a walk changes nothing (or the root has ended)."""
        for _ in range(MAX_WALKS):
            before = (r.top.key(), len(r.labels))
            self.react(r, r.top)
            if r.top.status.ended or (r.top.key(), len(r.labels)) == before:
                return
        raise ReferenceError_(f"a reaction with no fixed point after {MAX_WALKS} walks")

    # ------------------------------------------------------------ §4.3 / §4.4 events
    def events(self, top: Node) -> list[tuple[str, bool]]:
        """The enabled controller events of a stable configuration: (path, done?)."""
        leaves = [n for n in top.leaves() if n.status is RUN]
        running = {n.path for n in leaves}
        fed: set[PortRef] = set()
        for cs in self.model.connection_sets:
            if not any(n.path == cs.owner and cs.label in n.labels for n in leaves):
                continue
            for conn in cs.connections:
                if conn.src.instance in running:
                    fed.add(conn.dst)
        result: list[tuple[str, bool]] = []
        for x in sorted(running):
            if self.model.instances[x].kind is not Kind.CONTROLLER:
                continue
            ct = self.model.controller_type_of(x)
            if ct.can_terminate and all(PortRef(x, q) in fed for q in ct.needs):
                result.append((x, True))
            if ct.may_fail:
                result.append((x, False))
        return result

    # ------------------------------------------------------------ §4.5 the LTS
    def lts(self, max_states: int = 100_000) -> GenericLts:
        """The LTS: state 0 the idle root; chains of fresh states between stable
        configurations; the root's end leads to a state without successors."""
        transitions: list[tuple[int, str, int]] = []
        index: dict[str, int] = {}
        n_states = 1
        queue: deque[tuple[int, Node]] = deque()

        def run(src: int, top: Node, event: tuple[str, bool] | None) -> None:
            nonlocal n_states
            r = _Reaction(top)
            first: list[str] = []
            if event is not None:
                path, ok = event
                first = [f"{'done' if ok else 'fail'}({path})"]
                self._end_instance(r, path, ok)
            cycle: int | None = None
            try:
                self.settle(r)
            except Divergent as dv:
                cycle = dv.cycle_start + len(first)
            labels = first + r.labels
            after: list[int] = []  # the state after each label
            cur = src
            for i, label in enumerate(labels):
                if i < len(labels) - 1:
                    nxt = n_states
                    n_states += 1
                elif cycle is not None:  # back to the state after the cycle's first labels
                    nxt = after[cycle - 1] if cycle > 0 else src
                else:
                    key = top.key()
                    if key not in index:
                        index[key] = n_states
                        n_states += 1
                        queue.append((index[key], top))
                    nxt = index[key]
                transitions.append((cur, label, nxt))
                after.append(nxt)
                cur = nxt

        top = Node(None, Leaf(-1, self.root), "", path=self.root, is_group=True)
        run(0, top, None)
        while queue:
            if n_states > max_states:
                raise ReferenceError_(f"more than {max_states} states")
            src, config = queue.popleft()
            if config.status.ended:
                continue  # the root has ended: a final state
            for event in self.events(config):
                run(src, copy.deepcopy(config), event)
        return GenericLts(0, n_states, tuple(transitions))


def reference_lts(
    model: Model, root: str | None = None, policy: Policy = Policy.SHARED, max_states: int = 100_000
) -> GenericLts:
    """The reference LTS of ``model`` for ``root`` (default: its first root)."""
    return Reference(model, root, policy).lts(max_states)


__all__ = ["Divergent", "Node", "Policy", "Reference", "ReferenceError_", "Status", "reference_lts"]
