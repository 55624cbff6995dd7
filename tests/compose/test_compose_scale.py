"""The two targets of the compositional engine, in small: the fleet of door robots (every
robot runs for ever by design, declared) and the tidy-up task (a `#` at the root), decided
without the product, with the flat engine's verdicts and witnesses that replay on the
flat LTS; and both at sizes the flat engine cannot hold."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.verify import Engine, VerifyReport, run_checks
from semantics.frontend import load_file
from semantics.model import Model
from tests.verifier.verifier_support import load, replay

DOOR = Path(__file__).resolve().parents[2] / "examples" / "door"


def _fleet(tmp_path: Path, k: int, team: bool = False) -> Model:
    """``robot1 , … , robotK``, each the safe door-opening system (in a group ``team`` that
    the root runs alone, if ``team``)."""
    text = (DOOR / "door_opening_safe.dca").read_text(encoding="utf-8")
    head = text[: text.index("process main()")]
    insts = " ".join(f'robot{i} instof DoorOpenSystem("c1", "c2", "c3");' for i in range(1, k + 1))
    term = " , ".join(f"robot{i}" for i in range(1, k + 1))
    for f in DOOR.glob("*.dca"):
        (tmp_path / f.name).write_text(f.read_text(encoding="utf-8"), encoding="utf-8")
    spec = tmp_path / "fleet.dca"
    body = f"{{ instantiated_processes {{ {insts} }}\n internal_event_actions {{ {term} }} }}\n"
    if team:
        body = (
            f"process Team() {body}"
            "process main() { instantiated_processes { team instof Team(); }\n"
            " internal_event_actions { team } }\n"
        )
    else:
        body = f"process main() {body}"
    spec.write_text(head + body, encoding="utf-8")
    res = load_file(str(spec))
    assert res.ok and res.model is not None, [d.message for d in res.diagnostics]
    return res.model


def _tidy(n: int, timeout: str = "Timeout") -> str:
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place();" for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    return (
        "controller Timeout() { terminates; }\ncontroller Forever() { runs forever; }\n"
        "controller Find() { terminates; may fail; }\ncontroller Place() { terminates; uses arm; }\n"
        f"process main() {{ instantiated_processes {{ timeout instof {timeout}(); {insts} }}\n"
        f" internal_event_actions {{ timeout # ({branches}) }} }}\n"
    )


def _keys(rep: VerifyReport) -> list[tuple[str, str, str, bool]]:
    return sorted((r.check.value, r.status.value, r.subject, r.intended) for r in rep.all_results)


def _replays(flat: VerifyReport, results: list[CheckResult]) -> None:
    lts = flat.ltss["main"]
    for r in results:
        if r.trace:
            states = replay(lts, r.trace)
            if r.cycle_start is not None:
                assert states[r.cycle_start] == states[-1]


@pytest.mark.parametrize("team", [False, True])
def test_the_fleet_is_decided_compositionally_with_the_flat_verdicts(tmp_path: Path, team: bool) -> None:
    model = _fleet(tmp_path, 2, team)
    flat = run_checks(model, engine=Engine.FLAT)
    comp = run_checks(model, engine=Engine.COMPOSITIONAL)
    assert set(comp.engines["main"].decided_by.values()) == {"compositional"}
    assert _keys(comp) == _keys(flat)
    (nt,) = [r for r in comp.all_results if r.check is CheckName.NON_TERMINATION]
    # every robot runs for ever by design, and says so: intended, the declarations named
    assert nt.status is Status.WARN and nt.intended and "declared intended" in nt.message
    (flat_nt,) = [r for r in flat.all_results if r.check is CheckName.NON_TERMINATION]
    assert len(nt.trace) == len(flat_nt.trace)
    end = replay(flat.ltss["main"], nt.trace)[-1]
    assert end in analysis(flat.ltss["main"]).can_end
    _replays(flat, list(comp.all_results))


def test_a_timeout_over_the_branches_is_decided_compositionally_with_the_flat_verdicts() -> None:
    for text in (_tidy(3), _tidy(3, "Forever")):
        model = load(text)
        flat = run_checks(model, engine=Engine.FLAT)
        comp = run_checks(model, engine=Engine.COMPOSITIONAL)
        assert set(comp.engines["main"].decided_by.values()) == {"compositional"}, comp.engines
        assert comp.engines["main"].compositional["sides"] == 2
        assert _keys(comp) == _keys(flat)
        _replays(flat, list(comp.all_results))
    # a timeout that runs for ever never wins: the witness is a run on which the branches win
    (never,) = [
        r for r in comp.all_results if r.check is CheckName.PREEMPTION and r.subject.startswith("main:")
    ]
    assert never.status is Status.WARN and "the left side `timeout` never wins" in never.message
    assert never.trace[-2:] == ("stop(main.timeout)", "fail(main)") or never.trace[-2:] == (
        "stop(main.timeout)",
        "done(main)",
    )


@pytest.mark.timeout(120)
def test_both_targets_at_sizes_the_flat_engine_cannot_hold(tmp_path: Path) -> None:
    t0 = time.perf_counter()
    fleet = run_checks(_fleet(tmp_path, 30), engine=Engine.AUTO)
    tidy = run_checks(load(_tidy(200)), engine=Engine.AUTO)
    assert time.perf_counter() - t0 < 60
    for rep in (fleet, tidy):
        assert set(rep.engines["main"].decided_by.values()) == {"compositional"}
        assert rep.complete
    (nt,) = [r for r in fleet.all_results if r.check is CheckName.NON_TERMINATION]
    assert nt.intended and nt.status is Status.WARN
    (pre,) = [r for r in tidy.all_results if r.check is CheckName.PREEMPTION]
    assert pre.status is Status.PASS and "either side can win" in pre.message
    (conflict,) = [r for r in tidy.all_results if r.check is CheckName.RESOURCE_CONFLICT]
    assert conflict.overlaps_total == 200 * 199 // 2
