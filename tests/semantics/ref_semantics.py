"""A deliberately naive second implementation of §4, for cross-checking ``semantics.explore``.

Written straight from the text of ``shared/dca-language.md`` §4.2–§4.5, with none of the
explorer's machinery: terms are mutable object trees deep-copied per event, every walk
visits the whole tree, a reaction repeats whole walks until one changes nothing, and
configurations are keyed by their full (uncanonicalised) repr. Concurrent use follows
the same documented choice (one process per instance; its events end every leaf bound
to it). ``equivalent`` compares two LTSs modulo strong bisimulation on their labels.
"""

from __future__ import annotations

import copy
from collections import deque
from dataclasses import dataclass, field

from semantics.lts import Lts
from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.syntax import Op

IDLE, RUN, OK, FAIL = "idle", "run", "ok", "fail"


class TooLong(Exception):
    """A reaction that does not settle (divergent): the reference gives up."""


@dataclass
class N:
    op: Op | None
    st: str = IDLE
    left: N | None = None
    right: N | None = None
    path: str = ""
    group: bool = False
    labels: tuple[str, ...] = ()
    sub: N | None = None
    term: Bin | None = None  # operators: the term node they were made from (for fresh copies)
    gpath: str = ""

    def key(self) -> str:
        if self.op is None:
            inner = self.sub.key() if self.sub is not None else ""
            return f"{self.path}:{self.st}{{{inner}}}"
        assert self.left is not None and self.right is not None
        return f"({self.left.key()}{self.op.value}{self.right.key()}):{self.st}"

    def walk(self) -> list[N]:
        out = [self]
        if self.left is not None:
            out += self.left.walk()
        if self.right is not None:
            out += self.right.walk()
        if self.sub is not None:
            out += self.sub.walk()
        return out


def fresh(model: Model, term: TermNode, gpath: str) -> N:
    if isinstance(term, Leaf):
        path = f"{gpath}.{term.child}"
        return N(None, path=path, group=model.instances[path].kind is Kind.GROUP, labels=term.labels)
    assert isinstance(term, Bin)
    return N(
        term.op,
        left=fresh(model, term.left, gpath),
        right=fresh(model, term.right, gpath),
        term=term,
        gpath=gpath,
    )


@dataclass
class RefLts:
    n: int = 0
    edges: list[tuple[int, str, int]] = field(default_factory=list)


