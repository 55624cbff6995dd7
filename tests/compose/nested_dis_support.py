"""Random specs with a ``#`` inside a nest group, for the compositional engine's tests of
nested ``#`` expansion (``decompose(..., nested_dis=True)``, docs/compositional.md).

:func:`nested_dis_specs` draws specs whose root ``main`` (or the group ``Team`` it runs
alone) has a term that is a ``,`` of 2–4 operands, or a root ``#`` of ``,`` chains of them,
where at least one operand is an instance of the group type ``D`` whose term is
``(L) # (R)``, ``L`` and ``R`` ``,`` chains of 1–3 *parts*. A part is a controller (a type
of :data:`tests.compose.compose_support.TYPES`: terminates, may fail, runs forever, needs
an unfed input, uses arm ...), a small controller term (``a ; b``, ``a : b``), an instance
of the group type ``C`` (a ``,`` term), an instance of the group type ``E`` (a ``#`` term
of its own: two levels of nested ``#``; ``C`` may run one too: three levels), or a fed pair
``s[l] # n`` (a sensor feeding a needy controller inside the part). A third of the ``D``
types are *races*: every part ends (controllers that terminate, alone or in a ``;`` or
``:``), so which side ends nearer — in steps and in the ``stop`` s of the loser — matters.
The root may run several instances of ``D`` (one exploration, renamed), instances of ``C``
and ``E``, and an unfed controller that waits for ever (every flat deadlock then combines
the nearest quiescent states of the other operands).

So that the fall-back paths run too, some specs declare ``runs forever`` on ``D`` or
``E``, give the root a user property (over its instances or those inside a ``D``), give
``D`` a user property of its own (``D`` is then not split), link ``D``'s two sides by a
connection (its sides interact: not split), share an instance between two root operands
or connect two root operands (the root is then not decomposed at all).

The flat LTSs stay small: at most :data:`BUDGET` controllers in all, so the flat engine
finishes within 50,000 states, typically in well under a second.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

from hypothesis import strategies as st

from dcaverify.compose.structure import Decomposition, decompose
from semantics.model import Bin, Model
from semantics.operators import Op
from tests.compose.compose_support import TYPES, process_body, type_decls

__all__ = ["BUDGET", "Drawn", "expands_nested_dis", "nested_dis_specs", "small_part"]

#: the most controllers a drawn spec has (the flat LTS's size grows with them)
BUDGET = 9

#: controller types of parts; N and NF unfed (deadlock), R and RF never end (a side that never wins)
_CTRL = sorted(TYPES)
#: the parts of the nested `#` groups: every type, those that end more often (so that both
#: sides of a `#` can often win, and which side ends nearer matters)
_PART = [*_CTRL, "T", "T", "TF", "A", "A", "B"]
#: a race: a `#` group whose parts all end (the nearer side's end, in steps and stops, decides)
_ENDING = ["T", "TF", "A", "B"]
_PART_KINDS = ("ctrl", "ctrl", "ctrl", "seq", "cond", "comma", "dis", "fed")
#: "needy": an unfed controller beside, waiting for ever: every flat deadlock then combines
#: the nearest quiescent states of the other operands (the nearest end of a nested `#`)
_ROOT_KINDS = ("D", "D", "D", "ctrl", "term", "C", "E", "needy")


@dataclass
class _Group:
    """A group type being drawn: its instances, connection sets and term parts."""

    insts: list[str] = field(default_factory=list)
    conns: list[str] = field(default_factory=list)
    count: int = 0  # controllers below it (group instances counted by their controllers)
    groups: set[str] = field(default_factory=set)  # the group parts drawn so far (comma, dis)

    def ctrl(self, name: str, t: str) -> str:
        self.insts.append(f"{name} instof {t}();")
        self.count += 1
        return name


def _draw_e(draw: st.DrawFn) -> tuple[str, int]:
    """``E``: a ``#`` of controllers (2 or 3 of them); its text and its controllers."""
    g = _Group()
    names = [g.ctrl(f"e{i}", draw(st.sampled_from(_PART))) for i in range(1, 4)]
    term = draw(st.sampled_from(["e1 # e2", "e1 # (e2 , e3)", "(e1 , e2) # e3", "e2 # e1"]))
    used = [n for n in names if n in term]
    g.insts = [i for i in g.insts if i.split()[0] in used]
    props = " properties { runs forever; }\n" if draw(st.integers(0, 4)) == 0 else ""
    text = (
        f"process E() {{\n instantiated_processes {{ {' '.join(g.insts)} }}\n"
        f" internal_event_actions {{ {term} }}\n{props}}}\n"
    )
    return text, len(used)


