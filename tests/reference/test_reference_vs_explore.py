"""Cross-check: ``semantics.explore`` against the reference interpreter, with no exemption.

§4.5: "two correct implementations give LTSs that are equal modulo branching
bisimulation". Both follow §4.5's chain construction, so they are in fact expected to be
strongly bisimilar, and that is what is checked (twice: see ``agreement``). Concurrent
use is compared too: the reference follows the explorer's documented policy
(``Policy.SHARED``, docs/decisions.md "Concurrent use"), so every spec must agree. On a
disagreement the spec and the distinguishing trace are printed.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from dcaverify.bisim.generic import from_lts
from semantics.explore import explore
from semantics.frontend import load_file, load_text
from tests.reference.agreement import assert_agrees, deterministic_bisimilar, disagreement
from tests.reference.reference_semantics import Policy, Reference
from tests.support.strategies import GeneratedSpec, specs

# ~1200 random specs of the shared strategy (nested groups, exports, group-owned sets,
# concurrent use) take ~15 s on one core.
CROSS_CHECK = settings(
    max_examples=1200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


def explore_agrees_with_the_reference(spec: GeneratedSpec) -> None:
    """The property of the random cross-check (the quality tests run it on mutants)."""
    assert_agrees(spec.text, Policy.SHARED)


@CROSS_CHECK
@given(specs())
def test_explore_agrees_with_the_reference(spec: GeneratedSpec) -> None:
    explore_agrees_with_the_reference(spec)


@settings(max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_the_two_policies_coincide_without_concurrent_use(spec: GeneratedSpec) -> None:
    model = load_text(spec.text).model
    assert model is not None
    shared = Reference(model, policy=Policy.SHARED)
    a = shared.lts()
    if shared.concurrent_use:
        return  # where the policies differ (the test below shows how)
    independent = Reference(model, policy=Policy.INDEPENDENT)
    b = independent.lts()
    assert not independent.concurrent_use
    assert deterministic_bisimilar(a, b) is None, spec.text


POLICY_SPEC = """
controller A(h) { runs forever; }
controller B(h) { terminates; }
process main() {
    instantiated_processes { a instof A("h"); b instof B("h"); }
    internal_event_actions { a , (a # b) }
}
"""


def test_the_policy_decides_what_a_stop_of_a_shared_instance_does() -> None:
    model = load_text(POLICY_SPEC).model
    assert model is not None
    # One process: stopping `a` inside `#` ends the other leaf too, and `main` fails.
    assert disagreement(model, policy=Policy.SHARED) is None
    shared = Reference(model, policy=Policy.SHARED).lts()
    assert "fail(main)" in {lab for _s, lab, _t in shared.transitions}
    # A process per occurrence: the left `a` keeps running, so `main` never ends.
    independent = Reference(model, policy=Policy.INDEPENDENT).lts()
    assert not {"fail(main)", "done(main)"} & {lab for _s, lab, _t in independent.transitions}
    trace = deterministic_bisimilar(independent, from_lts(explore(model)))
    assert trace == ["start(main)", "start(main.a)", "start(main.a)", "start(main.b)",
                     "done(main.b)", "stop(main.a)", "fail(main)"]


GROUPS = """
controller A(h) { terminates; may fail; }
controller B(h) { may terminate; }
controller F(h) { runs forever; }
controller P(h) { outputs Out; terminates; }
controller Q(h) { inputs In; terminates; needs In; }
process Sub() {
    instantiated_processes { a instof A("h"); b instof B("h"); }
    internal_event_actions { a :; b }
}
process Feed() {
    instantiated_processes { p instof P("h"); q instof Q("h"); }
    internal_connections(p, l1) { p, Out -> q, In; }
    internal_event_actions { p[l1], q }
}
process Empty() { }
process main() {
    instantiated_processes { s instof Sub(); f instof F("h"); d instof Feed(); e instof Empty(); }
    internal_event_actions { (s # f) ; (e, d) }
}
"""


def test_nested_groups_recurrence_data_flow_and_empty_groups_agree() -> None:
    assert_agrees(GROUPS)


ROOT_DIR = Path(__file__).resolve().parents[2]
SPEC_FILES = sorted(
    str(p.relative_to(ROOT_DIR))
    for pattern in ("examples/**/*.dca", "tests/corpus/verify/*.dca", "tests/corpus/*/should_pass/*.dca")
    for p in ROOT_DIR.glob(pattern)
)


@pytest.mark.parametrize("path", SPEC_FILES)
def test_the_examples_and_the_corpus_agree_strongly(path: str) -> None:
    result = load_file(str(ROOT_DIR / path))
    if result.model is None:  # specs written to show errors have no LTS to compare
        assert result.errors
        return
    for root in result.model.roots:
        problem = disagreement(result.model, root)
        assert problem is None, f"{path} ({root}): {problem}"
