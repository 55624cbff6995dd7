"""Helpers for the semantics tests: specs from compact text, LTSs, and traces.

``spec_text(term, **controllers)`` writes a whole spec around a term of ``main``: each
keyword is an instance name whose value is its controller's clauses (``"may fail;"``),
so ``spec_text("a # b", a="", b="runs forever;")`` is a complete spec. ``lts_of`` runs
the front end and the explorer and fails the test with the diagnostics if the spec has
errors.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from semantics.diagnostics import render
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.lts import Lts
from semantics.model import Model


def spec_text(term: str, groups: str = "", connections: str = "", **controllers: str) -> str:
    """A spec whose `main` has one instance per keyword (controller type = name capitalised)."""
    decls = "\n".join(f"controller {n.capitalize()}(h) {{ {c} }}" for n, c in controllers.items())
    insts = " ".join(f'{n} instof {n.capitalize()}("h");' for n in controllers)
    return (
        f"{decls}\n{groups}\n"
        f"process main() {{\n  instantiated_processes {{ {insts} }}\n{connections}\n"
        f"  internal_event_actions {{ {term} }}\n}}\n"
    )


def model_of(text: str) -> Model:
    res = load_text(text)
    if not res.ok or res.model is None:
        msgs = "\n".join(render(d, res.source(d.span.file)) for d in res.diagnostics)
        raise AssertionError(f"spec does not elaborate:\n{msgs}\n---\n{text}")
    return res.model


def lts_of(text: str, **kw: object) -> Lts:
    return explore(model_of(text), **kw)  # type: ignore[arg-type]


def short(label: str) -> str:
    """``start(main.a)`` -> ``start(a)``: drop the root prefix for readable expectations."""
    return label.replace("(main.", "(")


def chains(lts: Lts) -> dict[int, list[list[str]]]:
    """Per stable state: each outgoing chain as its list of (short) labels."""
    out: dict[int, list[list[str]]] = {}
    for s, info in enumerate(lts.states):
        if not info.stable and s != lts.initial:
            continue
        rows: list[list[str]] = []
        for ti in lts.out[s]:
            labels: list[str] = []
            t = lts.transitions[ti]
            labels.append(short(str(t.label)))
            seen = {s}
            while not lts.states[t.dst].stable and t.dst not in seen:
                seen.add(t.dst)
                (nx,) = lts.out[t.dst]
                t = lts.transitions[nx]
                labels.append(short(str(t.label)))
            rows.append(labels)
        out[s] = rows
    return out


def complete_traces(lts: Lts, limit: int = 10_000) -> set[tuple[str, ...]]:
    """Every label sequence from the initial state to a final state (acyclic LTSs only)."""
    out: set[tuple[str, ...]] = set()
    todo: deque[tuple[int, tuple[str, ...]]] = deque([(lts.initial, ())])
    while todo:
        s, tr = todo.popleft()
        if not lts.out[s]:
            if lts.states[s].root.ended:
                out.add(tr)
            continue
        for ti in lts.out[s]:
            t = lts.transitions[ti]
            todo.append((t.dst, (*tr, short(str(t.label)))))
        if len(todo) > limit:
            raise AssertionError("too many traces (cyclic LTS?)")
    return out


def first_stable(lts: Lts) -> int:
    s = lts.initial
    while not lts.states[s].stable:
        (t,) = lts.out[s]
        s = lts.transitions[t].dst
    return s


def labels(lts: Lts, path: Iterable[int]) -> list[str]:
    return [short(str(lts.transitions[t].label)) for t in path]


def chain_end(lts: Lts, t: int) -> int:
    """The stable state a chain reaches, given its first transition."""
    s = lts.transitions[t].dst
    seen = set()
    while not lts.states[s].stable:
        if s in seen:
            raise AssertionError("divergent chain")
        seen.add(s)
        (nx,) = lts.out[s]
        s = lts.transitions[nx].dst
    return s


def event(lts: Lts, s: int, label: str) -> int:
    """The transition out of ``s`` labelled ``label`` (short form accepted)."""
    found = [t for t in lts.out[s] if short(str(lts.transitions[t].label)) == short(label)]
    if len(found) != 1:
        raise AssertionError(f"{label} from state {s}: {len(found)} transitions")
    return found[0]
