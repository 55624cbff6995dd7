"""Cross-check: ``semantics.explore`` against the independent reference semantics.

§4.5: "two correct implementations give LTSs that are equal modulo branching
bisimulation". Both follow §4.5's chain construction, so they are in fact expected to be
strongly bisimilar; both are checked. On a disagreement the spec and the distinguishing
trace are printed, so the culprit can be found.

Specs with *concurrent use* (an instance started while it is already running, e.g.
``(a # b), a``) are compared too but not held to agreement: §4 does not say how two
running occurrences of one instance interact, and the two implementations read it
differently (see ``reference_semantics``); the checker reports such specs as defects.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings

from dcaverify.minimise import Equivalence, equivalent, from_lts
from semantics.explore import explore
from semantics.frontend import load_file, load_text
from tests.reference.reference_semantics import Reference
from tests.support.strategies import GeneratedSpec, specs


def compare(spec_text: str, equivalence: Equivalence) -> None:
    result = load_text(spec_text)
    assert result.model is not None, [d.message for d in result.diagnostics]
    ours = explore(result.model, max_states=20_000)
    assert ours.complete
    reference = Reference(result.model)
    ref = reference.lts()
    r = equivalent(ref, from_lts(ours), equivalence, names=("the reference", "semantics.explore"))
    if reference.concurrent_use:
        event(f"concurrent use, {'agree' if r.equivalent else 'differ'}")
        return
    assert r.equivalent, (
        f"\n{spec_text}\nnot equal modulo {equivalence.description}:\n"
        f"  trace: {r.trace}\n  {r.explanation}"
    )


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_explore_agrees_with_the_reference(spec: GeneratedSpec) -> None:
    # Branching bisimilarity is §4.5's contract; strong bisimilarity is what two exact
    # implementations of the chain construction give, and it holds too.
    compare(spec.text, Equivalence.BRANCHING)
    compare(spec.text, Equivalence.STRONG)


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
    for eq in (Equivalence.STRONG, Equivalence.BRANCHING):
        compare(GROUPS, eq)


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
        ours = explore(result.model, root, max_states=200_000)
        assert ours.complete
        reference = Reference(result.model, root)
        names = ("the reference", "explore")
        r = equivalent(reference.lts(), from_lts(ours), Equivalence.STRONG, names=names)
        assert r.equivalent or reference.concurrent_use, f"{path} ({root}): {r.trace}\n{r.explanation}"
