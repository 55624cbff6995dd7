"""The supervisor of one process group (a DCAS of the paper).

A supervisor knows only its own group: its children (by path and kind), the
connection sets its term activates, and its compiled term. It handles exactly the
events of its children, and reports exactly its group's events (its end) to its
parent. It starts and stops children by request through the transport, and switches
connection sets; it never touches data.

Which labels it records (``docs/language.md`` §3): ``start(c)`` before
starting a child, ``stop(c)`` after a child confirmed its stop (so a group's ``stop``
comes after its children's: post-order), ``done(c)``/``fail(c)`` of a controller
child when it handles the event, and ``done``/``fail`` of its own group when its term
ends.
"""

from __future__ import annotations

import enum
import heapq
from collections.abc import Mapping
from dataclasses import dataclass

from dcagen.runtime.interp import Interpreter, Outcome, Status, TermState
from dcagen.runtime.messages import Ended, Init, Ready, Reply, Report, Request, Start, Started, Stop, Stopped
from dcagen.runtime.term import CompiledTerm
from dcagen.runtime.trace import EventKind
from dcagen.runtime.transport import Transport


class ChildKind(enum.Enum):
    CONTROLLER = "controller"
    GROUP = "group"


@dataclass(frozen=True)
class Child:
    """A child instance of the group: its path and whether it is a controller or a group."""

    path: str
    kind: ChildKind


class SupervisorState(enum.Enum):
    CREATED = "created"
    READY = "ready"
    RUNNING = "running"
    ENDED = "ended"
    STOPPED = "stopped"


class ConcurrentUse(RuntimeError):
    """A group was sent ``Start`` while it is running: a broken transport or parent.

    A term that starts a running child (the ``concurrent-use`` check's finding) does not
    raise this: as in the LTS, the leaf is bound to the running process (``start`` is
    recorded with a note, nothing restarts), every end of the process ends every leaf
    bound to it, and a stop reaching one of them stops it once and ends them all ✗."""


