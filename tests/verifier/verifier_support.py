"""Shared helpers of the verifier tests: specs through the front end, hand-built models and
LTSs, and trace replay."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from hypothesis import strategies as st

from semantics.explore import explore
from semantics.formula import syntax as s
from semantics.frontend import load_text
from semantics.lts import Label, Lts, RootStatus, StateInfo, Transition
from semantics.model import ControllerType, GroupType, Instance, Kind, Model
from semantics.syntax import Termination


def load(text: str, file: str = "spec.dca") -> Model:
    """The model of ``text``; fails the test with the diagnostics if the spec has errors."""
    res = load_text(text, file)
    assert res.ok and res.model is not None, [d.message for d in res.diagnostics]
    return res.model


def load_lts(text: str, max_states: int = 100_000) -> tuple[Model, Lts]:
    model = load(text)
    return model, explore(model, max_states=max_states)


def replay(lts: Lts, trace: Sequence[str], start: int | None = None) -> list[int]:
    """The states visited by following ``trace`` from ``start`` (default: initial); the LTS is
    deterministic on labels along every trace the checks produce, so the first match is taken
    when the label is unique, and every match is tried otherwise (depth first)."""
    begin = lts.initial if start is None else start

    def go(state: int, k: int) -> list[int] | None:
        if k == len(trace):
            return [state]
        for ti in lts.out[state]:
            t = lts.transitions[ti]
            if str(t.label) == trace[k]:
                rest = go(t.dst, k + 1)
                if rest is not None:
                    return [state, *rest]
        return None

    found = go(begin, 0)
    assert found is not None, f"trace {list(trace)} cannot be replayed on the LTS"
    return found


def controller(
    name: str,
    termination: Termination = Termination.TERMINATES,
    may_fail: bool = False,
    needs: tuple[str, ...] = (),
    uses: tuple[str, ...] = (),
) -> ControllerType:
    return ControllerType(
        name=name,
        params=(),
        inputs=needs,
        outputs=(),
        termination=termination,
        needs=needs,
        may_fail=may_fail,
        uses=uses,
    )


def flat_model(children: dict[str, ControllerType], runs_forever: Iterable[str] = ()) -> Model:
    """A root group ``main`` whose children are controllers (``name -> type``), with no term:
    enough for checks that read only the instance tree and the types."""
    types = {ct.name: ct for ct in children.values()}
    instances = {
        "main": Instance(
            "main", "main", "main", Kind.GROUP, "local", (), None, tuple(f"main.{c}" for c in children)
        )
    }
    for c, ct in children.items():
        instances[f"main.{c}"] = Instance(f"main.{c}", c, ct.name, Kind.CONTROLLER, "local", (), "main")
    group = GroupType("main", (), tuple((c, ct.name) for c, ct in children.items()), (), None, None)
    return Model(
        roots=("main",),
        instances=instances,
        controller_types=types,
        group_types={"main": group},
        connection_sets=(),
        positions=(),
        runs_forever=frozenset(runs_forever),
    )


def state(
    stable: bool = True,
    root: RootStatus = RootStatus.RUNNING,
    running: Iterable[str] = ("main",),
    enabled: Iterable[str] = (),
    blocked: Iterable[str] = (),
) -> StateInfo:
    return StateInfo(stable, root, frozenset(running), frozenset(enabled), frozenset(blocked))


def make_lts(
    states: Sequence[StateInfo], edges: Sequence[tuple[int, str, int]], complete: bool = True, **extra: object
) -> Lts:
    """An LTS from ``(src, label, dst)``; ``done``/``fail`` of a non-root instance out of a stable
    state is a controller event (``world=True``)."""
    trans = []
    for src, lab, dst in edges:
        label = Label.parse(lab)
        world = states[src].stable and label.kind.value in ("done", "fail") and "." in label.instance
        trans.append(Transition(src, label, dst, None, world))
    return Lts("main", 0, tuple(states), tuple(trans), complete=complete, **extra)  # type: ignore[arg-type]


# ------------------------------------------------------------------ random formulas
_patterns = st.sampled_from(["a", "main.b", "*", "main.*.x", "c_1"])
_actions: st.SearchStrategy[s.Action] = st.recursive(
    st.one_of(
        st.just(s.ATrue()),
        st.just(s.AFalse()),
        st.just(s.ATau()),
        st.builds(s.ALabel, st.sampled_from(["start", "stop", "done", "fail"]), _patterns),
    ),
    lambda inner: st.one_of(
        st.builds(s.ANot, inner), st.builds(s.AAnd, inner, inner), st.builds(s.AOr, inner, inner)
    ),
    max_leaves=4,
)
_regexes: st.SearchStrategy[s.Regex] = st.recursive(
    st.builds(s.RAct, _actions),
    lambda inner: st.one_of(
        st.builds(s.RSeq, inner, inner),
        st.builds(s.RAlt, inner, inner),
        st.builds(s.RStar, inner),
        st.builds(s.RPlus, inner),
    ),
    max_leaves=4,
)


@st.composite
def formulas(
    draw: st.DrawFn, depth: int = 3, bound: tuple[str, ...] = (), patterns: tuple[str, ...] = ()
) -> s.Formula:
    """Random closed, positive formulas (variables never under a negation)."""
    atoms: list[s.Formula] = [
        s.FTrue(),
        s.FFalse(),
        s.FStable(),
        s.FFinal(),
        s.FRunning(draw(st.sampled_from(patterns) if patterns else _patterns)),
    ]
    atoms.extend(s.FVar(v) for v in bound)
    if depth == 0:
        return draw(st.sampled_from(atoms))
    kind = draw(st.integers(0, 8))
    sub = lambda: draw(formulas(depth - 1, bound, patterns))  # noqa: E731
    if kind == 0:
        return draw(st.sampled_from(atoms))
    if kind == 1:
        # negation only of closed formulas, so that variables stay positive
        return s.FNot(draw(formulas(depth - 1, (), patterns)))
    if kind == 2:
        return s.FAnd(sub(), sub())
    if kind == 3:
        return s.FOr(sub(), sub())
    if kind == 4:
        return s.FImplies(draw(formulas(depth - 1, (), patterns)), sub())
    if kind == 5:
        return s.FBox(draw(_regexes), sub())
    if kind == 6:
        return s.FDiamond(draw(_regexes), sub())
    var = f"X{len(bound)}"
    body = draw(formulas(depth - 1, (*bound, var), patterns))
    return s.FMu(var, body) if kind == 7 else s.FNu(var, body)


def distances(lts: Lts) -> dict[int, int]:
    """Breadth-first distance of every reachable state from the initial state."""
    dist = {lts.initial: 0}
    frontier = [lts.initial]
    while frontier:
        nxt = []
        for st_ in frontier:
            for ti in lts.out[st_]:
                d = lts.transitions[ti].dst
                if d not in dist:
                    dist[d] = dist[st_] + 1
                    nxt.append(d)
        frontier = nxt
    return dist
