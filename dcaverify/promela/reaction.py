"""The Promela code of one reaction (§4.2): one rule per operator, aborts, markings.

:class:`Gen` emits, for the static :class:`~dcaverify.promela.layout.Layout`, the code
that reacts a node (idle nodes start, dirty running nodes apply their rule), aborts a
subtree (``stop`` in post-order), ends an instance and marks the walk's dirty path. A
reaction with more branches than SPIN allows in one ``d_step`` (:data:`MAX_BRANCHES`) is
split into several. See :mod:`dcaverify.promela` for the whole translation.
"""

from __future__ import annotations

from typing import assert_never

from dcaverify.promela.layout import KO, OK, STATUS, Layout, Node
from semantics.model import Model
from semantics.operators import Op

__all__ = ["MAX_BRANCHES", "Gen", "branches", "comment", "fits_one_d_step", "wrap"]

#: Branches (``::`` options) allowed in one ``d_step``: SPIN's ``MAXDSTEP`` bounds its jump
#: labels (2048 in SPIN 6); a bigger reaction is split into several ``d_step`` s.
MAX_BRANCHES = 450


def branches(lines: list[str]) -> int:
    return sum(line.count("::") for line in lines)


def comment(text: str) -> str:
    return " ".join(text.replace("*/", "* /").replace("/*", "/ *").split())


def fits_one_d_step(n_branches: int) -> bool:
    """Whether code with ``n_branches`` options fits one ``d_step`` (reads :data:`MAX_BRANCHES`
    at call time, so a test can lower it)."""
    return n_branches <= MAX_BRANCHES


def wrap(words: list[str], ind: str, width: int = 100) -> list[str]:
    """``words`` joined by spaces into lines of at most ``width`` columns, each indented."""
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


