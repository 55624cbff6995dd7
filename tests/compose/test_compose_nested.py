"""Composition along the group hierarchy: operands that are groups running a ``,`` of their
own are followed down to their leaves (a fleet of robots with N branches each, nested
teams), one exploration per distinct leaf shape, with the flat engine's verdicts and
witnesses that replay on the flat LTS; and the interacting clusters that POR reads."""

from __future__ import annotations

import pytest

from dcaverify.compose.clusters import interacting_clusters
from dcaverify.compose.structure import Decomposition, decompose
from dcaverify.verdict import CheckName, Status
from dcaverify.verify import VerifyReport
from tests.compose.compose_support import same_as_flat
from tests.verifier.verifier_support import load

_DECLS = (
    "controller Find() { terminates; may fail; }\n"
    "controller Place() { terminates; uses arm; }\n"
    "controller Watch() { runs forever; }\n"
    "controller T() { terminates; }\n"
)


def fleet(k: int, n: int, timeout: bool = False) -> str:
    """``robot1 , … , robotK``, each running ``find1 : place1 , … , findN : placeN``
    (beside a timeout that preempts them all, if ``timeout``)."""
    insts = " ".join(f"find{i} instof Find(); place{i} instof Place();" for i in range(1, n + 1))
    branches = " , ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    robots = " ".join(f"robot{j} instof Robot();" for j in range(1, k + 1))
    team = " , ".join(f"robot{j}" for j in range(1, k + 1))
    if timeout:
        robots += " timeout instof T();"
        team = f"timeout # ({team})"
    return (
        _DECLS
        + f"process Robot() {{ instantiated_processes {{ {insts} }}"
        + f" internal_event_actions {{ {branches} }} }}\n"
        + f"process main() {{ instantiated_processes {{ {robots} }} internal_event_actions {{ {team} }} }}\n"
    )


_TEAMS = (
    _DECLS + "process Arm() { instantiated_processes { f instof Find(); p instof Place(); }"
    " internal_event_actions { f : p } }\n"
    "process Robot() { instantiated_processes { left instof Arm(); right instof Arm(); eye instof Watch(); }"
    " internal_event_actions { left , right , eye } properties { runs forever; } }\n"
    "process Team() { instantiated_processes { r1 instof Robot(); r2 instof Robot(); }"
    " internal_event_actions { r1 , r2 } }\n"
    "process main() { instantiated_processes { red instof Team(); blue instof Team(); }"
    " internal_event_actions { red , blue } }\n"
)


def _same_as_flat(text: str) -> VerifyReport:
    return same_as_flat(
        load(text),
        lambda r: (
            r.check in (CheckName.DEADLOCK, CheckName.CONCURRENT_USE)
            or (r.check is CheckName.RESOURCE_CONFLICT and not r.overlaps_total)
        ),
    )


@pytest.mark.parametrize(("k", "n", "timeout"), [(2, 2, False), (2, 2, True), (3, 1, True)])
def test_a_fleet_of_robots_with_branches_is_decided_leaf_by_leaf(k: int, n: int, timeout: bool) -> None:
    comp = _same_as_flat(fleet(k, n, timeout))
    info = comp.engines["main"].compositional
    # every branch of every robot is an operand; all of them one shape: one exploration
    assert info["operands"] == k * n + timeout
    assert info["distinct"] == 1 + timeout


def test_nested_teams_are_followed_down_to_the_arms() -> None:
    model = load(_TEAMS)
    dec = decompose(model, "main")
    assert isinstance(dec, Decomposition)
    # team -> robots -> (left arm, right arm, eye): 2 * 2 * 3 leaves, 2 shapes (an arm, an eye)
    assert len(dec.operands) == 12
    assert dec.operands[0].nest == ("main.red", "main.red.r1")
    assert len({op.shape for op in dec.operands}) == 2
    comp = _same_as_flat(_TEAMS)
    assert comp.engines["main"].compositional["distinct"] == 2
    # the eyes run for ever, declared on Robot, a nest group: intended
    (nt,) = [r for r in comp.all_results if r.check is CheckName.NON_TERMINATION]
    assert nt.status is Status.WARN and nt.intended


def test_the_end_of_a_nest_group_comes_with_its_last_leaf() -> None:
    """A witness that ends every branch of a robot shows the robot's end once, after the last."""
    text = fleet(2, 2, timeout=True).replace("timeout instof T()", "timeout instof Watch()")
    comp = _same_as_flat(text)
    (never,) = [
        r for r in comp.all_results if r.check is CheckName.PREEMPTION and r.subject.startswith("main:")
    ]
    # the watch never wins: the witness is a run on which both robots end
    assert never.status is Status.WARN and "never wins" in never.message
    for robot in ("main.robot1", "main.robot2"):
        ends = [i for i, lab in enumerate(never.trace) if lab in (f"done({robot})", f"fail({robot})")]
        last_branch = max(
            i for i, lab in enumerate(never.trace) if lab.startswith(("done", "fail")) and f"({robot}." in lab
        )
        assert len(ends) == 1 and ends[0] > last_branch


def test_a_group_whose_parts_interact_is_one_operand() -> None:
    text = (
        _DECLS + "process Robot() { instantiated_processes { a instof T(); b instof T(); }"
        " internal_event_actions { a , (b ; a) } }\n"
        "process main() { instantiated_processes { r1 instof Robot(); r2 instof Robot(); }"
        " internal_event_actions { r1 , r2 } }\n"
    )
    model = load(text)
    dec = decompose(model, "main")
    assert isinstance(dec, Decomposition)
    assert [op.children for op in dec.operands] == [("main.r1",), ("main.r2",)]
    (one,) = interacting_clusters(model, "main.r1")
    assert one.operands == (0, 1) and "occurs in operands 1 and 2" in one.reasons[0]
    assert [c.operands for c in interacting_clusters(model, "main")] == [(0,), (1,)]
    _same_as_flat(text)
