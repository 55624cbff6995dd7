"""Export an elaborated model to Promela, for cross-checking the verifier with SPIN.

The translation compiles ``shared/dca-language.md`` §4 into one Promela process:

* **Static structure.** Every group instance that a term can start gets a *region*: its
  type's term laid out once (a group's term "is a fresh copy each time the group
  starts", §4.1: the region is reset whenever the group is not running). Node 0 is the
  root instance. Each node has a 2-bit status ``s<i>``: 0 idle, 1 running, 2 ended ✓,
  3 ended ✗. Nothing else is stored: the phase of ``;`` ``:`` ``:;`` is read off the
  left side's status (ended means the right side is active), so the state vector is
  ``2 × nodes`` bits. A chain of one associative operator (``,`` ``;`` ``:``) is laid out
  as a balanced tree, which keeps reactions shallow. Scratch data of a reaction (dirty
  marks, the event chosen) is ``hidden``, outside the state vector.
* **Canonical configurations.** The descendants of an ended node are reset, and so is
  a group's region when the group ends or stops. This is the configuration encoding of
  :mod:`semantics.terms`, so the number of states SPIN stores is the number of *stable*
  configurations of :func:`semantics.explore.explore` (the root's two final states
  included), plus the idle initial state, plus one state per deadlock (below).
* **Run to completion.** The main ``do`` loop offers each controller event of §4.3 (the
  controller runs; its termination clause allows ``done`` and every input it ``needs``
  is fed, §4.4; ``may fail`` allows ``fail``) and the first reaction. One ``atomic``
  block picks an enabled event and then runs the complete §4.2 reaction in one
  ``d_step`` (in several inside the same block when it has more branches than SPIN
  allows in one, :data:`MAX_BRANCHES`): the leaves the event ends are marked dirty up
  to the root and ``react`` walks the dirty part from the root until nothing is pending
  (one rule per operator, aborts as post-order ``stop`` s). SPIN stores no state inside
  an atomic block, so each controller event with its whole reaction is one SPIN
  transition.
* **Deadlock = invalid end state.** The loop head carries an ``end`` label, so a stable
  configuration with no enabled event is a *valid* end state: the root has ended, or
  no running controller waits on an unfed input (only ``runs forever`` controllers are
  left: non-termination, not deadlock, §4.6). One more option fires exactly in the
  §4.6 deadlocks (no event enabled, the root running, some running controller blocked
  on an input that is not fed) and moves to ``false``, away from any end label: SPIN
  reports an "invalid end state" there. (Whether a blocked ``may terminate``
  controller counts is :func:`export`'s ``may_terminate_blocks``.)
* **Labels.** Each reaction ``printf`` s its §3 labels in §4.2 order (``LBL start(x)``), so a
  SPIN trail replayed with ``spin -t`` reads as a DCA trace; ``pan`` skips ``printf``
  while verifying, so this costs nothing.

Points that §4 leaves open are decided as :mod:`semantics.rules` decides them:
*concurrent use* — an instance is one process; a leaf that starts a running instance
is bound to it (a group's term is not restarted), and every event of the process
(``done``, ``fail``, ``stop``) ends every leaf bound to it; ``P # Q`` whose two sides end
in one reaction is won by ``P``. A ``P :; Q`` whose sides both end as soon as they start
reacts for ever (:mod:`semantics.rules` makes it a cycle of non-stable states): the
export says so in a comment and in :attr:`PromelaExport.divergent`, and the reaction
trips an ``assert`` after a bound on restarts (SPIN reports an assertion violation, not
a hang).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

from semantics.model import Bin, Kind, Leaf, Model, TermNode
from semantics.syntax import Op, Termination

__all__ = ["PromelaError", "PromelaExport", "export", "to_promela"]

IDLE, RUN, OK, KO = 0, 1, 2, 3

#: Chains of these operators are laid out as balanced trees (they are associative, §2), as
#: :mod:`semantics.terms` lays them out, so that both encode a configuration alike.
_REASSOCIABLE = frozenset({Op.PAR, Op.SEQ, Op.COND})
_STATUS = {OK: "OK", KO: "KO", RUN: "RUN", IDLE: "0"}


class PromelaError(ValueError):
    """The model cannot be translated (an unknown root)."""


# ------------------------------------------------------------ static structure
@dataclass(eq=False)
class _Node:
    """A node of a region (or node 0, the root instance)."""

    id: int
    kind: str  # "ctrl" (controller leaf), "group" (group leaf; node 0 is the root), "bin"
    region: str  # the group instance whose term this node belongs to ("" for node 0)
    op: Op | None = None
    pos: int | None = None
    instance: str = ""  # leaves: the instance bound to the leaf
    labels: tuple[str, ...] = ()
    children: list[_Node] = field(default_factory=list)  # bin: [P, Q]
    parent: _Node | None = None  # None at node 0 and at a region's term root

    @property
    def s(self) -> str:
        return f"s{self.id}"

    @property
    def d(self) -> str:
        return f"d{self.id}"

    def subtree(self) -> Iterator[_Node]:
        """This node and its descendants in the same region, pre-order."""
        yield self
        for c in self.children:
            yield from c.subtree()


class _Layout:
    """Regions of every group instance that some term reachable from ``root`` can start."""

    def __init__(self, model: Model, root: str) -> None:
        self.model = model
        self.nodes: list[_Node] = []
        self.root = self._new("group", "", instance=root)
        self.term_root: dict[str, _Node | None] = {}
        self.inst_leaves: dict[str, list[_Node]] = {root: [self.root]}
        todo = [root]
        while todo:
            nxt: list[str] = []
            for g in todo:
                term = model.term_of(g)
                start = len(self.nodes)
                self.term_root[g] = None if term is None else self._lay(term, g)
                for n in self.nodes[start:]:
                    if n.kind == "group" and n.instance not in self.term_root and n.instance not in nxt:
                        nxt.append(n.instance)
            todo = nxt
        self.instant: dict[int, bool] = {}
        self.divergent: list[str] = []
        for g in reversed(list(self.term_root)):  # children's regions were laid out after parents'
            r = self.term_root[g]
            if r is not None:
                self._instant(r)

    def _new(
        self,
        kind: str,
        region: str,
        *,
        instance: str = "",
        op: Op | None = None,
        pos: int | None = None,
        labels: tuple[str, ...] = (),
    ) -> _Node:
        n = _Node(len(self.nodes), kind, region, op=op, pos=pos, instance=instance, labels=labels)
        self.nodes.append(n)
        return n

    def _lay(self, t: TermNode, g: str) -> _Node:
        if isinstance(t, Leaf):
            path = f"{g}.{t.child}"
            kind = "group" if self.model.instance(path).kind is Kind.GROUP else "ctrl"
            n = self._new(kind, g, instance=path, pos=t.pos, labels=tuple(t.labels))
            self.inst_leaves.setdefault(path, []).append(n)
            return n
        assert isinstance(t, Bin)
        if t.op in _REASSOCIABLE:
            return self._lay_chain(t, g)
        return self._bin(t.op, t.pos, t.left, t.right, g)

    def _bin(self, op: Op, pos: int, left: TermNode | list[TermNode], right: TermNode | list[TermNode],
             g: str) -> _Node:
        n = self._new("bin", g, op=op, pos=pos)
        for side in (left, right):
            c = self._lay(side, g) if not isinstance(side, list) else self._balanced(op, pos, side, g)
            c.parent = n
            n.children.append(c)
        return n

    def _lay_chain(self, t: Bin, g: str) -> _Node:
        """A maximal chain of one associative operator, laid out as a balanced tree."""
        operands: list[TermNode] = []
        stack: list[TermNode] = [t]
        while stack:
            x = stack.pop()
            if isinstance(x, Bin) and x.op is t.op:
                stack += [x.right, x.left]
            else:
                operands.append(x)
        return self._balanced(t.op, t.pos, operands, g)

    def _balanced(self, op: Op, pos: int, operands: list[TermNode], g: str) -> _Node:
        if len(operands) == 1:
            return self._lay(operands[0], g)
        mid = len(operands) // 2
        return self._bin(op, pos, operands[:mid], operands[mid:], g)

    def _instant(self, n: _Node) -> bool:
        """Does a fresh start of ``n`` end within its first reaction (empty groups only)?"""
        if n.kind == "ctrl":
            out = False
        elif n.kind == "group":
            r = self.term_root.get(n.instance)
            out = r is None or self.instant.get(r.id, False)
        else:
            p, q = (self._instant(c) for c in n.children)
            if n.op is Op.REC and p and q:
                self.divergent.append(
                    f"the `:;` at term position {n.pos} in {n.region} reacts for ever: both of its "
                    "sides end as soon as they start"
                )
            out = (p or q) if n.op is Op.DIS else (p and q and n.op is not Op.REC)
        self.instant[n.id] = out
        return out


#: Branches (``::`` options) allowed in one ``d_step``: SPIN's ``MAXDSTEP`` bounds its jump
#: labels (2048 in SPIN 6); a bigger reaction is split into several ``d_step`` s.
MAX_BRANCHES = 450


def _branches(lines: list[str]) -> int:
    return sum(line.count("::") for line in lines)


def _comment(text: str) -> str:
    return " ".join(text.replace("*/", "* /").replace("/*", "/ *").split())


# ------------------------------------------------------------ code generation
class _Gen:
    """Emits the reaction code; every method returns Promela lines at indentation ``ind``."""

    def __init__(self, lay: _Layout, model: Model) -> None:
        self.lay = lay
        self.m = model

    def describe(self, n: _Node) -> str:
        if n.id == 0:
            return f"root {n.instance}"
        text = ""
        if n.pos is not None and 0 <= n.pos < len(self.m.positions):
            text = _comment(self.m.positions[n.pos].text)
            text = f" `{text[:57] + '...' if len(text) > 60 else text}`"
        if n.kind == "bin":
            assert n.op is not None
            return f"{n.op.value} in {n.region}{text}"
        lab = f"[{','.join(n.labels)}]" if n.labels else ""
        return f"{'group' if n.kind == 'group' else 'controller'} {n.instance}{lab}"

    # -- marking and ending
    def mark(self, n: _Node, ind: str) -> list[str]:
        """Mark ``n`` and its ancestors dirty, across group boundaries to the root.

        (:mod:`semantics.rules` stops at the first dirty ancestor; marking further only
        makes the walk revisit a settled node, which does nothing.)"""
        chain: list[_Node] = []
        cur: _Node | None = n
        while cur is not None:
            chain.append(cur)
            if cur.parent is None:
                break
            cur = cur.parent
        top = chain[-1]
        lines = self._wrap([f"{c.d} = 1;" for c in chain], ind)
        if top.id != 0:  # a region's term root: on to every running leaf bound to its group
            for m in self.lay.inst_leaves[top.region]:
                lines += [f"{ind}if :: {m.s} == RUN ->", *self.mark(m, ind + "   "), f"{ind}:: else fi;"]
        return lines

    def end_node(self, n: _Node, status: str, ind: str) -> list[str]:
        """``n`` ends with ``status``; its subtree (same region) is reset."""
        resets = [f"{c.s} = 0;" for c in list(n.subtree())[1:]]
        return [f"{ind}{n.s} = {status};", *self._wrap(resets, ind)]

    @staticmethod
    def _wrap(words: list[str], ind: str, width: int = 100) -> list[str]:
        out: list[str] = []
        line = ""
        for w in words:
            if line and len(ind) + len(line) + len(w) + 1 > width:
                out.append(ind + line)
                line = ""
            line = f"{line} {w}" if line else w
        if line:
            out.append(ind + line)
        return out

    def end_instance(self, inst: str, status: int, current: _Node | None, ind: str) -> list[str]:
        """Instance ``inst`` ended: its region is reset, every running leaf bound to it ends
        likewise, and those other than ``current`` are marked dirty."""
        lines: list[str] = []
        r = self.lay.term_root.get(inst)
        if r is not None:
            lines += self._wrap([f"{c.s} = 0;" for c in self._region(inst)], ind)
        for m in self.lay.inst_leaves.get(inst, []):
            if m is current:
                continue
            lines += [f"{ind}if :: {m.s} == RUN -> {m.s} = {_STATUS[status]};"]
            lines += [f"{ind}   {m.d} = 0;", *self.mark(m, ind + "   ")]
            lines += [f"{ind}:: else fi;"]
        return lines

    def _region(self, g: str) -> list[_Node]:
        r = self.lay.term_root.get(g)
        return [] if r is None else list(r.subtree())

    # -- splitting: SPIN bounds the branches of one d_step (MAXDSTEP jump labels)
    def sub_react(self, n: _Node, ind: str, split: bool) -> list[str]:
        return self.react_block(n, ind) if split else self.react(n, ind)

    def sub_abort(self, n: _Node, ind: str, split: bool) -> list[str]:
        return self.abort_block(n, ind) if split else self.abort(n, ind)

    def react_block(self, n: _Node, ind: str) -> list[str]:
        """``react(n)`` as one ``d_step`` if it is small enough, else its rule at the level of
        the enclosing ``atomic`` (no state is stored inside it either) with children as blocks."""
        code = self.react(n, ind + "  ")
        if _branches(code) <= MAX_BRANCHES:
            return [f"{ind}d_step {{", *code, f"{ind}}};"]
        return self.react(n, ind, split=True)

    def abort_block(self, n: _Node, ind: str) -> list[str]:
        code = self.abort(n, ind + "  ")
        if _branches(code) <= MAX_BRANCHES:
            return [f"{ind}d_step {{", *code, f"{ind}}};"]
        return self.abort(n, ind, split=True)

    # -- react
    def react(self, n: _Node, ind: str, split: bool = False) -> list[str]:
        """React ``n``: idle nodes start, dirty running nodes apply their rule."""
        i2 = ind + "   "
        body = self.rule(n, i2, split)
        return [
            f"{ind}if  /* react {_comment(self.describe(n))} */",
            f"{ind}:: ({n.s} == 0 || ({n.s} == RUN && {n.d})) -> {n.d} = 0;",
            *body,
            f"{ind}:: else -> skip",
            f"{ind}fi;",
        ]

    def rule(self, n: _Node, ind: str, split: bool = False) -> list[str]:
        if n.kind == "ctrl":
            return [f'{ind}if :: {n.s} == 0 -> printf("LBL start({n.instance})\\n"); {n.s} = RUN :: else fi;']
        if n.kind == "group":
            return self.rule_group(n, ind, split)
        assert n.op is not None
        p, q = n.children
        i2 = ind + "   "
        if n.op is Op.PAR:
            return [
                *self.sub_react(p, ind, split),
                f"{ind}t{n.id} = {p.s};",
                *self.sub_react(q, ind, split),
                f"{ind}if",
                f"{ind}:: (t{n.id} >= OK && {q.s} >= OK) ->",
                *self.end_node(n, f"((t{n.id} == OK && {q.s} == OK) -> OK : KO)", i2),
                f"{ind}:: else -> {n.s} = RUN",
                f"{ind}fi;",
            ]
        if n.op in (Op.SEQ, Op.COND):
            go_on = f"{p.s} >= OK" if n.op is Op.SEQ else f"{p.s} == OK"
            failed = [] if n.op is Op.SEQ else [f"{ind}:: {p.s} == KO ->", *self.end_node(n, "KO", i2)]
            return [
                *self.sub_react(p, ind, split),
                f"{ind}if",
                f"{ind}:: {p.s} == RUN -> {n.s} = RUN",
                *failed,
                f"{ind}:: {go_on} ->",
                *self.sub_react(q, i2, split),
                f"{i2}if",
                f"{i2}:: {q.s} >= OK ->",
                *self.end_node(n, q.s, i2 + "   "),
                f"{i2}:: else -> {n.s} = RUN",
                f"{i2}fi",
                f"{ind}fi;",
            ]
        if n.op is Op.DIS:
            return [
                *self.sub_react(p, ind, split),
                f"{ind}if",
                f"{ind}:: {p.s} >= OK ->  /* the left side wins */",
                *self.sub_abort(q, i2, split),
                *self.end_node(n, p.s, i2),
                f"{ind}:: else ->",
                *self.sub_react(q, i2, split),
                f"{i2}if",
                f"{i2}:: {q.s} >= OK ->  /* the right side wins */",
                *self.sub_abort(p, i2 + "   ", split),
                *self.end_node(n, q.s, i2 + "   "),
                f"{i2}:: else -> {n.s} = RUN",
                f"{i2}fi",
                f"{ind}fi;",
            ]
        assert n.op is Op.REC
        i3 = i2 + "   "
        return [
            f"{ind}do  /* P :; Q = P : (Q ; (P :; Q)) */",
            f"{ind}:: true ->",
            *self.sub_react(p, i2, split),
            f"{i2}if",
            f"{i2}:: {p.s} == RUN -> {n.s} = RUN; break",
            f"{i2}:: {p.s} == KO ->",
            *self.end_node(n, "KO", i3),
            f"{i3}break",
            f"{i2}:: {p.s} == OK ->",
            *self.sub_react(q, i3, split),
            f"{i3}if",
            f"{i3}:: {q.s} == RUN -> {n.s} = RUN; break",
            f"{i3}:: else ->  /* Q ended: a fresh copy of P :; Q */",
            *self.end_node(n, "RUN", i3 + "   "),
            f"{i3}   loops++;",
            f'{i3}   if :: loops > LOOPS -> printf("DIVERGENT reaction\\n"); assert(false) :: else fi',
            f"{i3}fi",
            f"{i2}fi",
            f"{ind}od;",
        ]

    def rule_group(self, n: _Node, ind: str, split: bool = False) -> list[str]:
        g = n.instance
        r = self.lay.term_root.get(g)
        lines = [f'{ind}if :: {n.s} == 0 -> printf("LBL start({g})\\n"); {n.s} = RUN :: else fi;']
        if r is None:
            return [
                *lines,
                f'{ind}printf("LBL done({g})\\n");',
                *self.end_instance(g, OK, n, ind),
                f"{ind}{n.s} = OK;",
            ]
        i2 = ind + "   "
        return [
            *lines,
            *self.sub_react(r, ind, split),
            f"{ind}if",
            f'{ind}:: {r.s} == OK -> printf("LBL done({g})\\n");',
            *self.end_instance(g, OK, n, i2),
            f"{i2}{n.s} = OK",
            f'{ind}:: {r.s} == KO -> printf("LBL fail({g})\\n");',
            *self.end_instance(g, KO, n, i2),
            f"{i2}{n.s} = KO",
            f"{ind}:: else -> skip",
            f"{ind}fi;",
        ]

    def abort(self, n: _Node, ind: str, split: bool = False) -> list[str]:
        """``stop(x)`` for every running instance under ``n``, post-order, left to right."""
        i2 = ind + "   "
        if n.kind == "ctrl":
            return [
                f'{ind}if :: {n.s} == RUN -> printf("LBL stop({n.instance})\\n");',
                *self.end_instance(n.instance, KO, n, i2),
                f"{i2}{n.s} = KO",
                f"{ind}:: else fi;",
            ]
        if n.kind == "group":
            r = self.lay.term_root.get(n.instance)
            inner = [] if r is None else self.sub_abort(r, i2, split)
            return [
                f"{ind}if :: {n.s} == RUN ->",
                *inner,
                f'{i2}if :: {n.s} == RUN -> printf("LBL stop({n.instance})\\n");',
                *self.end_instance(n.instance, KO, n, i2 + "   "),
                f"{i2}   {n.s} = KO",
                f"{i2}:: else fi",
                f"{ind}:: else fi;",
            ]
        p, q = n.children
        return [
            f"{ind}if :: {n.s} == RUN ->",
            *self.sub_abort(p, i2, split),
            *self.sub_abort(q, i2, split),
            f"{ind}:: else fi;",
        ]


# ------------------------------------------------------------ the export
@dataclass(frozen=True)
class PromelaExport:
    """The Promela text, with what a cross-check needs to read SPIN's numbers.

    ``n_nodes``: status variables (2 bits each); ``events``: the controller events the
    loop offers (``done(x)`` / ``fail(x)`` for every controller some term can start);
    ``can_deadlock``: whether the deadlock option exists at all (some controller that
    blocks has a needed input); ``divergent``: the ``:;`` whose reaction never ends."""

    text: str
    root: str
    n_nodes: int
    events: tuple[str, ...]
    can_deadlock: bool
    may_terminate_blocks: bool
    divergent: tuple[str, ...] = ()


def export(model: Model, root: str | None = None, *, may_terminate_blocks: bool = True) -> PromelaExport:
    """Translate ``model``, from ``root`` (default: its first root), to Promela.

    ``may_terminate_blocks`` chooses what a stuck configuration means when a ``may
    terminate`` controller waits on an unfed ``needs`` input and no ``terminates`` one
    does. By default it is a deadlock, as :mod:`dcaverify.checks.deadlock` decides (a
    blocked controller is one whose type could end, :class:`semantics.lts.StateInfo`);
    with ``False`` it is non-termination, the literal reading of §4.6's "only ``runs
    forever`` or ``may terminate`` controllers are running, and none can end". Raises
    :class:`PromelaError` for an unknown root.
    """
    if root is None:
        if not model.roots:
            raise PromelaError("the model has no root process to export (define `process main`)")
        root = model.roots[0]
    elif root not in model.roots:
        raise PromelaError(f"unknown root {root!r}; the roots of this model are: {', '.join(model.roots)}")
    lay = _Layout(model, root)
    gen = _Gen(lay, model)
    controllers = [
        x
        for x in lay.inst_leaves
        if x in model.instances and x != root and model.instances[x].kind is Kind.CONTROLLER
    ]
    controllers.sort(key=lambda x: min(n.id for n in lay.inst_leaves[x]))

    out: list[str] = [
        f"/* The DCA supervisor tree of `{root}`, exported by dcaverify.promela for SPIN.",
        " * Node status: 0 idle, RUN running, OK ended ok, KO ended with failure.",
        " * Deadlocks (shared/dca-language.md 4.6) are SPIN's invalid end states. */",
        "#define RUN 1",
        "#define OK 2",
        "#define KO 3",
        *[f"/* WARNING: {_comment(w)}; SPIN will report an assertion violation. */" for w in lay.divergent],
        f"#define LOOPS {4 * len(lay.nodes) + 8}  /* bound on :; restarts in one reaction */",
        "",
        "/* ---- configuration: one 2-bit status per node */",
    ]
    for n in lay.nodes:
        out.append(f"unsigned {n.s} : 2;  /* {_comment(gen.describe(n))} */")
    out.append("/* ---- scratch of one reaction, not part of the state */")
    out.append("hidden byte ev;  /* the event being handled */")
    out.append("hidden byte loops;")
    out += gen._wrap([f"hidden byte {n.d};" for n in lay.nodes], "")
    pars = [f"hidden byte t{n.id};" for n in lay.nodes if n.kind == "bin" and n.op is Op.PAR]
    out += gen._wrap(pars, "")
    out.append("")

    # Running, active connection sets, fed inputs (4.4).
    out.append("/* ---- running instances, active connection sets, fed inputs */")
    run_macro: dict[str, str] = {}
    for i, x in enumerate(controllers):
        run_macro[x] = f"R{i}"
        cond = " || ".join(f"{n.s} == RUN" for n in lay.inst_leaves[x])
        out.append(f"#define R{i} ({cond})  /* running({x}) */")
    act_macro: dict[tuple[str, str], str] = {}
    for j, cs in enumerate(model.connection_sets):
        acts = [n for n in lay.inst_leaves.get(cs.owner, []) if cs.label in n.labels]
        if not acts:
            continue
        act_macro[(cs.owner, cs.label)] = f"A{j}"
        cond = " || ".join(f"{n.s} == RUN" for n in acts)
        out.append(f"#define A{j} ({cond})  /* active({cs.owner}[{cs.label}]) */")

    def fed(ctrl: str, port: str) -> str:
        alts: list[str] = []
        for cs in model.connection_sets:
            act = act_macro.get((cs.owner, cs.label))
            if act is None:
                continue
            for conn in cs.connections:
                if conn.dst.instance == ctrl and conn.dst.port == port and conn.src.instance in run_macro:
                    alts.append(f"({act} && {run_macro[conn.src.instance]})")
        return "(" + " || ".join(dict.fromkeys(alts)) + ")" if alts else "0"

    events: list[tuple[str, str, str, int]] = []  # (label, guard, controller, new status)
    blockers: list[str] = []
    for x in controllers:
        ct = model.controller_type_of(x)
        feeds = [fed(x, port) for port in ct.needs]
        all_fed = " && ".join(feeds) if feeds else "1"
        if ct.can_terminate:
            events.append((f"done({x})", f"({run_macro[x]} && {all_fed})", x, OK))
        if ct.may_fail:
            events.append((f"fail({x})", run_macro[x], x, KO))
        blocks = ct.termination is Termination.TERMINATES or (
            ct.termination is Termination.MAY_TERMINATE and may_terminate_blocks
        )
        if feeds and blocks:
            blockers.append(f"({run_macro[x]} && !({all_fed}))")
    for k, (label, guard, _, _) in enumerate(events):
        out.append(f"#define E{k} {guard}  /* {label} enabled */")
    out.append(f"#define ANY ({' || '.join(f'E{k}' for k in range(len(events))) or '0'})")
    out.append(f"#define BLOCKED ({' || '.join(blockers) or '0'})  /* waits on an unfed input */")
    out.append("")

    ind = "            "
    effects: list[list[str]] = []  # per event: its effect on the leaves (marked dirty)
    for label, _, x, status in events:
        eff = [f'{ind}printf("LBL {label}\\n");']
        for m in lay.inst_leaves[x]:
            eff += [f"{ind}if :: {m.s} == RUN -> {m.s} = {_STATUS[status]};", *gen.mark(m, ind + "   ")]
            eff.append(f"{ind}:: else fi;")
        effects.append(eff)
    clear = gen._wrap([f"{n.d} = 0;" for n in lay.nodes], "         ")
    settle = [
        "         do  /* react from the root until nothing is pending */",
        f"         :: {lay.root.d} && {lay.root.s} < OK ->  /* (an ended root has nothing left) */",
    ]
    whole = gen.react(lay.root, ind)
    out += [
        "active proctype dca()",
        "{",
        "end_stable:  /* a stable configuration: a valid end state when no event is enabled */",
        "  do",
        "  :: atomic {",
        "       if",
        "       :: s0 == 0 -> ev = 1  /* the first reaction */",
    ]
    if _branches(whole) + sum(_branches(e) for e in effects) <= MAX_BRANCHES:
        # One d_step: the event chosen, its effect, the whole reaction.
        out += [f"       :: E{k} -> ev = {k + 2}  /* {ev[0]} */" for k, ev in enumerate(events)]
        out += [
            "       fi;",
            "       d_step {",
            "         loops = 0;",
            "         if",
            f"         :: ev == 1 -> {lay.root.d} = 1  /* react starts the root */",
        ]
        for k, eff in enumerate(effects):
            out += [f"         :: ev == {k + 2} ->", *eff]
        out += ["         fi;", "         ev = 0;", *settle, *whole]
        out += ["         :: else -> break", "         od;", *clear, "       }", "     }"]
    else:
        # Too big for one d_step (SPIN's MAXDSTEP): the reaction runs as several d_steps
        # inside the atomic block, which still stores no intermediate state.
        for k, (label, *_) in enumerate(events):
            out += [f"       :: E{k} -> d_step {{  /* {label} */", *effects[k], "          }"]
        out += ["       fi;", "       loops = 0;"]
        out += settle
        out += gen.react_block(lay.root, ind)
        out += ["         :: else -> break", "         od;", "       d_step {", *clear, "       }", "     }"]
    out[out.index("       :: s0 == 0 -> ev = 1  /* the first reaction */")] = (
        f"       :: s0 == 0 -> {lay.root.d} = 1; ev = 1  /* the first reaction */"
    )
    if blockers:
        out += [
            "  :: (s0 == RUN && !ANY && BLOCKED) ->",
            "deadlock:  /* 4.6: no controller event is enabled and an input is not fed */",
            "     false",
        ]
    out += ["  od", "}"]
    return PromelaExport(
        text="\n".join(out) + "\n",
        root=root,
        n_nodes=len(lay.nodes),
        events=tuple(e[0] for e in events),
        can_deadlock=bool(blockers),
        may_terminate_blocks=may_terminate_blocks,
        divergent=tuple(lay.divergent),
    )


def to_promela(model: Model, root: str | None = None, *, may_terminate_blocks: bool = True) -> str:
    """The Promela text of :func:`export` (``--promela FILE`` writes it)."""
    return export(model, root, may_terminate_blocks=may_terminate_blocks).text
