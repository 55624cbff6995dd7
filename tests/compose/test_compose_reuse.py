"""Per-type reuse across resources: operands whose types differ only in their names and the
resources they use are explored once (``dcaverify.compose.structure``), and the verdicts
stay the flat engine's."""

from __future__ import annotations

from benchmarks.bench_scale import robots_spec
from dcaverify.verdict import CheckName
from dcaverify.verify import Engine, VerifyReport, run_checks
from tests.verifier.verifier_support import load, replay


def _both(text: str) -> tuple[VerifyReport, VerifyReport]:
    model = load(text)
    return run_checks(model, engine=Engine.FLAT), run_checks(model, engine=Engine.COMPOSITIONAL)


def _same(flat: VerifyReport, comp: VerifyReport) -> None:
    def key(rep: VerifyReport) -> list[tuple[str, str, str, int, int | None]]:
        return sorted(
            (r.check.value, r.status.value, r.subject, len(r.trace), r.overlaps_total)
            for r in rep.all_results
        )

    assert key(flat) == key(comp)
    assert set(comp.engines["main"].decided_by.values()) == {"compositional"}
    lts = flat.ltss["main"]
    for r in comp.all_results:
        if r.check is CheckName.RESOURCE_CONFLICT and r.trace:
            end = replay(lts, r.trace)[-1]
            a, b = r.overlaps[0] if r.overlaps else r.subject.split(": ", 1)[1].split(", ")
            assert {a, b} <= lts.states[end].running


def test_robots_with_arms_of_their_own_are_one_exploration() -> None:
    flat, comp = _both(robots_spec(2, 3))
    _same(flat, comp)
    assert comp.engines["main"].compositional["distinct"] == 1
    subjects = {r.subject for r in comp.all_results if r.check is CheckName.RESOURCE_CONFLICT}
    assert {s.split(":")[0] for s in subjects} == {"arm1", "arm2"}


def _two(share: bool, forever: bool = False) -> str:
    """Two robots of two types, each running ``a , b`` on their arm; robot 2's ``b`` uses a
    hand instead unless ``share``; robot 2 may declare ``runs forever``."""
    second = "arm2" if share else "hand2"
    props = " properties { runs forever; }" if forever else ""
    return (
        "controller A1() { terminates; uses arm1; }\ncontroller A2() { terminates; uses arm2; }\n"
        f"controller B2() {{ terminates; uses {second}; }}\n"
        "process R1() { instantiated_processes { a instof A1(); b instof A1(); c instof A1(); }"
        " internal_event_actions { a , (b ; c) } }\n"
        "process R2() { instantiated_processes { a instof A2(); b instof B2(); c instof A2(); }"
        f" internal_event_actions {{ a , (b ; c) }}{props} }}\n"
        "process main() { instantiated_processes { r1 instof R1(); r2 instof R2(); }"
        " internal_event_actions { r1 , r2 } }\n"
    )


def test_which_controllers_share_a_resource_is_part_of_the_shape() -> None:
    # the leaves `a` and `b ; c` are operands: `b ; c` of robot 2 shares robot 1's pattern
    # (one resource) only when its `b` and `c` use the same one
    flat, comp = _both(_two(share=True))
    _same(flat, comp)
    assert comp.engines["main"].compositional["distinct"] == 2
    flat, comp = _both(_two(share=False))
    _same(flat, comp)
    assert comp.engines["main"].compositional["distinct"] == 3


def test_a_nest_group_that_runs_forever_is_not_shared_with_one_that_does_not() -> None:
    flat, comp = _both(_two(share=True, forever=True))
    _same(flat, comp)
    assert comp.engines["main"].compositional["distinct"] == 4
