"""Preemption on the runtime: after a ``#`` is decided, the losers act no more.

Random specs (with sub-groups) run with periodic controllers that end at random
simulated times. From the merged log of trace labels and ``calc()`` calls:

* no controller's ``calc`` runs after its ``stop`` (until it is started again), and no
  ``done``/``fail`` of it is reported after its ``stop``;
* when a group reports its end (``done(g)``/``fail(g)``), nothing below it is running:
  every running loser was stopped before the composite ended;
* every stop happens inside the reaction of the winner's event: at the same instant of
  simulated time as the event that decided it.
"""

from __future__ import annotations

import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcagen.runtime import CalcRecord, Controller, InstanceDecl, RunStatus, Runtime, SimClock, TraceEvent
from tests.runtime.runtime_helpers import deployment_of_text
from tests.support.strategies import specs

WITH_GROUPS = """
controller A(h) { may fail; }
controller B(h) { }
process Sub2() { instantiated_processes { z instof B("h"); } internal_event_actions { z } }
process Sub() { instantiated_processes { x instof A("h"); y instof B("h"); y2 instof B("h"); }
                internal_event_actions { (x, y) # y2 } }
process main() {
  instantiated_processes {
    s instof Sub(); t instof Sub(); s2 instof Sub2();
    c instof B("h"); d instof A("h"); e instof A("h"); f instof B("h");
  }
  internal_event_actions { ((s , c) # (t ; d)) , (e # (f :; s2)) }
}
"""


def timed_factory(seed: int, may_fail: set[str], ports: tuple[tuple[str, ...], tuple[str, ...]]):  # type: ignore[no-untyped-def]
    rng = random.Random(seed)

    def make(inst: InstanceDecl) -> Controller:
        end_at = rng.randint(1, 12) * 0.5
        fail = inst.type_name in may_fail and rng.random() < 0.3

        class Timed(Controller):
            period = 0.25
            EXTRA_INPUTS, EXTRA_OUTPUTS = ports

            def run(self) -> None:
                self.t_end = self.now() + end_at

            def calc(self) -> None:
                if self.now() >= self.t_end:
                    self.fail("timed out") if fail else self.done(self.now())

        return Timed()

    return make


def _check(log: list[object], groups: set[str]) -> None:
    running: set[str] = set()
    stopped: set[str] = set()
    last_event_time = 0.0
    for item in log:
        if isinstance(item, CalcRecord):
            assert item.path not in stopped, f"calc of {item.path} after its stop"
            assert item.path in running
            continue
        assert isinstance(item, TraceEvent)
        x = item.instance
        if item.kind.value == "start":
            running.add(x)
            stopped.discard(x)
        elif item.kind.value == "stop":
            assert item.time == last_event_time, "a stop outside the reaction that decided it"
            running.discard(x)
            stopped.add(x)
        else:
            assert x not in stopped, f"{item.label} after stop({x})"
            if x in groups:
                below = {r for r in running if r.startswith(x + ".")}
                assert not below, f"{item.label} while {sorted(below)} still run"
            else:
                last_event_time = item.time
            running.discard(x)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), seed=st.integers(0, 2**32 - 1))
def test_losers_stop_and_stay_stopped(data: st.DataObject, seed: int) -> None:
    if data.draw(st.booleans()):
        text = WITH_GROUPS
        may_fail = {"A"}
    else:
        gs = data.draw(specs(max_controllers=5, with_connections=False))
        text = gs.text
        may_fail = {c.name for c in gs.controllers if c.may_fail}
    _, dep = deployment_of_text(text)
    log: list[object] = []
    impls = {c.name: timed_factory(seed, may_fail, (c.inputs, c.outputs)) for c in dep.controller_types}
    rt = Runtime(dep, impls, clock=SimClock(), sinks=[log.append], on_calc=log.append)
    res = rt.run(until=100.0, shutdown=False)
    if res.status is RunStatus.HALTED:  # `e :; e` over groups that end at once: a livelock
        assert "livelock" in res.reason
        return
    _check(log, {i.path for i in dep.groups()})
    if rt.ended:
        assert rt.running() == frozenset()
