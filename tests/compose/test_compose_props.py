"""User properties at a decomposed root: those over one operand's instances are decided
from that operand (the flat verdict, a shortest witness that replays); the others go to
the flat engine, and the JSON's note says why."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dcaverify.verdict import CheckName, Status
from dcaverify.verify import Engine, run_checks
from tests.verifier.verifier_support import load, replay

_SPEC = (
    "controller T() { terminates; }\ncontroller R() { runs forever; }\n"
    "process Arm() { instantiated_processes { f instof T(); p instof T(); }"
    " internal_event_actions { f ; p } }\n"
    "process main() { instantiated_processes { a instof Arm(); b instof Arm(); w instof R(); }\n"
    " internal_event_actions { a , b , w }\n properties { PROPS } }\n"
)


def _both(props: str) -> tuple[list[tuple[str, str]], list[tuple[str, str]], str, dict[str, str]]:
    model = load(_SPEC.replace("PROPS", props))
    flat = run_checks(model, engine=Engine.FLAT, only={CheckName.PROPERTY})
    comp = run_checks(model, engine=Engine.COMPOSITIONAL, only={CheckName.PROPERTY})
    fr = [(r.subject, r.status.value) for r in flat.all_results]
    cr = [(r.subject, r.status.value) for r in comp.all_results]
    by = {r.subject: r for r in flat.all_results}
    for r in comp.all_results:
        if r.trace:
            replay(flat.ltss["main"], r.trace)
            assert len(r.trace) == len(by[r.subject].trace)
    info = comp.engines["main"]
    return fr, cr, info.note, dict(info.decided_by)


def test_properties_over_one_operand_are_decided_from_it() -> None:
    props = (
        "order: start(a.p) only after done(a.f); early: start(b.p) only after start(b.f);"
        " never running(a.f) && running(a.p); never running(b.p); always running(w);"
    )
    fr, cr, note, decided = _both(props)
    assert decided["property"] == "compositional" and note == ""
    assert sorted(cr) == sorted(fr)
    assert {s for _subject, s in fr} == {"pass", "fail"}


def test_the_others_go_to_the_flat_engine_and_say_why() -> None:
    for props, why in (
        ("start(b.f) only after done(a.p);", "several operands"),
        ("always running(a.f) || running(b.f);", "an operand has ended"),
        ("after start(a.f) eventually done(a.p);", "depends on every operand"),
        ("never !running(a.p);", "its operand has ended"),
    ):
        fr, cr, note, decided = _both(props)
        assert decided["property"] == "flat" and why in note and note.startswith("left to the flat engine")
        assert cr == fr
    # an unfailing witness: `always` of the forever-running watch holds
    _fr, cr, _note, _d = _both("always running(w);")
    assert cr == [("main: always running(w)", Status.PASS.value)]


def test_never_and_always_over_several_operands_are_decided_from_their_valuations() -> None:
    for props in (
        "never running(a.f) && running(b.f);",  # fails: both arms find at once
        "never running(a.p) && running(b.f) && running(w);",  # a.p, then b.f still running
        "never running(a.f) && !running(b.f) && running(b.p);",  # holds only by b's order
        "always running(a.f) || running(a.p) || running(w);",  # holds: `w` runs for ever
        "always !running(a.f) || !running(b.p);",  # fails: a.f while b is at p
    ):
        fr, cr, note, decided = _both(props)
        assert decided["property"] == "compositional" and note == "", (props, note)
        assert cr == fr, props


_ATOMS = ["running(a.f)", "running(a.p)", "running(b.f)", "running(b.p)", "running(w)"]


@st.composite
def _formula(draw: st.DrawFn, depth: int = 0) -> str:
    if depth >= 2 or draw(st.booleans()):
        atom = draw(st.sampled_from(_ATOMS))
        return f"!{atom}" if draw(st.booleans()) else atom
    op = draw(st.sampled_from(["&&", "||"]))
    return f"({draw(_formula(depth + 1))} {op} {draw(_formula(depth + 1))})"


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(["never", "always"]), _formula())
def test_random_state_properties_over_operands_are_the_flat_verdicts(kind: str, formula: str) -> None:
    # decided from the operands' valuations, or left to the flat engine (an ended operand
    # would decide it): either way the flat verdict, and a witness as short
    fr, cr, note, decided = _both(f"{kind} {formula};")
    assert cr == fr
    assert decided["property"] == "compositional" or "has ended" in note
