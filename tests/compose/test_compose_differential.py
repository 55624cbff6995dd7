"""The compositional engine against the flat one, on random specs: the same verdict for
every check, and every witness a run of the flat LTS that shows what it claims."""

from __future__ import annotations

from collections import Counter

from hypothesis import HealthCheck, given, settings

from dcaverify.checks.deadlock import deadlock_states
from dcaverify.compose.structure import Decomposition, decompose
from dcaverify.graph.analysis import analysis
from dcaverify.graph.fairness import fair_events
from dcaverify.verdict import CheckName, CheckResult
from dcaverify.verify import Engine, run_checks
from semantics.lts import Lts
from semantics.model import Model
from tests.compose.compose_support import preemption_as_near, specs
from tests.verifier.verifier_support import load, replay

# Checks whose findings are one per subject on both engines (deadlock: ties among equally
# near deadlocks may be ordered differently beyond the first MAX_FINDINGS).
_BY_SUBJECT = {
    CheckName.CONCURRENT_USE,
    CheckName.RESOURCE_CONFLICT,
    CheckName.DEAD_CODE,
    CheckName.PREEMPTION,
    CheckName.NON_TERMINATION,
}


def _verdicts(results: tuple[CheckResult, ...], check: CheckName) -> Counter[tuple[str, str, bool]]:
    return Counter((r.status.value, r.subject, r.intended) for r in results if r.check is check)


def _assert_witness(model: Model, lts: Lts, flat: CheckResult | None, r: CheckResult) -> None:
    if not r.trace:
        return
    states = replay(lts, r.trace)
    end = states[-1]
    if r.check is CheckName.DEADLOCK:
        assert end in deadlock_states(model, lts)
        assert flat is not None and len(r.trace) == len(flat.trace)  # as short as the flat one
    if r.check is CheckName.RESOURCE_CONFLICT and not r.overlaps_total:
        a, b = r.subject.split(": ", 1)[1].split(", ")
        assert {a, b} <= lts.states[end].running
        assert flat is not None and len(r.trace) == len(flat.trace)
    if r.check is CheckName.NON_TERMINATION:
        an = analysis(lts)
        if r.cycle_start is not None:  # a lasso: the cycle comes back where it began
            assert states[r.cycle_start] == end
        if "can never end" in r.message:
            assert end not in an.may_end
        else:
            assert end in an.can_end
            if r.cycle_start is None:  # quiescent: no fair `done` enabled there
                assert lts.states[end].stable
                assert not (an.enabled_done[end] & fair_events(model, lts.root))
    if r.check is CheckName.PREEMPTION and flat is not None and flat.status is r.status and flat.trace:
        assert preemption_as_near(lts, r.trace, flat.trace)  # as short as the flat one
    if r.check is CheckName.PROPERTY:
        assert flat is not None and len(r.trace) == len(flat.trace)  # as short as the flat one
    if r.check is CheckName.CONCURRENT_USE:
        assert r.trace[-1] == f"start({r.subject})"
        assert flat is not None and len(r.trace) == len(flat.trace)


def _compare(text: str) -> bool:
    model = load(text)
    flat = run_checks(model, engine=Engine.FLAT, max_states=50_000)
    comp = run_checks(model, engine=Engine.COMPOSITIONAL, max_states=50_000)
    if not flat.complete:
        return False
    (root,) = model.roots
    fr, cr = flat.results[root], comp.results[root]
    lts = flat.ltss[root]
    for check in CheckName:
        if check in _BY_SUBJECT or check is CheckName.PROPERTY:
            assert _verdicts(cr, check) == _verdicts(fr, check), (check, text)
        else:
            assert {r.status for r in cr if r.check is check} == {r.status for r in fr if r.check is check}
            assert {r.subject for r in cr if r.check is check} <= {
                r.subject for r in fr if r.check is check
            } | {root} or len([r for r in fr if r.check is check]) > 5
        by_subject: dict[tuple[CheckName, str], list[CheckResult]] = {}
        for r in fr:
            by_subject.setdefault((r.check, r.subject), []).append(r)
        for r in cr:
            if r.check is check:
                # two `#` of one group may read alike (`c1 # c1` twice): the same length as one
                twins = by_subject.get((r.check, r.subject), [])
                flat_r = next((f for f in twins if len(f.trace) == len(r.trace)), twins[0] if twins else None)
                _assert_witness(model, lts, flat_r, r)
    decomposed = isinstance(decompose(model, root), Decomposition)
    if decomposed and not comp.engines[root].note:
        # non-termination is composed, never left to the flat engine
        assert comp.engines[root].decided_by["non-termination"] == "compositional"
    return decomposed


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_the_compositional_engine_gives_the_flat_engines_verdicts(text: str) -> None:
    _compare(text)


def test_the_generator_reaches_both_paths() -> None:
    """Independent operands are decomposed and interacting ones are not (a test of the tests)."""
    shared = load(
        "controller T() { terminates; }\nprocess main() {"
        " instantiated_processes { a instof T(); b instof T(); }"
        " internal_event_actions { a , (b ; a) } }\n"
    )
    assert not isinstance(decompose(shared, "main"), Decomposition)
    free = load(
        "controller T() { terminates; }\nprocess main() {"
        " instantiated_processes { a instof T(); b instof T(); }"
        " internal_event_actions { a , b } }\n"
    )
    assert isinstance(decompose(free, "main"), Decomposition)
