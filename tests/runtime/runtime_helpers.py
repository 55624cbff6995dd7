"""Helpers for the runtime tests: specs to deployments, puppet controllers, and an LTS follower.

``Puppet`` controllers do nothing by themselves: the test ends them (``done``/``fail``)
through the framework, one world event at a time, the way §4.3 lets the world act.
``LtsFollower`` walks the verified LTS alongside a run: each world event must be a
``world`` transition of the current stable state, and the labels the runtime emits
for it must be exactly the chain that follows it in the LTS.
"""

from __future__ import annotations

from dataclasses import dataclass

from dcagen.build import deployment_of
from dcagen.runtime import Controller, Deployment, InstanceDecl, Runtime, SimClock
from semantics.diagnostics import render
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.lts import Lts
from semantics.model import Model


def model_of(text: str) -> Model:
    res = load_text(text)
    if not res.ok or res.model is None:
        msgs = "\n".join(render(d, res.source(d.span.file)) for d in res.diagnostics)
        raise AssertionError(f"spec does not elaborate:\n{msgs}\n---\n{text}")
    return res.model


def deployment_of_text(text: str) -> tuple[Model, Deployment]:
    m = model_of(text)
    return m, deployment_of(m)


def puppet_class(dep: Deployment) -> dict[str, type[Controller]]:
    """One Controller subclass per controller type of ``dep``, declaring its ports, doing nothing."""
    out: dict[str, type[Controller]] = {}
    for ct in dep.controller_types:
        ns: dict[str, object] = {
            "EXTRA_INPUTS": tuple(ct.inputs),
            "EXTRA_OUTPUTS": tuple(ct.outputs),
        }
        out[ct.name] = type(ct.name, (Controller,), ns)
    return out


def puppet_runtime(dep: Deployment, **kw: object) -> Runtime:
    return Runtime(dep, puppet_class(dep), clock=SimClock(), **kw)  # type: ignore[arg-type]


class Divergent(Exception):
    """The LTS chain is a cycle of non-stable states: a reaction that never ends."""


@dataclass
class Step:
    event: str
    expected: list[str]
    got: list[str]


class LtsFollower:
    """Follows ``lts`` from its initial state through chains of labels."""

    def __init__(self, lts: Lts) -> None:
        self.lts = lts
        self.state = lts.initial

    def chain_from(self, state: int, first_label: str | None) -> tuple[list[str], int]:
        """Labels from ``state`` (after ``first_label`` if given) to the next stable or final state."""
        lts = self.lts
        labels: list[str] = []
        s = state
        if first_label is not None:
            t = next(
                (lts.transitions[i] for i in lts.out[s] if str(lts.transitions[i].label) == first_label), None
            )
            if t is None:
                raise AssertionError(f"the LTS does not allow {first_label} in state {s}")
            labels.append(first_label)
            s = t.dst
        seen = {s}
        while not lts.states[s].stable and lts.out[s]:
            (ti,) = lts.out[s]
            t = lts.transitions[ti]
            labels.append(str(t.label))
            s = t.dst
            if s in seen:
                raise Divergent(labels)
            seen.add(s)
        return labels, s

    def world_events(self) -> list[str]:
        return sorted(
            str(self.lts.transitions[i].label)
            for i in self.lts.out[self.state]
            if self.lts.transitions[i].world
        )

    def running(self) -> frozenset[str]:
        return self.lts.states[self.state].running

    @property
    def final(self) -> bool:
        """The root has ended (a deadlocked state has no successors either, but is not final)."""
        return self.lts.states[self.state].root.ended


def lts_of_model(m: Model) -> Lts:
    return explore(m, max_states=20_000)


def controller_path(label: str) -> tuple[str, bool]:
    """``done(main.a)`` -> (``main.a``, True)."""
    kind, rest = label.split("(", 1)
    return rest[:-1], kind == "done"


def instance(dep: Deployment, path: str) -> InstanceDecl:
    return dep.by_path[path]