def _draw_c(draw: st.DrawFn, e_count: int) -> tuple[str, int]:
    """``C``: a ``,`` of two controllers, or of a controller and an ``E``."""
    g = _Group()
    g.ctrl("u", draw(st.sampled_from(_PART)))
    if draw(st.integers(0, 2)) == 0:
        g.insts.append("x instof E();")
        g.count += e_count
        term = draw(st.sampled_from(["u , x", "x , u"]))
    else:
        g.ctrl("v", draw(st.sampled_from(_PART)))
        term = "u , v"
    text = (
        f"process C() {{\n instantiated_processes {{ {' '.join(g.insts)} }}\n"
        f" internal_event_actions {{ {term} }}\n}}\n"
    )
    return text, g.count


class Drawn(Protocol):
    """A group type being drawn, as :func:`small_part` adds to it."""

    conns: list[str]

    def ctrl(self, name: str, t: str) -> str: ...


#: the part kinds :func:`small_part` draws (no group instance)
_SMALL = ("ctrl", "seq", "cond", "fed")


def small_part(draw: st.DrawFn, g: Drawn, name: str, kind: str, types: Sequence[str], pair: str) -> str:
    """A part of ``kind`` (one of :data:`_SMALL`) named ``name``, its instances added to
    ``g``: a controller of one of ``types``, a ``;`` or ``:`` of two (named ``name`` + each
    letter of ``pair``), or a fed pair ``s[l] # n`` (a sensor feeding a needy controller)."""
    if kind == "ctrl":
        return g.ctrl(name, draw(st.sampled_from(types)))
    if kind in ("seq", "cond"):
        a = g.ctrl(f"{name}{pair[0]}", draw(st.sampled_from(types)))
        b = g.ctrl(f"{name}{pair[1]}", draw(st.sampled_from(types)))
        return f"({a} {';' if kind == 'seq' else ':'} {b})"
    assert kind == "fed", kind
    s = g.ctrl(f"{name}s", draw(st.sampled_from(["S", "SE"])))
    n = g.ctrl(f"{name}n", draw(st.sampled_from(["N", "NF"])))
    g.conns.append(f"internal_connections({s}, l) {{ {s}, Out -> {n}, In; }}")
    return f"({s}[l] # {n})"


def _draw_part(draw: st.DrawFn, g: _Group, name: str, sizes: dict[str, int], room: int, race: bool) -> str:
    """One part of ``D``'s term, named ``name`` (its instances added to ``g``); at most
    ``room`` controllers (a controller when nothing bigger fits); ``race``: a part that
    ends (controllers of :data:`_ENDING`, alone or in a ``;`` or ``:``)."""
    cost = {"ctrl": 1, "seq": 2, "cond": 2, "fed": 2, "comma": sizes["C"], "dis": sizes["E"]}
    kinds = ("ctrl", "seq", "cond") if race else _PART_KINDS
    # one instance of each group type at most: their controllers make the flat LTS grow fast
    kind = draw(st.sampled_from([k for k in kinds if cost[k] <= room and k not in g.groups]))
    if kind in ("comma", "dis"):
        g.groups.add(kind)
    if kind in _SMALL:
        return small_part(draw, g, name, kind, _ENDING if race else _PART, "ab")
    gtype = "C" if kind == "comma" else "E"
    g.insts.append(f"{name} instof {gtype}();")
    g.count += sizes[gtype]
    return name


def _draw_d(draw: st.DrawFn, sizes: dict[str, int], room: int) -> tuple[str, int, list[str]]:
    """``D``: ``(L) # (R)``; its text, its controllers and the names of its controller parts."""
    g = _Group()
    sides: list[list[str]] = []
    race = draw(st.integers(0, 2)) == 0
    for side, n in (("l", draw(st.integers(1, 3))), ("r", draw(st.integers(1, 3)))):
        parts: list[str] = []
        for i in range(n):
            left = room - g.count - (1 if side == "l" else 0)  # keep one for the right side
            if left < 1 and parts:
                break
            parts.append(_draw_part(draw, g, f"{side}{i}", sizes, max(left, 1), race))
        sides.append(parts)
    # rarely, a connection from the left side to the right: the sides interact (not split)
    if draw(st.integers(0, 9)) == 0:
        g.ctrl("xs", "S")
        g.ctrl("xn", "N")
        g.conns.append("internal_connections(xs, l) { xs, Out -> xn, In; }")
        sides[0].append("xs[l]")
        sides[1].append("xn")
    term = f"({' , '.join(sides[0])}) # ({' , '.join(sides[1])})"
    ctrls = [i.split()[0] for i in g.insts if not i.endswith(("C();", "E();"))]
    props = ""
    extra = draw(st.integers(0, 9))
    if extra <= 1:
        props = " properties { runs forever; }\n"
    elif extra == 2 and len(ctrls) >= 2:
        # a property of D itself: D is then one operand (not split)
        props = f" properties {{ never running({ctrls[0]}) && running({ctrls[-1]}); }}\n"
    text = (
        f"process D() {{\n instantiated_processes {{ {' '.join(g.insts)} }}\n "
        + " ".join(g.conns)
        + f"\n internal_event_actions {{ {term} }}\n{props}}}\n"
    )
    return text, g.count, ctrls