# ------------------------------------------------------------ code generation
class Gen:
    """Emits the reaction code; every method returns Promela lines at indentation ``ind``."""

    def __init__(self, lay: Layout, model: Model) -> None:
        self.lay = lay
        self.m = model

    def describe(self, n: Node) -> str:
        if n.id == 0:
            return f"root {n.instance}"
        text = ""
        if n.pos is not None and 0 <= n.pos < len(self.m.positions):
            text = comment(self.m.positions[n.pos].text)
            text = f" `{text[:57] + '...' if len(text) > 60 else text}`"
        if n.kind == "bin":
            assert n.op is not None
            return f"{n.op.value} in {n.region}{text}"
        lab = f"[{','.join(n.labels)}]" if n.labels else ""
        return f"{'group' if n.kind == 'group' else 'controller'} {n.instance}{lab}"

    # -- marking and ending
    def mark(self, n: Node, ind: str) -> list[str]:
        """Mark ``n`` and its ancestors dirty, across group boundaries to the root.

        (:mod:`semantics.rules` stops at the first dirty ancestor; marking further only
        makes the walk revisit a settled node, which does nothing.)"""
        chain: list[Node] = []
        cur: Node | None = n
        while cur is not None:
            chain.append(cur)
            if cur.parent is None:
                break
            cur = cur.parent
        top = chain[-1]
        lines = wrap([f"{c.d} = 1;" for c in chain], ind)
        if top.id != 0:  # a region's term root: on to every running leaf bound to its group
            for m in self.lay.inst_leaves[top.region]:
                lines += [f"{ind}if :: {m.s} == RUN ->", *self.mark(m, ind + "   "), f"{ind}:: else fi;"]
        return lines

    def end_node(self, n: Node, status: str, ind: str) -> list[str]:
        """``n`` ends with ``status``; its subtree (same region) is reset."""
        resets = [f"{c.s} = 0;" for c in list(n.subtree())[1:]]
        return [f"{ind}{n.s} = {status};", *wrap(resets, ind)]

    def end_instance(self, inst: str, status: int, current: Node | None, ind: str) -> list[str]:
        """Instance ``inst`` ended: its region is reset, every running leaf bound to it ends
        likewise, and those other than ``current`` are marked dirty."""
        lines: list[str] = []
        r = self.lay.term_root.get(inst)
        if r is not None:
            lines += wrap([f"{c.s} = 0;" for c in self._region(inst)], ind)
        for m in self.lay.inst_leaves.get(inst, []):
            if m is current:
                continue
            lines += [f"{ind}if :: {m.s} == RUN -> {m.s} = {STATUS[status]};"]
            lines += [f"{ind}   {m.d} = 0;", *self.mark(m, ind + "   ")]
            lines += [f"{ind}:: else fi;"]
        return lines

    def _region(self, g: str) -> list[Node]:
        r = self.lay.term_root.get(g)
        return [] if r is None else list(r.subtree())

    # -- splitting: SPIN bounds the branches of one d_step (MAXDSTEP jump labels)
    def sub_react(self, n: Node, ind: str, split: bool) -> list[str]:
        return self.react_block(n, ind) if split else self.react(n, ind)

    def sub_abort(self, n: Node, ind: str, split: bool) -> list[str]:
        return self.abort_block(n, ind) if split else self.abort(n, ind)

    def react_block(self, n: Node, ind: str) -> list[str]:
        """``react(n)`` as one ``d_step`` if it is small enough, else its rule at the level of
        the enclosing ``atomic`` (no state is stored inside it either) with children as blocks."""
        code = self.react(n, ind + "  ")
        if fits_one_d_step(branches(code)):
            return [f"{ind}d_step {{", *code, f"{ind}}};"]
        return self.react(n, ind, split=True)

    def abort_block(self, n: Node, ind: str) -> list[str]:
        code = self.abort(n, ind + "  ")
        if fits_one_d_step(branches(code)):
            return [f"{ind}d_step {{", *code, f"{ind}}};"]
        return self.abort(n, ind, split=True)

    # -- react
    def react(self, n: Node, ind: str, split: bool = False) -> list[str]:
        """React ``n``: idle nodes start, dirty running nodes apply their rule."""
        i2 = ind + "   "
        body = self.rule(n, i2, split)
        return [
            f"{ind}if  /* react {comment(self.describe(n))} */",
            f"{ind}:: ({n.s} == 0 || ({n.s} == RUN && {n.d})) -> {n.d} = 0;",
            *body,
            f"{ind}:: else -> skip",
            f"{ind}fi;",
        ]

    def rule(self, n: Node, ind: str, split: bool = False) -> list[str]:
        if n.kind == "ctrl":
            return [f'{ind}if :: {n.s} == 0 -> printf("LBL start({n.instance})\\n"); {n.s} = RUN :: else fi;']
        if n.kind == "group":
            return self.rule_group(n, ind, split)
        assert n.op is not None
        p, q = n.children
        match n.op:
            case Op.PAR:
                return self.rule_par(n, p, q, ind, split)
            case Op.SEQ | Op.COND:
                return self.rule_chain(n, p, q, ind, split)
            case Op.DIS:
                return self.rule_dis(n, p, q, ind, split)
            case Op.REC:
                return self.rule_rec(n, p, q, ind, split)
            case _:
                assert_never(n.op)

    def rule_par(self, n: Node, p: Node, q: Node, ind: str, split: bool) -> list[str]:
        """``P , Q``: react both; ended when both have, ✓ iff both ✓."""
        i2 = ind + "   "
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

    def rule_chain(self, n: Node, p: Node, q: Node, ind: str, split: bool) -> list[str]:
        """``P ; Q`` (Q once P has ended) and ``P : Q`` (Q once P has ended ✓; P ✗ ends ✗)."""
        i2 = ind + "   "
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

    def rule_dis(self, n: Node, p: Node, q: Node, ind: str, split: bool) -> list[str]:
        """``P # Q``: the first side to end wins (P when both do) and the other is aborted."""
        i2 = ind + "   "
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

    def rule_rec(self, n: Node, p: Node, q: Node, ind: str, split: bool) -> list[str]:
        """``P :; Q`` = ``P : (Q ; (P :; Q))``, with a bound on restarts in one reaction."""
        i2 = ind + "   "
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

    def rule_group(self, n: Node, ind: str, split: bool = False) -> list[str]:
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

    def abort(self, n: Node, ind: str, split: bool = False) -> list[str]:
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
