"""The Promela text of a model: declarations, the controller events, the main loop.

:func:`export` lays the model out (:mod:`~dcaverify.promela.layout`), declares one 2-bit
status per node and the macros for running instances, active connection sets, fed
inputs and enabled events, and wraps the reaction code
(:mod:`~dcaverify.promela.reaction`) in the run-to-completion loop whose invalid end
states are the §4.6 deadlocks. See :mod:`dcaverify.promela` for the whole translation.
"""

from __future__ import annotations

from dataclasses import dataclass

from dcaverify.promela.layout import KO, OK, STATUS, Layout, PromelaError
from dcaverify.promela.reaction import Gen, branches, comment, fits_one_d_step, wrap
from semantics.model import Kind, Model
from semantics.operators import Op
from semantics.syntax import Termination

__all__ = ["PromelaExport", "export", "to_promela"]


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
    lay = Layout(model, root)
    gen = Gen(lay, model)
    controllers = [
        x
        for x in lay.inst_leaves
        if x in model.instances and x != root and model.instances[x].kind is Kind.CONTROLLER
    ]
    controllers.sort(key=lambda x: min(n.id for n in lay.inst_leaves[x]))

    out: list[str] = [
        f"/* The DCA supervisor tree of `{root}`, exported by dcaverify.promela for SPIN.",
        " * Node status: 0 idle, RUN running, OK ended ok, KO ended with failure.",
        " * Deadlocks (docs/language.md 4.6) are SPIN's invalid end states. */",
        "#define RUN 1",
        "#define OK 2",
        "#define KO 3",
        *[f"/* WARNING: {comment(w)}; SPIN will report an assertion violation. */" for w in lay.divergent],
        f"#define LOOPS {4 * len(lay.nodes) + 8}  /* bound on :; restarts in one reaction */",
        "",
        "/* ---- configuration: one 2-bit status per node */",
    ]
    for n in lay.nodes:
        out.append(f"unsigned {n.s} : 2;  /* {comment(gen.describe(n))} */")
    out.append("/* ---- scratch of one reaction, not part of the state */")
    out.append("hidden byte ev;  /* the event being handled */")
    out.append("hidden byte loops;")
    out += wrap([f"hidden byte {n.d};" for n in lay.nodes], "")
    pars = [f"hidden byte t{n.id};" for n in lay.nodes if n.kind == "bin" and n.op is Op.PAR]
    out += wrap(pars, "")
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
            eff += [f"{ind}if :: {m.s} == RUN -> {m.s} = {STATUS[status]};", *gen.mark(m, ind + "   ")]
            eff.append(f"{ind}:: else fi;")
        effects.append(eff)
    clear = wrap([f"{n.d} = 0;" for n in lay.nodes], "         ")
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
    if fits_one_d_step(branches(whole) + sum(branches(e) for e in effects)):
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
