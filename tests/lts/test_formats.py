"""The LTS formats: .aut round trips and located errors, .dot and JSON exports."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings

from dcaverify.bisim.generic import GenericLts, from_lts
from dcaverify.formats import AutError, read_aut, write_aut, write_dot, write_json_lts
from semantics.diagnostics import CODES
from semantics.lts import Label, LabelKind, Lts, RootStatus, StateInfo, Transition
from tests.lts.lts_helpers import random_lts

# A hand-made spec LTS: start(main), start(main.a), then done(main.a) or fail(main.a).
RUN = StateInfo(stable=True, root=RootStatus.RUNNING, running=frozenset({"main", "main.a"}),
                enabled=frozenset({"main.a"}))
CHAIN = StateInfo(stable=False, root=RootStatus.RUNNING, running=frozenset({"main"}))
SMALL = Lts(
    root="main",
    initial=0,
    states=(
        StateInfo(stable=False, root=RootStatus.IDLE),
        CHAIN,
        RUN,
        CHAIN,
        StateInfo(stable=True, root=RootStatus.DONE),
        StateInfo(stable=True, root=RootStatus.FAILED),
    ),
    transitions=(
        Transition(0, Label(LabelKind.START, "main"), 1, pos=None),
        Transition(1, Label(LabelKind.START, "main.a"), 2, pos=0),
        Transition(2, Label(LabelKind.DONE, "main.a"), 3, pos=0, world=True),
        Transition(3, Label(LabelKind.DONE, "main"), 4, pos=None),
        Transition(2, Label(LabelKind.FAIL, "main.a"), 5, pos=0, world=True),
    ),
)


def test_aut_of_a_spec_lts_uses_the_labels_verbatim() -> None:
    text = write_aut(SMALL)
    assert text.splitlines() == [
        "des (0, 5, 6)",
        '(0,"start(main)",1)',
        '(1,"start(main.a)",2)',
        '(2,"done(main.a)",3)',
        '(3,"done(main)",4)',
        '(2,"fail(main.a)",5)',
    ]
    assert read_aut(text) == from_lts(SMALL)


def test_tau_is_written_tau() -> None:
    g = GenericLts(0, 2, ((0, "tau", 1),))
    assert write_aut(g) == 'des (0, 1, 2)\n(0,"tau",1)\n'
    assert str(Label(LabelKind.TAU)) == "tau"


@settings(max_examples=100, deadline=None)
@given(random_lts(labels=("tau", "start(main)", "done(main.a)", "fail(x.y)", "a b")))
def test_aut_round_trip(g: GenericLts) -> None:
    assert read_aut(write_aut(g)) == g


def test_read_aut_accepts_bare_labels_blank_lines_and_cadp_i() -> None:
    g = read_aut("des (1, 3, 3)\n\n(0, a, 1)\n( 1 , \"b(c)\" , 2 )\n(2, i, 0)\n")
    assert g == GenericLts(1, 3, ((0, "a", 1), (1, "b(c)", 2), (2, "tau", 0)))


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        ("", 1, "empty file"),
        ("hello\n", 1, "bad header"),
        ("des (0, 1)\n(0,\"a\",0)\n", 1, "bad header"),
        ("des (0, 1, 2)\n(0,\"a\",1\n", 2, "bad transition"),
        ("des (0, 2, 2)\n(0,\"a\",1)\n(1,\"a\",7)\n", 3, "state 7 is out of range"),
        ("des (0, 2, 2)\n(0,\"a\",1)\n", 1, "declares 2 transitions but the file has 1"),
        ("des (5, 0, 2)\n", 1, "initial state 5 is not a state"),
        ("des (0, 0, 0)\n", 1, "declares no states"),
        ("des (0, 1, 2)\n\n\n(0,\"a,1)\n", 4, "bad transition"),
        ("\x00\x01binary", 1, "bad header"),
    ],
)
def test_malformed_aut_gives_a_located_error(text: str, line: int, fragment: str) -> None:
    with pytest.raises(AutError) as info:
        read_aut(text, "x.aut")
    err = info.value
    assert err.line == line
    assert fragment in err.message
    assert str(err).startswith(f"x.aut:{line}:")
    d = err.diagnostic()
    assert d.code in CODES and d.span.line == line


def test_dot_styles_stable_chain_and_final_states() -> None:
    dot = write_dot(SMALL)
    assert dot.startswith("digraph lts {") and dot.rstrip().endswith("}")
    assert "__start -> 0;" in dot
    assert '2 [shape=circle, label="2"' in dot  # stable
    assert "1 [shape=point" in dot  # inside a chain
    assert '4 [shape=doublecircle, label="4"' in dot and '5 [shape=doublecircle' in dot  # final
    assert '2 -> 3 [label="done(main.a)", style=bold' in dot  # controller event
    assert '1 -> 2 [label="start(main.a)", color=gray30' in dot  # reaction step
    assert "running: main, main.a" in dot
    generic = write_dot(GenericLts(0, 2, ((0, "tau", 1),)))
    assert '0 -> 1 [label="tau", style=dashed];' in generic and "1 [shape=doublecircle" in generic


def test_json_lts_has_states_with_info_and_transitions_with_positions() -> None:
    doc = json.loads(write_json_lts(SMALL))
    assert doc["version"] == 1 and doc["root"] == "main" and doc["initial"] == 0 and doc["complete"]
    assert len(doc["states"]) == 6 and len(doc["transitions"]) == 5
    assert doc["states"][2] == {
        "id": 2, "stable": True, "root": "running", "running": ["main", "main.a"],
        "enabled": ["main.a"], "blocked": [], "fed": [],
    }
    assert doc["states"][5]["root"] == "failed"
    assert doc["transitions"][2] == {"src": 2, "label": "done(main.a)", "dst": 3, "world": True, "pos": 0}
    assert doc["transitions"][0]["pos"] is None
