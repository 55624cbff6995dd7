"""Random specs whose root is a ``,`` of operands, a ``#`` whose sides are ``,`` chains
of them, or a ``;`` of such chains, for the compositional engine's tests.

:func:`specs` draws specs with independent operands (controller terms, instances of group
types with connections inside) and interacting ones (an instance shared by two operands,
a connection across operands), so both the composed path and the fall-back are
exercised; the operands may sit one or two groups below the root, and an operand may be
a group P whose own term is a ``,`` of parts, one of them a group Q (nested teams). The
root (or the group it runs alone) may declare a user property over its instances, and its
term may be a ``;`` or a ``:`` of ``,`` chains, or a ``:;`` (and, where asked, a ``;`` or ``:``
with a ``#`` of ``,`` chains as a part: :data:`WATCHDOG_SHAPES`; a ``:;`` with one:
:data:`LOOP_SHAPES`). Groups G and H may declare ``runs forever`` (intended
non-termination). Controllers draw their termination clause, ``may fail``, ``needs In``
(fed, when a connection set feeds them, or not) and ``uses arm`` / ``uses hand`` (types
alike but for their resources share an exploration).
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import pairwise

from hypothesis import strategies as st

from dcaverify.verdict import CheckResult
from dcaverify.verify import Engine, VerifyReport, run_checks
from semantics.lts import Lts
from semantics.model import Model
from tests.verifier.verifier_support import replay

__all__ = [
    "LOOP_SHAPES",
    "SHAPES",
    "TYPES",
    "WATCHDOG_SHAPES",
    "preemption_as_near",
    "process_body",
    "same_as_flat",
    "specs",
    "type_decls",
    "verdict_keys",
]


def preemption_as_near(lts: Lts, mine: tuple[str, ...], flat: tuple[str, ...]) -> bool:
    """Whether a compositional preemption witness is as near as the flat engine's: no longer,
    or its last chain (a decision's, or the reaction a composite starts in) begins as far
    in. The flat check takes the decision nearest at the stable state before its chain
    (ties: the first transition explored); the compositional engine the shortest whole
    run. The two differ only where equally near decisions have chains of different
    lengths (two winners' ends from one state, a `:` part's ✓ or ✗ going on differently)."""
    if len(mine) <= len(flat):
        return True

    def chain_at(trace: tuple[str, ...]) -> int:
        states = replay(lts, trace)
        return max((i for i in range(len(states) - 1) if lts.states[states[i]].stable), default=0)

    return chain_at(mine) == chain_at(flat)


def verdict_keys(rep: VerifyReport) -> list[tuple[str, str, str, bool]]:
    """Every verdict of ``rep`` as (check, status, subject, intended), sorted."""
    return sorted((r.check.value, r.status.value, r.subject, r.intended) for r in rep.all_results)


def same_as_flat(model: Model, shortest: Callable[[CheckResult], bool]) -> VerifyReport:
    """The compositional report of ``model``'s root ``main``, after asserting that the
    compositional engine decided every check, that its verdicts are the flat engine's, that
    every witness replays on the flat LTS (a lasso closes), and that the witnesses of the
    results ``shortest`` selects are as short as the flat engine's."""
    flat = run_checks(model, engine=Engine.FLAT)
    comp = run_checks(model, engine=Engine.COMPOSITIONAL)
    assert set(comp.engines["main"].decided_by.values()) == {"compositional"}, comp.engines
    assert verdict_keys(comp) == verdict_keys(flat)
    lts = flat.ltss["main"]
    by = {(r.check, r.subject): r for r in flat.all_results}
    for r in comp.all_results:
        if r.trace:
            states = replay(lts, r.trace)
            if r.cycle_start is not None:
                assert states[r.cycle_start] == states[-1]
            if shortest(r):
                assert len(r.trace) == len(by[(r.check, r.subject)].trace)
    return comp


# name -> declaration body
TYPES = {
    "T": "terminates;",
    "TF": "terminates; may fail;",
    "M": "may terminate;",
    "R": "runs forever;",
    "RF": "runs forever; may fail;",
    "A": "terminates; uses arm;",
    "AF": "may terminate; may fail; uses arm;",
    # A's behaviour on another resource, and two resources: one shape with A (renamed)
    "B": "terminates; uses hand;",
    "AH": "may terminate; uses hand, arm;",
    "N": "inputs In; terminates; needs In;",
    "NF": "inputs In; terminates; needs In; may fail;",
    "S": "outputs Out; runs forever;",
    "SE": "outputs Out; terminates;",
}
_OPS = [",", ";", "#", ":", ":;"]


def type_decls() -> str:
    """The declarations of :data:`TYPES`."""
    return "".join(f"controller {n}() {{ {body} }}\n" for n, body in TYPES.items())


def process_body(insts: list[str], conns: list[str], term: str, props: str) -> str:
    """A process's body (after its name): its instances, connection sets, term and properties."""
    return (
        " {\n instantiated_processes { "
        + " ".join(insts)
        + " }\n "
        + " ".join(conns)
        + f"\n internal_event_actions {{ {term} }}\n"
        + props
        + "}\n"
    )


@st.composite
def _term(draw: st.DrawFn, names: list[str], depth: int = 0) -> str:
    if depth >= 2 or draw(st.booleans()):
        return draw(st.sampled_from(names))
    op = draw(st.sampled_from(_OPS))
    return f"({draw(_term(names, depth + 1))} {op} {draw(_term(names, depth + 1))})"


#: the root's term: a `,`, a `#` of `,` chains, a `;` / `:` of `,` chains, a `:;`
SHAPES = ("par", "par", "dis-left", "dis-right", "seq", "seq", "cond", "rec")
#: a `;` / `:` with a `#` of `,` chains as one part or more (a watchdog around a phase)
WATCHDOG_SHAPES = ("seq-dis", "cond-dis")
#: a `:;` of `,` chains, one side possibly a `#` of them
LOOP_SHAPES = ("rec", "rec-dis")


def _watchdog_term(draw: st.DrawFn, operands: list[str], joint: str, extra: list[str]) -> str:
    """``(pre) ; ((L) # (R)) ; (post)`` over ``operands`` (``joint``: `` ; `` or `` : ``),
    the ``#`` over at least two of them; ``extra`` (fresh controllers) make up the parts
    before or after when the operands leave none; a part of two or more may be a ``#`` too."""
    n = len(operands)
    a = draw(st.integers(0, n - 2))
    b = draw(st.integers(a + 2, n))
    pre, post = list(operands[:a]), list(operands[b:])
    if not pre and not post:
        if draw(st.booleans()):
            pre = [extra[0]]
        else:
            post = [extra[0]]
        if draw(st.booleans()):
            (post if pre else pre).append(extra[1])

    def part(ops: list[str], dis: bool) -> str:
        if len(ops) >= 2 and dis:
            cut = draw(st.integers(1, len(ops) - 1))
            return f"(({' , '.join(ops[:cut])}) # ({' , '.join(ops[cut:])}))"
        return f"({' , '.join(ops)})"

    parts = [part(pre, draw(st.booleans())) if pre else "", part(operands[a:b], True)]
    parts.append(part(post, draw(st.booleans())) if post else "")
    return joint.join(p for p in parts if p)


def _loop_term(draw: st.DrawFn, operands: list[str], extra: list[str]) -> str:
    """``(P) :; (Q)`` over ``operands``, one of P and Q a ``#`` of two ``,`` chains (``extra``
    joins P when the operands leave both single)."""
    a = draw(st.integers(1, len(operands) - 1))
    sides = [list(operands[:a]), list(operands[a:])]
    if all(len(x) < 2 for x in sides):
        sides[0].append(extra[0])
    which = draw(st.sampled_from([i for i, x in enumerate(sides) if len(x) >= 2]))
    out = []
    for i, ops in enumerate(sides):
        if i == which:
            cut = draw(st.integers(1, len(ops) - 1))
            out.append(f"(({' , '.join(ops[:cut])}) # ({' , '.join(ops[cut:])}))")
        else:
            out.append(f"({' , '.join(ops)})")
    return " :; ".join(out)


@st.composite
def specs(draw: st.DrawFn, shapes: tuple[str, ...] = SHAPES) -> str:
    """A spec text (see the module docstring); ``shapes``: the root terms to draw from
    (:data:`SHAPES`, :data:`WATCHDOG_SHAPES`)."""
    insts: list[str] = []
    operands: list[str] = []
    conns: list[str] = []
    # a group type used by several operands: a sensor feeding a needy controller
    gtype = draw(st.sampled_from(["S", "SE"]))
    ntype = draw(st.sampled_from(["N", "NF"]))
    gterm = draw(st.sampled_from(["s[l], n", "s[l] # n", "n # s[l]", "(s[l], n) # w", "s, n"]))
    # `runs forever` declared on G, and on H (a forever-running controller beside another)
    gprops = " properties { runs forever; }\n" if draw(st.booleans()) else ""
    hterm = draw(st.sampled_from(["r # t", "r, t", "t ; r", "(r, t) # v"]))
    hprops = " properties { runs forever; }\n" if draw(st.booleans()) else ""
    htypes = draw(st.sampled_from([("R", "T"), ("RF", "M"), ("R", "N"), ("M", "T")]))
    group = (
        "process G() {\n instantiated_processes { s instof "
        + gtype
        + "(); n instof "
        + ntype
        + "(); w instof A(); }\n"
        " internal_connections(s, l) { s, Out -> n, In; }\n internal_event_actions { "
        + gterm
        + " }\n"
        + gprops
        + "}\nprocess H() {\n instantiated_processes { r instof "
        + htypes[0]
        + "(); t instof "
        + htypes[1]
        + "(); v instof T(); }\n internal_event_actions { "
        + hterm
        + " }\n"
        + hprops
        + "}\n"
    )
    # nested teams: P runs a `,` of parts (one of them a group Q running its own term), so
    # the engine follows the operands down (docs/compositional.md, "Nesting")
    qt = [draw(st.sampled_from(sorted(TYPES))) for _ in range(2)]
    pt = [draw(st.sampled_from(["T", "TF", "A", "M", "R", "N"])) for _ in range(2)]
    qterm = draw(st.sampled_from(["u , v", "u ; v", "u # v", "(u , v) ; u2"]))
    pterm = draw(st.sampled_from(["x , q", "q , (x ; y)", "x , y , q", "g , x", "(x # y) , q", "q , q2"]))
    pprops = " properties { runs forever; }\n" if draw(st.booleans()) else ""
    group += (
        f"process Q() {{\n instantiated_processes {{ u instof {qt[0]}(); v instof {qt[1]}();"
        " u2 instof T(); }\n"
        f" internal_event_actions {{ {qterm} }}\n}}\n"
        f"process P() {{\n instantiated_processes {{ x instof {pt[0]}(); y instof {pt[1]}(); q instof Q();"
        f" q2 instof Q(); g instof G(); }}\n internal_event_actions {{ {pterm} }}\n{pprops}}}\n"
    )
    k = 0
    # "declared": every operand that may run for ever is a group that may declare it, so
    # intended non-termination (and its mixes with defects) shows up often
    declared = draw(st.sampled_from([False, False, True]))
    kinds = (
        ["ctrl", "group", "forever", "forever", "nested"]
        if declared
        else ["ctrl", "ctrl", "group", "forever", "nested", "nested"]
    )
    ctypes = ["A", "T", "TF"] if declared else sorted(TYPES)
    for _ in range(draw(st.integers(2, 4))):
        kind = draw(st.sampled_from(kinds))
        if kind == "forever":
            insts.append(f"h{k} instof H();")
            operands.append(f"h{k}")
            k += 1
            continue
        if kind == "nested":
            insts.append(f"p{k} instof P();")
            operands.append(f"p{k}")
            k += 1
            continue
        if kind == "group":
            insts.append(f"g{k} instof G();")
            operands.append(f"g{k}")
            k += 1
            continue
        names = []
        for _j in range(draw(st.integers(1, 2))):
            t = draw(st.sampled_from(ctypes))
            insts.append(f"c{k} instof {t}();")
            names.append(f"c{k}")
            k += 1
        operands.append(draw(_term(names)))
    interact = draw(st.sampled_from(["none", "none", "shared", "connection"]))
    if interact == "shared" and len(operands) >= 2:
        operands[-1] = f"({operands[-1]} ; {operands[0].split()[0].strip('()')})"
    if interact == "connection":
        insts.append(f"src{k} instof S();")
        insts.append(f"dst{k} instof N();")
        conns.append(f"internal_connections(src{k}, l) {{ src{k}, Out -> dst{k}, In; }}")
        operands.append(f"src{k}[l]")
        operands.append(f"dst{k}")
    # a user property of the root over one or two of its instances (one operand's: decided
    # compositionally; two operands' or a response: left to the flat engine)
    props = ""
    names = [i.split()[0] for i in insts]
    if draw(st.booleans()):
        x, y = draw(st.sampled_from(names)), draw(st.sampled_from(names))
        if x.startswith("p") and draw(st.booleans()):
            x, y = f"{x}.x", f"{x}.q"
        props = draw(
            st.sampled_from(
                [
                    f"never running({x}) && running({y});",
                    f"always running({x}) || !running({y});",
                    f"start({y}) only after done({x});",
                    f"after start({x}) eventually done({y});",
                ]
            )
        )
        props = f" properties {{ {props} }}\n"
    # the root's term: a `,` of the operands, or a `#` with a `,` chain on one side
    root_term = " , ".join(operands)
    shape = draw(st.sampled_from(shapes))
    if shape in (*WATCHDOG_SHAPES, "rec-dis"):
        # fresh controllers for the parts around the `#` where the operands leave none
        extra = []
        for _ in range(2):
            insts.append(f"c{k} instof {draw(st.sampled_from(ctypes))}();")
            extra.append(f"c{k}")
            k += 1
        if shape == "rec-dis":
            root_term = _loop_term(draw, operands, extra)
        else:
            root_term = _watchdog_term(draw, operands, " ; " if shape == "seq-dis" else " : ", extra)
    elif shape in ("seq", "cond") and len(operands) >= 2:
        # `P1 ; P2 (; P3)` or `P1 : P2 (: P3)`: each part a `,` chain of the operands (or one)
        cuts = sorted(set(draw(st.lists(st.integers(1, len(operands) - 1), min_size=1, max_size=2))))
        bounds = [0, *cuts, len(operands)]
        joint = " ; " if shape == "seq" else " : "
        root_term = joint.join(f"({' , '.join(operands[a:b])})" for a, b in pairwise(bounds))
    elif shape == "rec" and len(operands) >= 2:
        root_term = f"({operands[0]}) :; ({' , '.join(operands[1:])})"
    elif shape != "par" and len(operands) >= 2:
        cut = draw(st.integers(1, len(operands) - 1))
        left, right = " , ".join(operands[:cut]), " , ".join(operands[cut:])
        root_term = f"({left}) # ({right})"
        if shape == "dis-right" and cut == 1:
            root_term = f"{operands[0]} # ({right})"
    decls = type_decls()
    body = process_body(insts, conns, root_term, props)
    # the operands may sit one or two groups below the root (`main` runs `team` alone)
    wrap = draw(st.sampled_from([0, 0, 1, 2]))
    if wrap == 0:
        return decls + group + "process main()" + body
    outer = (
        "process Outer() {\n instantiated_processes { t instof Team(); x instof T(); }\n"
        " internal_event_actions { t }\n}\n"
    )
    top = "o instof Outer();" if wrap == 2 else "t instof Team();"
    main = (
        f"process main() {{\n instantiated_processes {{ {top} }}\n"
        f" internal_event_actions {{ {top[0]} }}\n}}\n"
    )
    return decls + group + "process Team()" + body + (outer if wrap == 2 else "") + main
