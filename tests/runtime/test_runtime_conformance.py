"""Stateful conformance: every runtime trace is a trace of the spec's LTS (§4).

A ``RuleBasedStateMachine`` draws a random spec (``tests/support/strategies.specs``),
runs it on the embedded runtime with puppet controllers, and follows the explorer's
LTS alongside. Each rule step picks one controller event the LTS enables in the
current stable state and makes the puppet do it; the labels the runtime emits must
be exactly the LTS chain after that event (stops inside an abort burst included: the
runtime emits the order §4.2 prescribes). Invariant: the runtime's running set is the
LTS state's. At the end, the root's status agrees. Specs with concurrent use (``a, a``)
are included (the runtime binds the second leaf as the LTS does); a reaction that the
LTS shows diverging must make the runtime report a livelock, not hang.
"""

from __future__ import annotations

import dataclasses
import os

import pytest
from hypothesis import HealthCheck, assume, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from dcagen.runtime import ReactionLivelock, RunStatus, Runtime
from tests.runtime.runtime_helpers import (
    Divergent,
    LtsFollower,
    controller_path,
    deployment_of_text,
    lts_of_model,
    puppet_runtime,
)
from tests.support.strategies import controller_specs, specs, terms


@st.composite
def group_specs(draw: st.DrawFn) -> str:
    """Random specs with sub-groups: two instances of a random group ``Sub``, an empty group,
    and random controllers, under a random term of ``main``."""
    ctrls = [draw(controller_specs(f"C{i}")) for i in range(4)]
    clean = [dataclasses.replace(c, needs_input=False, has_output=False) for c in ctrls]
    decls = "\n".join(c.declaration() for c in clean)
    sub_term = draw(terms(["c0", "c1"], max_depth=2))
    main_term = draw(terms(["c2", "c3", "s1", "s2", "e"], max_depth=3))
    return (
        f"{decls}\n"
        'process Sub() { instantiated_processes { c0 instof C0("h"); c1 instof C1("h"); }\n'
        f"  internal_event_actions {{ {sub_term} }} }}\n"
        "process Empty() { }\n"
        'process main() { instantiated_processes { c2 instof C2("h"); c3 instof C3("h");\n'
        "  s1 instof Sub(); s2 instof Sub(); e instof Empty(); }\n"
        f"  internal_event_actions {{ {main_term} }} }}\n"
    )

GROUPS_SPEC = st.sampled_from(
    [
        # sub-groups, empty groups (end at once), `:;` with groups, connection sets through external_io
        """
controller A(h) { may fail; }
controller B(h) { may terminate; }
controller F(h) { runs forever; outputs Out; }
controller N(h) { inputs In; needs In; }
process Sub() { instantiated_processes { a instof A("h"); b instof B("h"); }
                internal_event_actions { a # b } }
process Empty() { }
process Feed() { instantiated_processes { f instof F("h"); } external_io { Out = f, Out; }
                 internal_event_actions { f } }
process main() {
  instantiated_processes {
    s instof Sub(); e instof Empty(); n instof N("h"); p instof Feed(); t instof A("h");
  }
  internal_connections(p, l1) { p, Out -> n, In; }
  internal_event_actions { (s ; e ; (t :; s)) # (p[l1], e, n) }
}
""",
        """
controller A(h) { may fail; }
controller B(h) { }
process Sub() { instantiated_processes { a instof A("h"); b instof B("h"); }
                internal_event_actions { a : b } }
process Empty() { }
process main() {
  instantiated_processes { s instof Sub(); e instof Empty(); c instof B("h"); d instof A("h"); }
  internal_event_actions { (e # s) , ((s # c) ; d) }
}
""",
        """
controller A(h) { may fail; }
process Empty() { }
process Mid() { instantiated_processes { x instof A("h"); e instof Empty(); y instof A("h"); }
                internal_event_actions { (e : x) # (y ; e) } }
process main() {
  instantiated_processes { m instof Mid(); k instof A("h"); }
  internal_event_actions { (m :; k) # k }
}
""",
    ]
)


class RuntimeFollowsLts(RuleBasedStateMachine):
    @initialize(data=st.data())
    def setup(self, data: st.DataObject) -> None:
        kind = data.draw(st.sampled_from(["random", "groups", "fixed"]), label="kind")
        if kind == "random":  # nested groups, exports, connection sets, concurrent use
            text = data.draw(specs(max_controllers=4), label="spec").text
        elif kind == "groups":
            text = data.draw(group_specs(), label="spec")
        else:
            text = data.draw(GROUPS_SPEC, label="spec")
        model, dep = deployment_of_text(text)
        lts = lts_of_model(model)
        assume(lts.complete)
        self.lts = lts
        self.follow = LtsFollower(lts)
        self.rt: Runtime = puppet_runtime(dep)
        try:
            expected, state = self.follow.chain_from(lts.initial, None)
        except Divergent:
            res = self.rt.run(until=0.0)  # the runtime must not hang either
            assert res.status is RunStatus.HALTED and "livelock" in res.reason
            assume(False)
        self.rt.init()
        self.rt.start()
        assert self.rt.recorder.labels() == expected, (text, self.rt.recorder.labels(), expected)
        self.follow.state = state
        self.seen = len(expected)

    @precondition(
        lambda self: hasattr(self, "follow") and not self.follow.final and self.follow.world_events()
    )
    @rule(data=st.data())
    def controller_event(self, data: st.DataObject) -> None:
        label = data.draw(st.sampled_from(self.follow.world_events()), label="event")
        path, ok = controller_path(label)
        proc = self.rt.controllers[path]

        def act() -> None:
            if ok:
                proc.impl.done(None)
            else:
                proc.impl.fail("scripted failure")

        try:
            expected, state = self.follow.chain_from(self.follow.state, label)
        except Divergent:
            # The LTS's reaction never ends; the runtime must say so rather than hang.
            with pytest.raises(ReactionLivelock):
                act()
            assume(False)
        act()
        got = self.rt.recorder.labels()[self.seen :]
        assert got == expected, f"after {label}: runtime {got} != LTS {expected}"
        self.follow.state = state
        self.seen += len(got)

    @rule()
    def time_passes(self) -> None:
        # Puppets do nothing on their own: letting simulated time pass changes nothing.
        if not hasattr(self, "follow"):
            return
        before = len(self.rt.recorder.events)
        self.rt.clock.run(until=self.rt.clock.now() + 1.0)
        assert len(self.rt.recorder.events) == before

    @invariant()
    def running_sets_agree(self) -> None:
        if not hasattr(self, "follow"):
            return
        if self.follow.final:
            assert self.rt.running() == frozenset()
        else:
            assert self.rt.running() == self.follow.running()

    @invariant()
    def final_status_agrees(self) -> None:
        if not hasattr(self, "follow") or not self.follow.final:
            return
        res = self.rt.run(until=0.0)
        root = self.lts.states[self.follow.state].root.value
        assert res.status is (RunStatus.DONE if root == "done" else RunStatus.FAILED)


RuntimeFollowsLts.TestCase.settings = settings(
    # DCA_CONFORMANCE_EXAMPLES=1000 for a longer hunt for divergences.
    max_examples=int(os.environ.get("DCA_CONFORMANCE_EXAMPLES", "120")),
    stateful_step_count=25,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
TestRuntimeFollowsLts = RuntimeFollowsLts.TestCase
