"""The monitor that steps the semantics (:class:`dcagen.monitor_step.StepMonitor`) against
the one that follows the stored LTS (:class:`dcagen.monitor.LtsMonitor`): on random specs
and random runs of their LTS, with violations injected (a label replaced, dropped or
added), both accept the same labels, stop at the same one and allow the same moves there."""

from __future__ import annotations

import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcagen.monitor import LtsMonitor
from dcagen.monitor_step import StepMonitor
from dcagen.runtime import EventKind, TraceEvent
from semantics.explore import explore
from semantics.lts import Lts
from semantics.model import Model
from tests.compose.compose_support import specs
from tests.runtime.runtime_helpers import model_of


def _event(seq: int, label: str) -> TraceEvent:
    kind, _, rest = label.partition("(")
    return TraceEvent(seq, float(seq), EventKind(kind), rest[:-1])


def _walk(lts: Lts, rng: random.Random, steps: int) -> list[str]:
    """The labels of a random run of ``lts`` (at most ``steps`` of them)."""
    out: list[str] = []
    s = lts.initial
    while len(out) < steps and lts.out[s]:
        t = lts.transitions[rng.choice(lts.out[s])]
        out.append(str(t.label))
        s = t.dst
    return out


def _inject(labels: list[str], pool: list[str], rng: random.Random) -> list[str]:
    if not labels:
        return [rng.choice(pool)]
    i = rng.randrange(len(labels))
    how = rng.randrange(3)
    if how == 0:
        return [*labels[:i], rng.choice(pool), *labels[i + 1 :]]
    if how == 1:
        return [*labels[:i], *labels[i + 1 :]]
    return [*labels[:i], rng.choice(pool), *labels[i:]]


def _agree(model: Model, lts: Lts, labels: list[str]) -> bool:
    """Feed ``labels`` to both monitors; they must agree at every label. Whether they stopped."""
    ref, new = LtsMonitor(lts), StepMonitor(model)
    for seq, label in enumerate(labels):
        ev = _event(seq, label)
        ref(ev)
        new(ev)
        assert (ref.violation is None) == (new.violation is None), (labels, seq, ref.violation, new.violation)
        assert ref.checked == new.checked
        if ref.violation is not None and new.violation is not None:
            assert ref.violation.event == new.violation.event
            assert new.violation.allowed_total == len(ref.violation.allowed)
            listed = set(new.violation.allowed)
            assert listed <= set(ref.violation.allowed) and len(listed) == min(len(ref.violation.allowed), 12)
            return True
    return False


def _pool(model: Model, lts: Lts) -> list[str]:
    labels = {str(t.label) for t in lts.transitions}
    for path in model.descendants(lts.root):
        labels.update(f"{k}({path})" for k in ("start", "stop", "done", "fail"))
    return sorted(labels)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs(), st.integers(0, 2**32 - 1))
def test_both_monitors_agree_on_random_runs_with_injected_violations(text: str, seed: int) -> None:
    model = model_of(text)
    lts = explore(model, max_states=20_000)
    if not lts.complete:
        return
    rng = random.Random(seed)
    pool = _pool(model, lts)
    for _ in range(4):
        run = _walk(lts, rng, rng.randrange(1, 200))
        assert not _agree(model, lts, run), "a run of the LTS is a violation"
        _agree(model, lts, _inject(run, pool, rng))


def test_a_divergent_reaction_repeats_its_cycle_for_both_monitors() -> None:
    model = model_of(
        "process E() { internal_event_actions {} }\n"
        "process main() { instantiated_processes { e instof E(); f instof E(); }\n"
        " internal_event_actions { e :; f } }\n"
    )
    lts = explore(model)
    run = _walk(lts, random.Random(0), 40)
    assert len(run) == 40, "the reaction never ends"
    assert not _agree(model, lts, run)
    assert _agree(model, lts, [*run, "done(main)"])
    mon = StepMonitor(model)
    for seq, label in enumerate([*run, "done(main)"]):
        mon(_event(seq, label))
    assert mon.violation is not None and "the reaction after 0 controller events" in mon.violation.report()


def test_a_violation_names_what_the_semantics_allows() -> None:
    model = model_of(
        "controller T() { terminates; }\ncontroller N() { inputs In; terminates; needs In; }\n"
        "process main() { instantiated_processes { a instof T(); n instof N(); }\n"
        " internal_event_actions { a , n } }\n"
    )
    mon = StepMonitor(model)
    for seq, label in enumerate(["start(main)", "start(main.a)", "start(main.n)", "done(main.n)"]):
        mon(_event(seq, label))
    assert mon.violation is not None and mon.checked == 3
    report = mon.violation.report()
    # `n` needs an input nothing feeds: only `a` may end
    assert "the configuration after 0 controller events allows: done(main.a)" in report
    assert "done(main.n)" in report.splitlines()[0]
