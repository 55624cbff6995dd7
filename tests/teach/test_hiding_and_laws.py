"""Hiding, renaming and views: the README's table of algebraic laws, reproduced from the
command line (``dca equiv --view`` / ``--hide``), and the label maps themselves."""

from __future__ import annotations

import pytest

from dcaverify.abstraction import LabelMap, LabelMapError, View, view
from dcaverify.bisim.generic import TAU
from dcaverify.equiv import Behaviours, load
from dcaverify.minimise import Equivalence, equivalent
from tests.laws.law_support import Behaviour, lts_of
from tests.laws.law_support import view as law_view
from tests.teach.teach_helpers import dca


def test_label_maps_hide_then_rename_with_globs() -> None:
    m = LabelMap.parse(["start(*),stop(b)"], ["done(*)=end(*)", "fail(a)=oops"])
    assert m("start(main.x)") == TAU and m("stop(b)") == TAU and m("stop(a)") == "stop(a)"
    assert m("done(a.b)") == "end(a.b)" and m("fail(a)") == "oops" and m(TAU) == TAU
    assert m.unused(frozenset({"start(a)", "done(a)"})) == ["stop(b)", "fail(a)=oops"]
    for bad in ("nothing", "=x", "done(a)=", "done(a)=end(*)"):
        with pytest.raises(LabelMapError):
            LabelMap.parse([], [bad])


# (lhs, rhs, behaviours, {view: holds}) — the README's rows, on inline terms.
ROWS = [
    ("(a , b) , c", "a , (b , c)", [], {"exact": True, "unordered": True, "events": True}),
    ("a , b", "b , a", [], {"exact": False, "unordered": True, "events": True}),
    ("a # b", "b # a", [], {"exact": False, "unordered": True, "events": True}),
    ("(a # b) # c", "a # (b # c)", [], {"exact": False, "unordered": True, "events": True}),
    ("a ; b", "a : b", ["--may-fail", "a"], {"exact": False, "unordered": False, "events": False}),
    ("a ; b", "a : b", [], {"exact": True, "unordered": True, "events": True}),
]


@pytest.mark.parametrize(("lhs", "rhs", "beh", "expect"), ROWS)
def test_the_readme_law_table_from_the_command_line(
    lhs: str, rhs: str, beh: list[str], expect: dict[str, bool]
) -> None:
    for v, holds in expect.items():
        code, out, err = dca("equiv", lhs, rhs, "--view", v, *beh)
        assert (code, err) == (0 if holds else 1, ""), (v, out)


def test_hiding_the_start_order_makes_comma_commute() -> None:
    assert dca("equiv", "a , b", "b , a")[0] == 1
    code, out, _ = dca("equiv", "a , b", "b , a", "--hide", "start(*)")
    assert (code, out) == (0, "equivalent (branching bisimulation)\n")
    # Strong bisimulation still sees the hidden steps as tau and their number.
    assert dca("equiv", "a , b", "b , a", "--hide", "start(*)", "-e", "strong")[0] == 0


def test_renaming_makes_different_names_equal() -> None:
    assert dca("equiv", "a ; b", "a ; c")[0] == 1
    both = ("--rename", "start(c)=start(b)", "--rename", "done(c)=done(b)")
    assert dca("equiv", "a ; b", "a ; c", *both)[0] == 0
    assert dca("equiv", "a ; b", "a ; c", "--rename", "*(c)=*(b)")[0] == 0


def _relative(label: str) -> str:
    """The law tests' label with paths relative to the root, the set in our order."""
    head, sep, rest = label.replace("main.", "").partition(" / ")
    if not sep:
        return head
    loop = rest.startswith("loop ")
    items = sorted(x for x in rest.removeprefix("loop ").strip("{}").split(", ") if x)
    return f"{head} / {'loop ' if loop else ''}{{{', '.join(items)}}}"


def test_the_views_agree_with_the_law_tests_own() -> None:
    beh = {"a": Behaviour("terminates", True), "b": Behaviour("may terminate")}
    ours = load("a # b", "A", Behaviours(may_fail=frozenset({"a"}), may_terminate=frozenset({"b"})), 10_000)
    assert ours.lts is not None
    theirs = lts_of("(a # b)", beh)
    for name in ("events", "unordered"):
        mine = view(ours.lts, View.parse(name), ours.name).lts
        # Labels differ only in paths (ours relative to the root): compare modulo strong bisimulation
        # after writing theirs the same way.
        other = law_view(theirs, name).relabel(_relative)
        assert equivalent(mine, other, Equivalence.STRONG).equivalent, name


def test_an_aut_file_has_only_the_exact_view(tmp_path) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "x.aut"
    f.write_text('des (0, 1, 2)\n(0,"done(a)",1)\n')
    code, _, err = dca("equiv", str(f), "a", "--view", "events")
    assert code == 2 and "needs a spec or a term" in err
    assert dca("equiv", str(f), str(f), "--hide", "done(*)")[0] == 0


def test_an_unused_pattern_is_warned_about() -> None:
    code, _, err = dca("equiv", "a", "a", "--hide", "strat(*)")
    assert code == 0 and "warning: 'strat(*)' matches no label" in err