class Reference:
    def __init__(self, model: Model, root: str) -> None:
        self.model = model
        self.root_path = root
        self.out: list[str] = []

    # ---------------------------------------------------------------- helpers
    def leaves(self, root: N) -> list[N]:
        return [n for n in root.walk() if n.op is None]

    def running(self, root: N, path: str) -> bool:
        return any(n.path == path and n.st == RUN for n in self.leaves(root))

    def end_all(self, root: N, path: str, st: str) -> None:
        for n in self.leaves(root):
            if n.path == path and n.st == RUN:
                n.st = st
                n.sub = None

    # ---------------------------------------------------------------- react
    def react(self, top: N, n: N) -> str:
        if n.st in (OK, FAIL):
            return n.st
        if n.op is None:
            if n.st == IDLE:
                self.out.append(f"start({n.path})")
                shared = [m for m in self.leaves(top) if m.path == n.path and m.st == RUN]
                n.st = RUN
                if n.group:
                    if shared:
                        n.sub = shared[0].sub
                    else:
                        term = self.model.term_of(n.path)
                        n.sub = None if term is None else fresh(self.model, term, n.path)
                        if term is None:
                            self.out.append(f"done({n.path})")
                            self.end_all(top, n.path, OK)
                            return n.st
            if n.group and n.st == RUN:
                if n.sub is None:
                    return n.st
                ts = self.react(top, n.sub)
                if ts in (OK, FAIL):
                    self.out.append(f"{'done' if ts == OK else 'fail'}({n.path})")
                    self.end_all(top, n.path, ts)
            return n.st
        assert n.left is not None and n.right is not None
        if n.op is Op.PAR:
            a = self.react(top, n.left)
            b = self.react(top, n.right)
            if a != RUN and b != RUN:
                n.st = OK if a == OK and b == OK else FAIL
            else:
                n.st = RUN
        elif n.op is Op.SEQ:
            if self.react(top, n.left) == RUN:
                n.st = RUN
            else:
                n.st = self.react(top, n.right)
        elif n.op is Op.COND:
            a = self.react(top, n.left)
            n.st = RUN if a == RUN else FAIL if a == FAIL else self.react(top, n.right)
        elif n.op is Op.DIS:
            a = self.react(top, n.left)
            if a != RUN:
                self.abort(top, n.right)
                n.st = a
            else:
                b = self.react(top, n.right)
                if b != RUN:
                    self.abort(top, n.left)
                n.st = b
        elif n.op is Op.REC:
            rounds = 0
            while True:
                a = self.react(top, n.left)
                if a != OK:
                    n.st = a
                    break
                if self.react(top, n.right) == RUN:
                    n.st = RUN
                    break
                rounds += 1
                if rounds > 20:
                    raise TooLong
                # P : (Q ; (P :; Q)): a fresh copy of the loop.
                assert n.term is not None
                n.left = fresh(self.model, n.term.left, n.gpath)
                n.right = fresh(self.model, n.term.right, n.gpath)
        return n.st

    def abort(self, top: N, n: N) -> None:
        if n.st != RUN:
            return
        if n.op is None:
            if n.group and n.sub is not None:
                self.abort(top, n.sub)
            if n.st == RUN:
                self.out.append(f"stop({n.path})")
                self.end_all(top, n.path, FAIL)
            return
        assert n.left is not None and n.right is not None
        self.abort(top, n.left)
        self.abort(top, n.right)

    def settle(self, top: N) -> None:
        for _ in range(50):
            before = top.key()
            self.react(top, top)
            if top.key() == before:
                return
        raise TooLong

    # ---------------------------------------------------------------- events
    def fed(self, top: N) -> set[str]:
        out: set[str] = set()
        leaves = self.leaves(top)
        for cs in self.model.connection_sets:
            active = any(m.path == cs.owner and m.st == RUN and cs.label in m.labels for m in leaves)
            if not active:
                continue
            for c in cs.connections:
                if any(m.path == c.src.instance and m.st == RUN for m in leaves):
                    out.add(str(c.dst))
        return out

    def events(self, top: N) -> list[tuple[str, bool]]:
        fed = self.fed(top)
        evs: list[tuple[str, bool]] = []
        for p in self.model.descendants(self.root_path):
            inst = self.model.instances[p]
            if inst.kind is not Kind.CONTROLLER or not self.running(top, p):
                continue
            ct = self.model.controller_type_of(p)
            if ct.can_terminate and all(f"{p}.{q}" in fed for q in ct.needs):
                evs.append((p, True))
            if ct.may_fail:
                evs.append((p, False))
        return evs

    def explore(self, limit: int = 20_000) -> RefLts:
        res = RefLts()
        index: dict[str, int] = {}

        def new() -> int:
            res.n += 1
            return res.n - 1

        def chain(src: int, labels: list[str], dst_key: str) -> int | None:
            cur = src
            for j, lab in enumerate(labels):
                fresh_dst = dst_key not in index
                nxt = (index.setdefault(dst_key, new()) if j == len(labels) - 1 else new())
                res.edges.append((cur, lab, nxt))
                cur = nxt
                if j == len(labels) - 1:
                    return nxt if fresh_dst else None
            return None

        init = new()
        top = N(None, path=self.root_path, group=True)
        self.out = []
        self.settle(top)
        todo: deque[tuple[int, N]] = deque()
        s = chain(init, list(self.out), top.key())
        if s is not None:
            todo.append((s, top))
        while todo:
            if res.n > limit:
                raise TooLong
            sid, cfg = todo.popleft()
            if cfg.st != RUN:
                continue
            for p, ok in self.events(cfg):
                nxt = copy.deepcopy(cfg)
                self.out = [f"{'done' if ok else 'fail'}({p})"]
                self.end_all(nxt, p, OK if ok else FAIL)
                self.settle(nxt)
                d = chain(sid, list(self.out), nxt.key())
                if d is not None:
                    todo.append((d, nxt))
        return res


def reference_lts(model: Model, root: str | None = None) -> RefLts:
    return Reference(model, root or model.roots[0]).explore()


def equivalent(a: Lts, b: RefLts) -> bool:
    """Strong bisimilarity of the two initial states (naive signature refinement)."""
    off = a.n_states
    n = off + b.n
    succ: list[list[tuple[str, int]]] = [[] for _ in range(n)]
    for t in a.transitions:
        succ[t.src].append((str(t.label), t.dst))
    for s, lab, d in b.edges:
        succ[off + s].append((lab, off + d))
    block = [0] * n
    n_blocks = 1
    while True:
        sigs = [(block[s], frozenset((lab, block[d]) for lab, d in succ[s])) for s in range(n)]
        ids: dict[object, int] = {}
        new = [ids.setdefault(sig, len(ids)) for sig in sigs]
        if len(ids) == n_blocks:
            return new[a.initial] == new[off + 0]
        block, n_blocks = new, len(ids)
