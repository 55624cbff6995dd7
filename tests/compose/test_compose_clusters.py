"""Operands that interact — a shared instance, a connection set between them — are explored
together as one operand, their ``,``, and only they: the others are still decided one at a
time (``dcaverify.compose.structure``, ``_merged``), wherever they stand in the term. Exact
verdicts against the flat engine, a linked pair beside 20 robots (the flat engine cannot
hold it), the case that stays flat (linked across the root's ``#``), and a planted bug."""

from __future__ import annotations

from unittest import mock

import pytest

from benchmarks.bench_scale import robots_spec
from dcaverify.compose import context
from dcaverify.compose.local import Component
from dcaverify.compose.structure import Decomposition, decompose
from dcaverify.verdict import CheckName, WitnessStep
from dcaverify.verify import Engine, run_checks
from tests.compose.test_compose_nested_dis import _found, compare
from tests.verifier.verifier_support import load

_DECLS = (
    "controller T() { terminates; }\ncontroller S() { outputs Out; runs forever; }\n"
    "controller N() { inputs In; terminates; needs In; }\ncontroller A() { terminates; uses arm; }\n"
)


def _main(term: str) -> str:
    return _DECLS + (
        "process main() { instantiated_processes { s instof S(); n instof N(); x instof A();"
        " y instof T(); z instof A(); } internal_connections(s, l) { s, Out -> n, In; }"
        f" internal_event_actions {{ {term} }} }}\n"
    )


@pytest.mark.parametrize(
    ("term", "operands"),
    [
        ("s[l] , n , x", 2),
        ("x , s[l] , n , y", 3),
        ("x , (s[l] , n) , y", 3),
        ("(x , s[l] , n) # y", 3),
        ("(x ; z) , (z ; y) , s[l] , n", 2),  # a shared instance, and a connection
    ],
)
def test_the_operands_that_interact_are_one_operand_and_the_others_stay_apart(
    term: str, operands: int
) -> None:
    _flat, comp = compare(_main(term))  # the flat engine's verdicts, every witness a flat run as near
    info = comp.engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}, info.note
    assert info.compositional["operands"] == operands


@pytest.mark.parametrize(
    "term", ["s[l] , x , n", "x , s[l] , y , n , z", "(x ; z) , s[l] , (z ; y) , n", "y # (s[l] , x , n)"]
)
def test_operands_that_interact_apart_from_each_other_are_one_operand_too(term: str) -> None:
    """The first chain starts ``x`` between ``s`` and ``n``: the head reads the cluster's
    first chain piece by piece, in the term's order (two clusters interleaved too: ``z``
    shared, ``s`` feeding ``n``)."""
    _flat, comp = compare(_main(term))
    assert set(comp.engines["main"].decided_by.values()) == {"compositional"}


def test_operands_that_interact_across_a_hash_stay_with_the_flat_engine() -> None:
    """``s`` on one side of the root's ``#``, ``n`` on the other: no operand of one side."""
    got = decompose(load(_main("(s[l] , x) # (n , y)")), "main")
    assert not isinstance(got, Decomposition)
    assert "both sides of the `#`" in got.reason and "links operands 1 and 3" in got.reason


@pytest.mark.timeout(120)
def test_a_linked_sensor_pair_beside_twenty_robots_is_decided_one_cluster_at_a_time() -> None:
    """``(eye[l] , hand) , robot1 , … , robot20``: the sensor feeds the needy controller, so
    those two are explored together; the robots (three branches each) one at a time; the
    flat engine could hold none of it."""
    robots = robots_spec(20, 3)
    head, main = robots[: robots.index("process main()")], robots[robots.index("process main()") :]
    main = main.replace(
        "instantiated_processes { ", "instantiated_processes { eye instof S(); hand instof N(); ", 1
    )
    link = " internal_connections(eye, l) { eye, Out -> hand, In; }\n"
    term = f"{link} internal_event_actions {{ (eye[l] , hand) , "
    main = main.replace(" internal_event_actions { ", term, 1)
    text = _DECLS + head + main
    rep = run_checks(load(text), engine=Engine.AUTO)
    info = rep.engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}, info.note
    assert info.compositional["operands"] == 1 + 20 * 3
    assert _found(rep, CheckName.DEADLOCK) == [("pass", "main")]  # the sensor feeds `hand`
    assert _found(rep, CheckName.NON_TERMINATION) == [("fail", "main")]  # the sensor runs for ever


def test_a_cluster_whose_first_chain_is_not_read_piece_by_piece_is_caught() -> None:
    """The cluster's first chain put in the head in one piece: ``x`` starts after ``n`` there,
    between them in the flat runs."""
    text = _main("s[l] , x , n")
    compare(text)
    real = context._pieces

    def whole(dec: Decomposition, comps: list[Component], w: int) -> dict[int, list[list[WitnessStep]]]:
        got = real(dec, comps, w)
        return {k: [[st for p in ps for st in p], *([] for _ in ps[1:])] for k, ps in got.items()}

    with (
        mock.patch.object(context, "_pieces", whole),
        pytest.raises(AssertionError, match="cannot be replayed"),
    ):
        compare(text)