class Supervisor:
    """Supervises one group instance at ``path``; its parent's supervisor is at ``parent``."""

    def __init__(
        self,
        path: str,
        parent: str,
        term: CompiledTerm | None,
        children: Mapping[str, Child],
        sets: Mapping[tuple[str, str], str],
        transport: Transport,
    ) -> None:
        self.path = path
        self.parent = parent
        self.term = term
        self.children = dict(children)
        self.sets = dict(sets)
        self.transport = transport
        self.state = SupervisorState.CREATED
        self.activation = 0
        self._interp = Interpreter(term, self._start_leaf, self._stop_leaf) if term is not None else None
        self._st: TermState | None = None
        # child path -> (leaves bound to it, activation) for every running child
        self._running: dict[str, tuple[list[int], int]] = {}
        # Leaves that ended but have not been reacted to (more than one only under concurrent
        # use), split the way §4.2's repeated walk from the root meets them: ``_pass`` holds
        # those ahead of the walk's position ``_at`` (this walk reaches them, in term order),
        # ``_later`` those behind it (only the next walk from the root reaches them).
        self._pass: list[int] = []  # a heap of leaf nodes
        self._later: list[int] = []
        self._at = -1
        self._walk = 1  # which walk from the root (1-based) the current reaction is in
        self._visit_due: set[str] = set()  # group children whose term has work left behind
        self._activations: dict[str, int] = {}
        self.events_handled = 0

    # ------------------------------------------------------------ transport endpoint
    def handle(self, msg: Request) -> Reply:
        if isinstance(msg, Init):
            return self._init()
        if isinstance(msg, Start):
            return self._start(msg)
        if isinstance(msg, Stop):
            return self._stop()
        raise TypeError(f"supervisor {self.path} cannot handle {msg!r}")

    def on_report(self, msg: Report) -> None:
        entry = self._running.get(msg.source)
        if self.state is not SupervisorState.RUNNING or entry is None or entry[1] != msg.activation:
            return  # stale: the child was stopped (or restarted) before its event arrived
        nodes, _ = entry
        del self._running[msg.source]
        self.events_handled += 1
        child = self.children[self._local(nodes[0])]
        if child.kind is ChildKind.CONTROLLER:
            kind = EventKind.DONE if msg.ok else EventKind.FAIL
            self.transport.trace(kind, msg.source, reason=msg.reason, value=msg.value if msg.ok else "")
        assert self._interp is not None and self._st is not None
        outcome = Outcome(bool(msg.ok), msg.value, msg.reason)
        # Every leaf bound to the instance ends with it (more than one only under concurrent
        # use); they react in term order, as the walk from the root meets them.
        self._clear_pending()
        self._walk = 1
        order = sorted(nodes)
        at = -1
        if child.kind is ChildKind.GROUP:
            # Each walk from the root walks the group's term once at every leaf bound to it,
            # in term order; the term ended in walk ``msg.walk`` of it, i.e. at leaf ``first``
            # of our walk ``self._walk``. Leaves before it are met only by our next walk.
            q, first = divmod(max(msg.walk, 1) - 1, len(order))
            self._walk += q
            at = order[first]
        self._end_bound(order, outcome, at)
        out = self._react_pending()
        if out is not None:
            self._end(out)
            rep = Report(self.path, self.activation, int(out.ok), out.value, out.reason, self._walk)
            self.transport.report(self.parent, rep)

    def _end_bound(self, nodes: list[int], outcome: Outcome, at: int) -> None:
        """The instance bound to ``nodes`` ended, met by the walk at leaf ``at`` (-1: before all):
        every leaf ends with it; those from ``at`` on react in this walk, the others in the next."""
        assert self._interp is not None and self._st is not None
        for node in nodes:
            self._deactivate(node)
            self._interp.mark_ended(self._st, node, outcome)
            if node >= at:
                heapq.heappush(self._pass, node)
            elif node not in self._later:
                self._later.append(node)

    def _react_pending(self) -> Outcome | None:
        """React to every leaf that ended but has not been reacted to, as §4.2's walks meet them.

        One walk from the root meets the ended leaves in term order; a leaf ended (by a stop
        reaching another leaf bound to the same instance) behind the walk's position is met
        only by the next walk, which repeats until nothing is pending. Walking up from each
        leaf in that order decides every operator as the walk from the root does: in
        particular a ``#`` whose sides both end in one reaction is won by its left side."""
        while True:
            out = self._run_walk()
            if out is not None or not self._later:
                return out
            self._next_walk()

    def _next_walk(self) -> None:
        self._pass = sorted(set(self._later))
        self._later = []
        self._at = -1
        self._walk += 1

    def _run_walk(self) -> Outcome | None:
        """The rest of the current walk: react to the leaves ahead of it, in term order."""
        assert self._interp is not None and self._st is not None
        while self._pass:
            node = heapq.heappop(self._pass)
            self._at = max(self._at, node)
            status = self._st.status[node]
            if status is Status.RUNNING:
                path = self.children[self._local(node)].path
                if path in self._visit_due:
                    out = self._visit(path, node)
                    if out is not None:
                        self._interp.mark_ended(self._st, node, out)
                    else:
                        continue
                else:
                    continue
            elif status not in (Status.OK, Status.FAIL):
                continue  # restarted meanwhile (a `:;` went round): its old end is void
            out = self._interp.walk_up(self._st, node)
            if out is not None:
                self._clear_pending()
                return out
        self._at = -1
        return None

    def _visit(self, path: str, node: int) -> Outcome | None:
        """The walk meets leaf ``node`` of group child ``path``, whose term has work left:
        walk that term once more. Its outcome if it ended there (every other leaf bound to
        it ends too); ``None`` if it runs on (its leaves are visited again if work is left)."""
        self._visit_due.discard(path)
        nodes, act = self._running[path]
        reply = self.transport.request(path, Start(path, act, visit=1))
        if isinstance(reply, Ended):
            del self._running[path]
            out = Outcome(bool(reply.ok), reply.value, reply.reason)
            self._end_bound([n for n in nodes if n != node], out, node)
            self._deactivate(node)
            return out
        if isinstance(reply, Started) and reply.pending:
            self._visit_due.add(path)
            for n in nodes:
                self._defer(n)
        return None

    def _defer(self, node: int) -> None:
        """Leaf ``node`` ended by a stop elsewhere: react to it in this walk or the next one."""
        if node > self._at:
            if node not in self._pass:
                heapq.heappush(self._pass, node)
        elif node not in self._later:
            self._later.append(node)

    def _clear_pending(self) -> None:
        self._pass = []
        self._later = []
        self._at = -1
        self._visit_due.clear()

    # ------------------------------------------------------------ requests
    def _init(self) -> Ready:
        for child in self.children.values():
            reply = self.transport.request(child.path, Init(child.path))
            if not isinstance(reply, Ready) or not reply.ok:
                reason = reply.reason if isinstance(reply, Ready) else f"unexpected reply {reply!r}"
                return Ready(self.path, 0, reason)
        self.state = SupervisorState.READY
        return Ready(self.path)

    def _start(self, msg: Start) -> Started | Ended:
        if msg.visit:
            return self._visited(msg)
        if self.state is SupervisorState.RUNNING:
            raise ConcurrentUse(f"{self.path} was started while it is running")
        self.activation = msg.activation
        self.state = SupervisorState.RUNNING
        self._running.clear()
        self._clear_pending()
        self._walk = 1
        if self._interp is None:
            out: Outcome | None = Outcome(True)
        else:
            self._st = self._interp.new_state()  # a fresh term each time the group starts
            out = self._interp.start(self._st, 0, msg.value)
            if out is None:
                # Only this walk: work left behind it waits for the parent's next walk.
                out = self._run_walk()
        if out is None:
            return Started(self.path, int(bool(self._later)))
        self._end(out)
        return Ended(self.path, int(out.ok), out.value, out.reason)

    def _visited(self, msg: Start) -> Started | Ended:
        """The parent's walk met a leaf bound to this group while its term had work left."""
        if self.state is not SupervisorState.RUNNING or msg.activation != self.activation or not self._later:
            return Started(self.path)
        self._next_walk()
        out = self._run_walk()
        if out is None:
            return Started(self.path, int(bool(self._later)))
        self._end(out)
        return Ended(self.path, int(out.ok), out.value, out.reason)

    def _stop(self) -> Stopped:
        if self.state is SupervisorState.RUNNING:
            if self._interp is not None and self._st is not None:
                self._interp.abort(self._st, 0)
            self.state = SupervisorState.STOPPED
        return Stopped(self.path)

    # ------------------------------------------------------------ term callbacks
    def _local(self, node: int) -> str:
        assert self.term is not None
        return self.term.leaf_child[node]

    def _start_leaf(self, node: int, value: str) -> Outcome | None:
        # A fresh start moves the walk forward: leaves ended behind it wait for the next walk.
        self._at = max(self._at, node)
        child = self.children[self._local(node)]
        bound = self._running.get(child.path)
        if bound is not None:
            # Concurrent use (the concurrent-use check reports it): one instance is one
            # process, so this leaf is bound to the running one; nothing is restarted.
            self._activate(node, True)
            self.transport.trace(EventKind.START, child.path, note="concurrent use: already running")
            bound[0].append(node)
            if child.path in self._visit_due:
                # Starting a leaf of a group walks its term (§4.2), here with work left.
                return self._visit(child.path, node)
            return None
        self._activate(node, True)
        self.transport.trace(EventKind.START, child.path)
        act = self._activations.get(child.path, 0) + 1
        self._activations[child.path] = act
        reply = self.transport.request(child.path, Start(child.path, act, value))
        if isinstance(reply, Ended):
            self._activate(node, False)
            return Outcome(bool(reply.ok), reply.value, reply.reason)
        self._running[child.path] = ([node], act)
        if isinstance(reply, Started) and reply.pending:
            self._visit_due.add(child.path)
            self._defer(node)
        return None

    def _stop_leaf(self, node: int) -> None:
        child = self.children[self._local(node)]
        entry = self._running.pop(child.path, None)
        self._visit_due.discard(child.path)
        if entry is None:
            return  # already stopped through another leaf bound to it: one stop only
        reply = self.transport.request(child.path, Stop(child.path))
        note = reply.note if isinstance(reply, Stopped) else ""
        self.transport.trace(EventKind.STOP, child.path, note=note)
        stopped = Outcome(False, reason="stopped")
        assert self._interp is not None and self._st is not None
        for other in entry[0]:
            self._activate(other, False)
            if other != node:
                # The other leaves bound to it end ✗ too; a walk from the root meets them.
                self._interp.mark_ended(self._st, other, stopped)
                self._defer(other)

    def _deactivate(self, node: int) -> None:
        self._activate(node, False)

    def _activate(self, node: int, active: bool) -> None:
        assert self.term is not None
        local = self.term.leaf_child[node]
        for label in self.term.leaf_labels[node]:
            self.transport.set_active(self.sets[(local, label)], active)

    def _end(self, out: Outcome) -> None:
        self.state = SupervisorState.ENDED
        kind = EventKind.DONE if out.ok else EventKind.FAIL
        self.transport.trace(kind, self.path, reason=out.reason, value=out.value if out.ok else "")

    # ------------------------------------------------------------ introspection
    def running_children(self) -> frozenset[str]:
        return frozenset(self._running)