@st.composite
def nested_dis_specs(draw: st.DrawFn) -> str:
    """A spec text (see the module docstring)."""
    e_text, e_count = _draw_e(draw)
    c_text, c_count = _draw_c(draw, e_count)
    sizes = {"C": c_count, "E": e_count}
    d_text, d_count, d_ctrls = _draw_d(draw, sizes, BUDGET - 2)
    insts: list[str] = []
    operands: list[str] = []
    conns: list[str] = []
    used = 0
    n_ops = draw(st.integers(2, 4))
    first_d = draw(st.integers(0, n_ops - 1))  # where the one sure `D` instance stands
    k = 0
    for i in range(n_ops):
        room = BUDGET - used - (d_count if i < first_d else 0)
        kind = "D" if i == first_d else draw(st.sampled_from(_ROOT_KINDS))
        cost = {"D": d_count, "C": c_count, "E": e_count, "ctrl": 1, "needy": 1, "term": 2}[kind]
        if kind != "D" or i != first_d:
            if cost > room:
                kind, cost = "ctrl", 1
            if cost > room:
                continue
        used += cost
        if kind in ("ctrl", "needy"):
            insts.append(f"c{k} instof {draw(st.sampled_from(_CTRL)) if kind == 'ctrl' else 'N'}();")
            operands.append(f"c{k}")
        elif kind == "term":
            a, b = f"c{k}", f"c{k}b"
            insts.append(f"{a} instof {draw(st.sampled_from(_CTRL))}();")
            insts.append(f"{b} instof {draw(st.sampled_from(_CTRL))}();")
            operands.append(f"({a} {draw(st.sampled_from([';', ':', '#']))} {b})")
        else:
            name = f"{kind.lower()}{k}"
            insts.append(f"{name} instof {kind}();")
            operands.append(name)
        k += 1
    if len(operands) < 2:
        insts.append(f"c{k} instof T();")
        operands.append(f"c{k}")
        k += 1
    names = [i.split()[0] for i in insts]
    interact = draw(st.sampled_from(["none"] * 8 + ["shared", "connection"]))
    if interact == "shared":
        # an instance in two operands: the root is not decomposed
        operands[-1] = f"({operands[-1]} ; {names[0]})"
    elif interact == "connection" and used + 2 <= BUDGET + 1:
        insts.append(f"src{k} instof S();")
        insts.append(f"dst{k} instof N();")
        conns.append(f"internal_connections(src{k}, l) {{ src{k}, Out -> dst{k}, In; }}")
        operands.extend([f"src{k}[l]", f"dst{k}"])
    # a user property of the root: over an instance inside a `D` and another, or two of its own
    props = ""
    if draw(st.integers(0, 5)) == 0:
        ds = [n for n in names if n.startswith("d")]
        x = f"{ds[0]}.{draw(st.sampled_from(d_ctrls))}" if ds and d_ctrls else names[0]
        y = draw(st.sampled_from([*names, *(f"{ds[0]}.{c}" for c in d_ctrls[:2])] if ds else names))
        prop = draw(
            st.sampled_from(
                [
                    f"never running({x}) && running({y});",
                    f"start({y}) only after done({x});",
                    f"after start({x}) eventually done({y});",
                ]
            )
        )
        props = f" properties {{ {prop} }}\n"
    root_term = " , ".join(operands)
    if len(operands) >= 2 and draw(st.integers(0, 3)) == 0:
        cut = draw(st.integers(1, len(operands) - 1))
        root_term = f"({' , '.join(operands[:cut])}) # ({' , '.join(operands[cut:])})"
    decls = type_decls()
    body = process_body(insts, conns, root_term, props)
    groups = e_text + c_text + d_text
    if draw(st.integers(0, 3)) == 0:
        # the operands one group below the root (`main` runs `team` alone)
        main = (
            "process main() {\n instantiated_processes { t instof Team(); }\n"
            " internal_event_actions { t }\n}\n"
        )
        return decls + groups + "process Team()" + body + main
    return decls + groups + "process main()" + body


def expands_nested_dis(model: Model, root: str) -> bool:
    """Whether ``decompose(model, root, nested_dis=True)`` follows a group whose term is a
    ``#`` down to its leaves (an operand lies inside it: some nest group runs a ``#``)."""
    dec = decompose(model, root, nested_dis=True)
    if not isinstance(dec, Decomposition):
        return False
    ops = [op for ph in (dec.phases or (dec,)) for op in ph.operands]
    return any(isinstance(t := model.term_of(g), Bin) and t.op is Op.DIS for op in ops for g in op.nest)
