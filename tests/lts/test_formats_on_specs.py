"""Exports of LTSs explored from real specs: .aut round trip, .dot and JSON with sources;
on a fixed spec and on the shared random specs."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings

from dcaverify.bisim.generic import from_lts
from dcaverify.formats import read_aut, write_aut, write_dot, write_json_lts
from dcaverify.minimise import Equivalence, equivalent, minimise
from semantics.explore import explore
from semantics.frontend import load_text
from tests.support.strategies import GeneratedSpec, specs

SPEC = """controller A(h) { terminates; may fail; }
controller B(h) { runs forever; }
process main() {
    instantiated_processes { a instof A("h"); b instof B("h"); }
    internal_event_actions { a # b }
}
"""


def explored():
    result = load_text(SPEC, "door.dca")
    assert result.model is not None
    return result.model, explore(result.model)


def test_aut_round_trip_of_an_explored_lts() -> None:
    _model, lts = explored()
    text = write_aut(lts)
    assert text.startswith(f"des ({lts.initial}, {len(lts.transitions)}, {lts.n_states})\n")
    assert '"start(main)"' in text and '"stop(main.b)"' in text
    back = read_aut(text, "door.aut")
    assert back == from_lts(lts)
    assert equivalent(back, from_lts(lts), Equivalence.STRONG).equivalent
    # a minimised LTS exports and reads back too
    m = minimise(back, Equivalence.BRANCHING)
    assert read_aut(write_aut(m)) == m


def test_dot_and_json_name_the_source_of_each_transition() -> None:
    model, lts = explored()
    dot = write_dot(lts, model)
    assert "door.dca:5:" in dot  # the tooltip of a step names the term's line
    doc = json.loads(write_json_lts(lts, model))
    assert len(doc["transitions"]) == len(lts.transitions)
    sourced = [t for t in doc["transitions"] if "source" in t]
    assert sourced and all(t["source"]["file"] == "door.dca" and t["source"]["line"] == 5 for t in sourced)
    assert any(t["label"] == "done(main.a)" and t["world"] for t in doc["transitions"])
    roots = {s["root"] for s in doc["states"]}
    assert {"done", "failed"} <= roots


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_exports_and_minimisation_of_random_specs(spec: GeneratedSpec) -> None:
    """On the shared random specs (nested groups, exports, connection sets, concurrent
    use): the .aut round trip is exact, the JSON names every transition's source, and
    minimisation keeps the LTS equivalent and is idempotent."""
    result = load_text(spec.text, "random.dca")
    assert result.model is not None
    lts = explore(result.model)
    generic = from_lts(lts)
    assert read_aut(write_aut(lts), "random.aut") == generic
    doc = json.loads(write_json_lts(lts, result.model))
    assert len(doc["transitions"]) == len(lts.transitions) and len(doc["states"]) == lts.n_states
    sourced = {t["label"] for t in doc["transitions"] if "source" in t}
    # every label below the root comes from a place in a term
    assert sourced == {str(t.label) for t in lts.transitions if t.label.instance != lts.root}
    for eq in (Equivalence.STRONG, Equivalence.BRANCHING):
        m = minimise(generic, eq)
        assert m.n_states <= generic.reachable().n_states
        assert equivalent(m, generic, eq).equivalent
        assert minimise(m, eq) == m
