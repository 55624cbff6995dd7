"""An independent, deliberately simple reference implementation of §4 of
``shared/dca-language.md``, written from the language document only (not from
``semantics/terms.py``, ``rules.py`` or ``explore.py``), to cross-check ``semantics.explore``.

It is a direct recursive interpreter over the model's term trees. A configuration is a
nested tuple (hashable, compared structurally):

* ``("leaf", path, labels, st)`` — an occurrence of instance ``path`` in a term, with the
  connection-set labels it activates; ``st`` is ``"idle"``, ``"run"`` (a controller) or
  ``("grp", sub)`` (a running group and the configuration of its fresh term, ``None`` for
  an empty one);
* ``("end", ok)`` — a term that has ended, ✓ (``True``) or ✗ (``False``); a compound term
  that ends collapses to this, since nothing in it can act any more (§4.2);
* ``(op, left, right)`` for ``op`` in ``, ; : #`` — a started binary term; the right side of
  ``;`` and ``:`` is the unstarted fresh copy until the left side has ended;
* ``("rec", p, q, group)`` — an unstarted ``p :; q`` (model term nodes, and the group path
  that names their leaves); reacting it unfolds it into ``p : (q ; (p :; q))`` (§4.2),
  one copy at a time.

Decisions where §4 leaves a choice (documented so a disagreement can be traced):

* A controller event is an event of the *instance* (§4.3: "a running controller x may do
  done(x) … the event ends x"): ``done(x)`` / ``fail(x)`` ends every running occurrence
  of ``x`` at once, and is one transition however many occurrences run (``a, a``).
* An abort (§4.2) emits ``stop(x)`` once for each running instance in the aborted part
  ("for every running instance x in it"), in post-order, left to right.
* Occurrences stay independent otherwise: an occurrence of ``x`` outside an aborted part
  keeps running when ``x`` is stopped inside it. §4 does not say how two running
  occurrences of one instance interact (that is the *concurrent use* the checker reports),
  so :attr:`Reference.concurrent_use` records whether a spec ever starts an instance that
  is already running, and the cross-check does not hold such specs to agreement.
* The root is an instance like any group: the initial state is the idle root, and the
  root's ``done``/``fail`` leads to a final state with no successors (§4.5).
* States inside a chain are fresh (never shared); stable configurations are shared.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from dcaverify.bisim.generic import GenericLts
from semantics.model import Bin, Kind, Leaf, Model, PortRef, TermNode
from semantics.syntax import Op

Config = Any  # nested tuples as described above

MAX_REACTION = 10_000  # labels in one reaction; more means an instantaneous loop


class ReferenceError_(Exception):
    """The reference interpreter cannot go on (state limit, instantaneous loop)."""


class Reference:
    """The reference semantics of one model and root."""

    def __init__(self, model: Model, root: str | None = None) -> None:
        self.model = model
        self.root = root if root is not None else model.roots[0]
        self.concurrent_use = False  # set by lts(): an instance was started while running

    # ------------------------------------------------------------ fresh terms
    def fresh(self, node: TermNode, group: str) -> Config:
        """The idle configuration of a term node of group ``group``."""
        if isinstance(node, Leaf):
            return ("leaf", f"{group}.{node.child}", tuple(node.labels), "idle")
        assert isinstance(node, Bin)
        if node.op is Op.REC:
            return ("rec", node.left, node.right, group)
        return (node.op.value, self.fresh(node.left, group), self.fresh(node.right, group))

    # ------------------------------------------------------------ §4.2 reaction
    def react(self, t: Config, out: list[str]) -> Config:
        if len(out) > MAX_REACTION:
            raise ReferenceError_("a reaction that never ends (an instantaneous loop)")
        kind = t[0]
        if kind == "end":
            return t
        if kind == "leaf":
            return self._react_leaf(t, out)
        if kind == "rec":
            _, p, q, group = t
            unfolded = (":", self.fresh(p, group), (";", self.fresh(q, group), ("rec", p, q, group)))
            return self.react(unfolded, out)
        _, left, right = t
        if kind == ",":
            left = self.react(left, out)
            right = self.react(right, out)
            if left[0] == "end" and right[0] == "end":
                return ("end", left[1] and right[1])
            return (",", left, right)
        if kind == ";":
            left = self.react(left, out)
            if left[0] == "end":
                return self.react(right, out)  # however P ended, the whole continues as Q
            return (";", left, right)
        if kind == ":":
            left = self.react(left, out)
            if left[0] == "end":
                return self.react(right, out) if left[1] else ("end", False)
            return (":", left, right)
        if kind == "#":
            left = self.react(left, out)
            if left[0] == "end":
                self.abort(right, out)
                return left
            right = self.react(right, out)
            if right[0] == "end":
                self.abort(left, out)
                return right
            return ("#", left, right)
        raise AssertionError(f"unknown configuration {t!r}")

    def _react_leaf(self, t: Config, out: list[str]) -> Config:
        _, path, labels, st = t
        inst = self.model.instances[path]
        if inst.kind is Kind.CONTROLLER:
            if st == "idle":
                out.append(f"start({path})")
                return ("leaf", path, labels, "run")
            return t
        if st == "idle":
            out.append(f"start({path})")
            node = self.model.term_of(path)
            sub = None if node is None else self.fresh(node, path)
        else:
            sub = st[1]
        if sub is not None:
            sub = self.react(sub, out)
        if sub is None or sub[0] == "end":
            ok = True if sub is None else sub[1]
            out.append(f"{'done' if ok else 'fail'}({path})")
            return ("end", ok)
        return ("leaf", path, labels, ("grp", sub))

    def abort(self, t: Config, out: list[str]) -> None:
        """``stop(x)`` for every running instance in ``t``, children before their group."""
        labels: list[str] = []
        self._abort(t, labels)
        seen: set[str] = set()
        for label in labels:
            if label not in seen:
                seen.add(label)
                out.append(label)

    def _abort(self, t: Config, out: list[str]) -> None:
        kind = t[0]
        if kind in ("end", "rec"):
            return
        if kind == "leaf":
            _, path, _labels, st = t
            if st == "idle":
                return
            if st != "run" and st[1] is not None:
                self._abort(st[1], out)
            out.append(f"stop({path})")
            return
        self._abort(t[1], out)
        self._abort(t[2], out)

    # ------------------------------------------------------------ §4.3 / §4.4
    def running(self, t: Config, acc: list[Config]) -> None:
        """The running leaf occurrences of ``t`` (groups and controllers), pre-order."""
        kind = t[0]
        if kind in ("end", "rec"):
            return
        if kind == "leaf":
            st = t[3]
            if st != "idle":
                acc.append(t)
                if st != "run" and st[1] is not None:
                    self.running(st[1], acc)
            return
        self.running(t[1], acc)
        self.running(t[2], acc)

    def events(self, config: Config) -> list[str]:
        """The enabled controller events of a stable configuration, sorted."""
        leaves: list[Config] = []
        self.running(config, leaves)
        running = {leaf[1] for leaf in leaves}
        controllers = {p for p in running if self.model.instances[p].kind is Kind.CONTROLLER}
        fed: set[PortRef] = set()
        sets = self.model.sets_by_owner
        for leaf in leaves:
            for label in leaf[2]:
                cs = sets.get((leaf[1], label))
                if cs is None:
                    continue
                for conn in cs.connections:
                    if conn.src.instance in controllers:
                        fed.add(conn.dst)
        result: list[str] = []
        for x in sorted(controllers):
            ct = self.model.controller_type_of(x)
            if ct.can_terminate and all(PortRef(x, q) in fed for q in ct.needs):
                result.append(f"done({x})")
            if ct.may_fail:
                result.append(f"fail({x})")
        return result

    def fire(self, config: Config, event: str) -> tuple[Config, list[str]]:
        """Apply a controller event, then the reaction from the root: the next stable
        configuration and the chain's labels after the event."""
        ok = event.startswith("done(")
        path = event[event.index("(") + 1 : -1]
        ended = self._end_instance(config, path, ok)
        out: list[str] = []
        return self.react(ended, out), out

    def _end_instance(self, t: Config, path: str, ok: bool) -> Config:
        kind = t[0]
        if kind in ("end", "rec"):
            return t
        if kind == "leaf":
            st = t[3]
            if st == "run" and t[1] == path:
                return ("end", ok)
            if st != "idle" and st != "run" and st[1] is not None:
                return ("leaf", t[1], t[2], ("grp", self._end_instance(st[1], path, ok)))
            return t
        return (kind, self._end_instance(t[1], path, ok), self._end_instance(t[2], path, ok))

    # ------------------------------------------------------------ §4.5 the LTS
    def lts(self, max_states: int = 100_000) -> GenericLts:
        """The LTS: state 0 the idle root; chains of fresh states between stable
        configurations; the root's end leads to a state without successors."""
        transitions: list[tuple[int, str, int]] = []
        n = 1
        index: dict[Config, int] = {}

        def chain(src: int, labels: list[str], dst_config: Config, before: set[str]) -> bool:
            nonlocal n
            is_new = dst_config not in index
            if is_new:
                index[dst_config] = n
                n += 1
            self._note_concurrent_use(before, labels)
            cur = src
            for i, label in enumerate(labels):
                if i == len(labels) - 1:
                    nxt = index[dst_config]
                else:
                    nxt = n
                    n += 1
                transitions.append((cur, label, nxt))
                cur = nxt
            return is_new

        idle_root: Config = ("leaf", self.root, (), "idle")
        first_labels: list[str] = []
        first = self.react(idle_root, first_labels)
        queue: deque[Config] = deque()
        if chain(0, first_labels, first, set()):
            queue.append(first)
        while queue:
            config = queue.popleft()
            if n > max_states:
                raise ReferenceError_(f"more than {max_states} states")
            if config[0] == "end":
                continue  # the root has ended: a final state
            src = index[config]
            leaves: list[Config] = []
            self.running(config, leaves)
            for event in self.events(config):
                nxt, labels = self.fire(config, event)
                if chain(src, [event, *labels], nxt, {leaf[1] for leaf in leaves}):
                    queue.append(nxt)
        return GenericLts(0, n, tuple(transitions))


    def _note_concurrent_use(self, running: set[str], labels: list[str]) -> None:
        """Replay a chain on the set of running instances; a ``start`` of one that runs
        already is concurrent use (§4.6)."""
        running = set(running)
        for label in labels:
            kind, _, rest = label.partition("(")
            path = rest[:-1]
            if kind == "start":
                if path in running:
                    self.concurrent_use = True
                running.add(path)
            else:
                running.discard(path)


def reference_lts(model: Model, root: str | None = None, max_states: int = 100_000) -> GenericLts:
    """The reference LTS of ``model`` for ``root`` (default: its first root)."""
    return Reference(model, root).lts(max_states)
