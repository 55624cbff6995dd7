"""Random specs with a ``;`` or ``:`` inside a nest group, for the compositional engine's
tests of nested sequence expansion (``decompose(..., nested_dis=True)``, docs/compositional.md).

:func:`nested_seq_specs` draws specs whose root ``main`` (or the group ``Team`` it runs
alone) has a term that is a ``,`` of 2–4 operands, a root ``#`` of ``,`` chains of them, or
a root ``;`` of two such chains, where at least one operand is an instance of the group
type ``Seq`` (the brief's ``S``: ``S`` names the sensor controller type of
:data:`tests.compose.compose_support.TYPES`) whose term is a sequence
``(P1) ; (P2) ; (P3)`` or ``(P1) : (P2) : (P3)`` (2–3 *phases*, one operator throughout)
or ``(P1) :; (P2)`` (its rounds: P1's ✓ end goes on into P2, P2's end starts P1 again),
each phase a ``,`` chain of 1–3 *parts*. A part is a controller (a type of ``TYPES``:
terminates, may fail, runs forever, needs an unfed input, uses arm ...), a small controller
term (``(a : b)``, ``(a ; b)``), a fed pair ``(s[l] # n)``, an instance of the ``,`` group
``C`` or of the ``#`` group ``E`` (both of :mod:`tests.compose.nested_dis_support`), or an
instance of a second sequence group type ``Q`` (two levels of nested sequences).

So that the cases that matter come up often, a share of the ``Seq`` types has:

* a phase that cannot end (a part that runs for ever or waits for an unfed input): the
  later phases never start, their controllers are dead code;
* under ``:``, a part of a phase before the last that may fail (✗ ends the group);
* two controllers that use ``arm`` in different phases (they never run together: no
  conflict) or in the same phase (a conflict);
* ``runs forever`` declared on ``Seq`` (intended non-termination).

The root may run several instances of ``Seq`` (one exploration per shape, renamed), an
unfed controller that waits for ever (every flat deadlock then combines the nearest
quiescent states of the other operands), and a user property over two controllers inside
a ``Seq`` (in different phases or in the same one) or one inside and one beside it.

So that the fall-back paths run too, some ``Seq`` types declare a user property of their own,
link two parts of a phase by a connection, or run one instance in two phases (``Seq`` is then
not followed), and some roots share an instance between two operands (not decomposed).

The flat LTSs stay small: at most :data:`BUDGET` controllers in all, so the flat engine
finishes within 50,000 states.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

from hypothesis import strategies as st

from dcaverify.compose.structure import Decomposition, Operand, decompose
from semantics.model import Bin, Kind, Leaf, Model
from semantics.operators import Op
from tests.compose.compose_support import process_body, type_decls
from tests.compose.nested_dis_support import _CTRL, _PART, _draw_c, _draw_e, small_part

__all__ = ["BUDGET", "expands_nested_seq", "has_seq_operand", "nested_seq_specs"]

#: the most controllers a drawn spec has (the flat LTS's size grows with them)
BUDGET = 9

#: parts that never end: a phase holding one never ends, the phases after it never start
_STUCK = ["R", "RF", "N", "NF"]
#: parts that may end ✗ (under `:` the group then ends ✗, its later phases never start)
_FAILING = ["TF", "TF", "AF"]
#: parts that use `arm` (an overlap within one phase is a conflict, across phases none)
_ARM = ["A", "A", "AF"]
_PART_KINDS = ("ctrl", "ctrl", "ctrl", "cond", "seq", "fed", "C", "E", "Q", "Q")
_ROOT_KINDS = ("Seq", "ctrl", "ctrl", "term", "needy", "needy", "needy", "C", "E", "Q")
_SEQ_OPS = (Op.SEQ, Op.COND, Op.REC)


@dataclass
class _Group:
    """A group type being drawn: its instances, connection sets, and what each phase runs."""

    insts: list[str] = field(default_factory=list)
    conns: list[str] = field(default_factory=list)
    count: int = 0  # controllers below it (group instances counted by their controllers)
    #: per phase, its parts' instances (controllers, those of its controller terms, groups)
    members: list[list[str]] = field(default_factory=list)

    def ctrl(self, name: str, t: str) -> str:
        self.insts.append(f"{name} instof {t}();")
        self.count += 1
        self.members[-1].append(name)
        return name


@dataclass(frozen=True)
class _SeqType:
    """A drawn ``Seq``: its declaration, its controllers (counted), and per phase the
    instances its parts name (controllers, those of controller terms, group instances)."""

    text: str
    count: int
    phases: tuple[tuple[str, ...], ...]


def _draw_q(draw: st.DrawFn) -> tuple[str, int]:
    """``Q``: a ``;`` or ``:`` of two phases of controllers; its text and its controllers."""
    term = draw(st.sampled_from(["q1 ; q2", "(q1 , q2) ; q3", "q1 : (q2 , q3)", "q1 : q2", "(q1 : q2) ; q3"]))
    used = [q for q in ("q1", "q2", "q3") if q in term]
    insts = [f"{q} instof {draw(st.sampled_from(_PART))}();" for q in used]
    props = " properties { runs forever; }\n" if draw(st.integers(0, 5)) == 0 else ""
    return "process Q()" + process_body(insts, [], term, props), len(used)


def _draw_part(
    draw: st.DrawFn, g: _Group, name: str, sizes: dict[str, int], room: int, taken: set[str]
) -> str:
    """One part of a phase of ``Seq``, named ``name`` (its instances added to ``g``), of at most
    ``room`` controllers (``room`` >= 1); ``taken``: the group types this phase runs already
    (one instance of each per phase: their controllers make the flat LTS grow fast)."""
    cost = {"ctrl": 1, "cond": 2, "seq": 2, "fed": 2, **sizes}
    kind = draw(st.sampled_from([k for k in _PART_KINDS if cost[k] <= room and k not in taken]))
    if kind in ("ctrl", "cond", "seq", "fed"):
        return small_part(draw, g, name, kind, _PART, "xy")
    taken.add(kind)
    g.members[-1].append(name)  # a group part: `running(...)`, `done(...)` name it too
    g.insts.append(f"{name} instof {kind}();")
    g.count += sizes[kind]
    return name


def _forced(draw: st.DrawFn, m: int, cond: bool) -> list[list[str]]:
    """Per phase of a ``Seq`` of ``m`` phases, the controller types it must run (see the module
    docstring): a phase that cannot end, a part that may fail under ``:``, ``arm`` users."""
    forced: list[list[str]] = [[] for _ in range(m)]
    if draw(st.integers(0, 2)) == 0:
        forced[draw(st.integers(0, m - 2))].append(draw(st.sampled_from(_STUCK)))
    if cond and draw(st.booleans()):
        forced[draw(st.integers(0, m - 2))].append(draw(st.sampled_from(_FAILING)))
    arm = draw(st.sampled_from(["none", "none", "apart", "together"]))
    if arm == "apart":
        i = draw(st.integers(0, m - 2))
        forced[i].append(draw(st.sampled_from(_ARM)))
        forced[draw(st.integers(i + 1, m - 1))].append(draw(st.sampled_from(_ARM)))
    elif arm == "together":
        forced[draw(st.integers(0, m - 1))].extend(draw(st.sampled_from(_ARM)) for _ in range(2))
    return forced


def _draw_s(draw: st.DrawFn, sizes: dict[str, int], room: int) -> _SeqType:
    """``Seq``: a ``;`` or ``:`` of 2–3 phases, each a ``,`` chain of 1–3 parts, at most ``room``
    controllers in all (``room`` >= 2)."""
    joint = draw(st.sampled_from([" ; ", " : ", " ; ", " : ", " :; "]))
    # `P :; Q` has two phases: P's ✓ end goes on into Q, Q's end starts P again
    m = 2 if joint == " :; " else draw(st.integers(2, min(3, room)))
    forced = _forced(draw, m, joint != " ; ")
    g = _Group()
    phases: list[list[str]] = []
    for i in range(m):
        g.members.append([])
        parts: list[str] = []
        taken: set[str] = set()
        want = max(len(forced[i]), draw(st.integers(1, 3)))
        for j in range(want):
            left = room - g.count - (m - 1 - i)  # keep one controller for each later phase
            if left < 1 and parts:
                break
            name = f"{'abc'[i]}{j}"
            if j < len(forced[i]):
                parts.append(g.ctrl(name, forced[i][j]))
            else:
                parts.append(_draw_part(draw, g, name, sizes, max(left, 1), taken))
        phases.append(parts)
    # rarely, what keeps `Seq` from being followed: its own property, a connection between two
    # parts of a phase, an instance in two phases
    fallback = draw(st.integers(0, 11))
    members = [c for ph in g.members for c in ph]
    props = ""
    if fallback == 0 and len(members) >= 2:
        props = f" properties {{ never running({members[0]}) && running({members[-1]}); }}\n"
    elif fallback == 1 and g.count + 2 <= room:
        i = draw(st.integers(0, m - 1))
        g.members[i].extend(["xs", "xn"])
        g.insts.extend(["xs instof SE();", "xn instof N();"])
        g.count += 2
        g.conns.append("internal_connections(xs, l) { xs, Out -> xn, In; }")
        phases[i].extend(["xs[l]", "xn"])
    elif fallback == 2 and g.members[0] and g.count < room:
        # counted twice: it runs beside the last phase's parts too
        g.count += 1
        phases[-1].append(g.members[0][0])
    elif fallback in (3, 4):
        props = " properties { runs forever; }\n"
    term = joint.join(f"({' , '.join(parts)})" for parts in phases)
    text = "process Seq()" + process_body(g.insts, g.conns, term, props)
    return _SeqType(text, g.count, tuple(tuple(ph) for ph in g.members))


def _root_property(draw: st.DrawFn, s: _SeqType, inst: str, names: list[str]) -> str:
    """A user property over two controllers of ``Seq`` instance ``inst`` in different phases, in
    the same phase, or one of them and an instance ``names`` of the root."""
    inside = [p for p in s.phases if p]
    where = draw(st.sampled_from(["apart", "together", "beside"]))
    pairs: list[tuple[str, str]] = []
    if where == "apart" and len(inside) >= 2:
        pairs = [(a, b) for i, p in enumerate(inside) for a in p for q in inside[i + 1 :] for b in q]
    elif where == "together":
        pairs = [(a, b) for p in inside for a in p for b in p if a != b]
    if pairs:
        a, b = draw(st.sampled_from(pairs))
        x, y = f"{inst}.{a}", f"{inst}.{b}"
    else:
        x = f"{inst}.{draw(st.sampled_from([c for p in inside for c in p]))}"
        y = draw(st.sampled_from(names))
    if draw(st.booleans()):
        x, y = y, x
    prop = draw(
        st.sampled_from(
            [
                f"never running({x}) && running({y});",
                f"start({y}) only after done({x});",
                f"after start({x}) eventually done({y});",
            ]
        )
    )
    return f" properties {{ {prop} }}\n"


@st.composite
def nested_seq_specs(draw: st.DrawFn) -> str:
    """A spec text (see the module docstring)."""
    e_text, e_count = _draw_e(draw)
    c_text, c_count = _draw_c(draw, e_count)
    q_text, q_count = _draw_q(draw)
    sizes = {"C": c_count, "E": e_count, "Q": q_count}
    n_s = draw(st.sampled_from([1, 1, 1, 1, 2, 2, 3]))  # the sure `Seq` instances
    s = _draw_s(draw, sizes, (BUDGET - (1 if n_s == 1 else 0)) // n_s)
    n_ops = draw(st.integers(max(2, n_s), 4))
    sure = set(draw(st.permutations(range(n_ops)))[:n_s])
    cost = {"Seq": s.count, "ctrl": 1, "needy": 1, "term": 2, **sizes}
    insts: list[str] = []
    operands: list[str] = []
    used = 0
    for k in range(n_ops):
        kind = "Seq" if k in sure else draw(st.sampled_from(_ROOT_KINDS))
        room = BUDGET - used - s.count * len([i for i in sure if i > k])
        if k not in sure:
            if cost[kind] > room:
                kind = "ctrl"
            if cost[kind] > room:
                continue
        used += cost[kind]
        if kind in ("ctrl", "needy"):
            insts.append(f"c{k} instof {draw(st.sampled_from(_CTRL)) if kind == 'ctrl' else 'N'}();")
            operands.append(f"c{k}")
        elif kind == "term":
            insts.append(f"c{k} instof {draw(st.sampled_from(_CTRL))}();")
            insts.append(f"c{k}b instof {draw(st.sampled_from(_CTRL))}();")
            operands.append(f"(c{k} {draw(st.sampled_from([';', ':', '#']))} c{k}b)")
        else:
            name = f"{kind[0].lower()}{k}"  # `s3` for a `Seq`
            insts.append(f"{name} instof {kind}();")
            operands.append(name)
    names = [i.split()[0] for i in insts]
    if draw(st.integers(0, 11)) == 0:
        # an instance in two operands: the root is not decomposed
        operands[-1] = f"({operands[-1]} ; {names[0]})"
    props = ""
    if draw(st.integers(0, 3)) == 0:
        props = _root_property(draw, s, next(n for n in names if n.startswith("s")), names)
    shape = draw(st.sampled_from(["par", "par", "par", "dis", "seq"]))
    root_term = " , ".join(operands)
    if shape != "par":
        cut = draw(st.integers(1, len(operands) - 1))
        left, right = " , ".join(operands[:cut]), " , ".join(operands[cut:])
        root_term = f"({left}) {'#' if shape == 'dis' else ';'} ({right})"
    body = process_body(insts, [], root_term, props)
    # only the group types instantiated (an unused process is an error): `Seq` may run
    # `C`, `E`, `Q`, and `C` may run `E`
    groups = {"E": e_text, "C": c_text, "Q": q_text, "Seq": s.text}
    users = body
    for name in ("Seq", "Q", "C", "E"):
        if f"instof {name}()" not in users:
            del groups[name]
        else:
            users += groups[name]
    decls = type_decls() + "".join(groups.values())
    if draw(st.integers(0, 3)) == 0:
        # the operands one group below the root (`main` runs `t` alone)
        main = (
            "process main() {\n instantiated_processes { t instof Team(); }\n"
            " internal_event_actions { t }\n}\n"
        )
        return decls + "process Team()" + body + main
    return decls + "process main()" + body


def _operands(dec: Decomposition) -> Iterator[Operand]:
    """Every operand of ``dec``, those of its phases (and theirs) too."""
    for ph in dec.phases:
        yield from _operands(ph)
    yield from dec.operands


def _is_seq_group(model: Model, path: str) -> bool:
    """Whether ``path`` is a group instance whose term is a ``;`` or ``:`` (a sequence group)."""
    if model.instances[path].kind is not Kind.GROUP:
        return False
    term = model.term_of(path)
    return isinstance(term, Bin) and term.op in _SEQ_OPS


def expands_nested_seq(model: Model, root: str) -> bool:
    """Whether ``decompose(model, root, nested_dis=True)`` follows a group whose term is a
    ``;`` or ``:`` down to its leaves (an operand, of the root's term or of one of its
    phases, lies inside it: some nest group runs a sequence)."""
    dec = decompose(model, root, nested_dis=True)
    if not isinstance(dec, Decomposition):
        return False
    return any(_is_seq_group(model, g) for op in _operands(dec) for g in op.nest)


def has_seq_operand(model: Model, root: str) -> bool:
    """Whether ``decompose(model, root, nested_dis=True)`` has an operand that is a sequence
    group instance or lies inside one: the structure :func:`expands_nested_seq` asks the
    engine to follow (true whether or not the engine follows it)."""
    dec = decompose(model, root, nested_dis=True)
    if not isinstance(dec, Decomposition):
        return False
    for op in _operands(dec):
        if any(_is_seq_group(model, g) for g in op.nest):
            return True
        if isinstance(op.term, Leaf) and _is_seq_group(model, f"{op.parent(dec.group)}.{op.term.child}"):
            return True
    return False
