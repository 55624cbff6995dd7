"""Shared helpers of the verifier tests: specs through the front end, hand-built models and
LTSs, and trace replay."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from semantics.explore import explore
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
        "main": Instance("main", "main", "main", Kind.GROUP, "local", (), None, tuple(f"main.{c}" for c in children))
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
