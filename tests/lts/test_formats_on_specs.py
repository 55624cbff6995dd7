"""Exports of LTSs explored from real specs: .aut round trip, .dot and JSON with sources."""

from __future__ import annotations

import json

from dcaverify.bisim.generic import from_lts
from dcaverify.formats import read_aut, write_aut, write_dot, write_json_lts
from dcaverify.minimise import Equivalence, equivalent, minimise
from semantics.explore import explore
from semantics.frontend import load_text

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
