"""The explorer's compact transition table stands for the tuple of ``Transition`` objects.

:class:`semantics.lts_table.TransitionTable` keeps transitions as integer arrays and makes
objects on demand; everything that reads an LTS must see the same transitions as through
the tuple the reference explorer builds: indexing, slices, iteration, equality and
hashing, and the graph views derived from it (:attr:`semantics.lts.Lts.out`,
:attr:`~semantics.lts.Lts.into`, the label numbers and enabled ``done`` events of
:mod:`dcaverify.graph.analysis`).
"""

from __future__ import annotations

import dataclasses

import pytest

from benchmarks.bench_explore import tidy_up_spec
from dcaverify.graph.analysis import Analysis
from semantics.explore import explore
from semantics.explore_ref import explore_reference
from semantics.frontend import load_text
from semantics.lts import Label, LabelKind, Lts, Transition
from semantics.lts_table import TransitionTable


def _pair(n: int, max_states: int = 1_000_000) -> tuple[Lts, Lts]:
    model = load_text(tidy_up_spec(n)).model
    assert model is not None
    return explore(model, max_states=max_states), explore_reference(model, max_states=max_states)


def test_the_table_reads_as_the_tuple_of_transitions() -> None:
    fast, ref = _pair(3)
    table, objects = fast.transitions, ref.transitions
    assert isinstance(table, TransitionTable) and isinstance(objects, tuple)
    assert len(table) == len(objects) > 100
    for i in (0, 1, len(objects) // 2, len(objects) - 1, -1, -len(objects)):
        assert table[i] == objects[i]
    assert table[3:40:7] == objects[3:40:7]
    assert tuple(table) == objects
    assert table == objects and objects == table and list(objects) == table
    assert hash(table) == hash(objects)
    assert dataclasses.replace(fast, transitions=objects) == fast == ref


def test_a_table_made_of_objects_equals_the_explorers_whatever_its_label_numbers() -> None:
    fast, ref = _pair(2)
    made = TransitionTable.of(reversed(ref.transitions))
    assert made != fast.transitions  # another order is another sequence
    again = TransitionTable.of(ref.transitions)
    assert again == fast.transitions and fast.transitions == again
    assert TransitionTable.of(again) is again
    # The same transitions with the labels numbered the other way round.
    renumbered = TransitionTable()
    for lab in reversed(again.labels):
        renumbered.label_id(lab)
    for t in ref.transitions:
        renumbered.src.append(t.src)
        renumbered.dst.append(t.dst)
        renumbered.label.append(renumbered.label_id(t.label))
        renumbered.pos.append(-1 if t.pos is None else t.pos)
        renumbered.world.append(t.world)
    assert renumbered.label != again.label
    assert renumbered == again == fast.transitions and tuple(renumbered) == ref.transitions


def test_one_different_transition_makes_the_tables_differ() -> None:
    _fast, ref = _pair(2)
    objects = list(ref.transitions)
    t = objects[5]
    for changed in (
        dataclasses.replace(t, dst=t.dst + 1),
        dataclasses.replace(t, pos=None if t.pos is not None else 0),
        dataclasses.replace(t, world=not t.world),
        dataclasses.replace(t, label=Label(LabelKind.TAU)),
    ):
        other = TransitionTable.of([*objects[:5], changed, *objects[6:]])
        assert other != TransitionTable.of(objects)
        assert other != tuple(objects)
        assert other[5] == changed


def test_the_graph_views_are_those_of_the_objects() -> None:
    fast, ref = _pair(3)
    n = fast.n_states
    out: list[list[int]] = [[] for _ in range(n)]
    into: list[list[int]] = [[] for _ in range(n)]
    for i, t in enumerate(ref.transitions):
        out[t.src].append(i)
        into[t.dst].append(i)
    assert fast.out == tuple(map(tuple, out)) == ref.out
    assert fast.into == tuple(map(tuple, into)) == ref.into
    a, b = Analysis(fast), Analysis(ref)
    assert a.label_ids == b.label_ids
    index, ids = a.label_ids
    assert [list(index)[k] for k in ids] == [t.label for t in ref.transitions]
    done: list[set[Label]] = [set() for _ in range(n)]
    for t in ref.transitions:
        if t.world and t.label.kind is LabelKind.DONE:
            done[t.src].add(t.label)
    assert a.enabled_done == tuple(map(frozenset, done)) == b.enabled_done


@pytest.mark.parametrize("limit", [1, 40, 300])
def test_a_partial_lts_keeps_only_the_transitions_made(limit: int) -> None:
    # At a state limit the explorer has numbered the labels of events it never expanded;
    # they are in the table's label list but in no transition.
    fast, ref = _pair(4, max_states=limit)
    assert not fast.complete
    assert fast.transitions == ref.transitions and fast.table == ref.table
    used = {t.label for t in ref.transitions}
    assert {fast.table.labels[k] for k in set(fast.table.label)} == used
    assert all(isinstance(t, Transition) for t in fast.transitions)


def test_indexing_one_by_one_ends_in_the_whole_tuple() -> None:
    fast, ref = _pair(3)
    table = fast.transitions
    assert isinstance(table, TransitionTable)
    n = len(table)
    for i in range(n):  # every transition, one at a time: the same objects' values throughout
        assert table[i] == ref.transitions[i]
    assert table[n - 1] is table[n - 1]  # by now they come from the one tuple, kept
    assert tuple(table) == ref.transitions
