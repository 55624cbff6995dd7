"""`P :; Q` at the root decided part by part (docs/compositional.md, "`:;` at the root"):
deadlock, concurrent use, resource conflict, dead code and preemption are the union over
the two parts, with round one's witnesses (a witness of Q's decision going on into P's
restart); non-termination from the parts' fates and the component through both
(test_compose_loop_nonterm.py has its own tests). Every verdict the flat engine's, every
witness a flat run as short; two deliberate bugs — the loop taken
for a `:` (Q's end ending the root), and P's ✗ end taken to go on into Q — are caught."""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings

from dcaverify import verify
from dcaverify.compose.structure import Decomposition, NotDecomposable, decompose
from dcaverify.verdict import CheckName
from dcaverify.verify import Engine, run_checks
from semantics.model import Model
from tests.compose.compose_support import LOOP_SHAPES, specs
from tests.compose.test_compose_watchdog import caught_in, compare, watchdog
from tests.verifier.verifier_support import load

LOOP_TERMS = (
    "init :; (BR)",
    "(BR) :; cleanup",
    "init :; (timeout # (BR))",
    "(timeout # (BR)) :; cleanup",
    "(init , cleanup) :; (BR)",
)


@pytest.mark.parametrize("term", LOOP_TERMS)
@pytest.mark.parametrize("timeout", ["T", "TF", "R", "N"])
@pytest.mark.parametrize("init", ["T", "F", "M"])
def test_a_loop_at_the_root_is_decided_part_by_part(term: str, timeout: str, init: str) -> None:
    text = watchdog(2, term, timeout, init=init)
    dec = decompose(load(text), "main")
    assert isinstance(dec, Decomposition) and dec.loop and len(dec.phases) == 2
    assert compare(text)
    info = run_checks(load(text), engine=Engine.COMPOSITIONAL).engines["main"]
    assert set(info.decided_by.values()) == {"compositional"}, info.note


def test_a_loop_whose_first_part_never_ends_well_never_starts_the_second() -> None:
    # `init` may only fail: the root ends ✗ with it, the branches never start
    text = watchdog(1, "init :; (BR)").replace("init instof T();", "init instof Fails();")
    text = "controller Fails() { runs forever; may fail; }\n" + text
    assert compare(text)
    rep = run_checks(load(text), engine=Engine.COMPOSITIONAL)
    dead = {r.subject for r in rep.all_results if r.check is CheckName.DEAD_CODE}
    assert {"main.find1", "main.place1"} <= dead


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs(LOOP_SHAPES))
@pytest.mark.timeout(600)
def test_random_loop_specs_get_the_flat_engines_verdicts(text: str) -> None:
    compare(text)


def _as(**changes: bool) -> object:
    real = decompose

    def fake(model: Model, root: str, nested_dis: bool = False) -> Decomposition | NotDecomposable:
        got = real(model, root, nested_dis)
        return replace(got, **changes) if isinstance(got, Decomposition) and got.loop else got

    return fake


@pytest.mark.parametrize(
    "bug",
    [
        {"loop": False},  # the loop taken for a `:`: Q's end ends the root
        {"cond": False},  # P's ✗ end taken to go on into Q, as in a `;`
    ],
    ids=["loop as `:`", "✗ goes on"],
)
def test_a_deliberate_bug_in_the_loop_logic_is_caught(
    bug: dict[str, bool], monkeypatch: pytest.MonkeyPatch
) -> None:
    texts = [watchdog(2, t, to, init=i) for t in LOOP_TERMS for to in ("T", "TF") for i in ("T", "F")]
    texts.append(
        "controller Fails() { runs forever; may fail; }\n"
        + watchdog(1, "init :; (BR)").replace("T();", "Fails();", 1)
    )
    assert all(compare(t) for t in texts)  # the comparison passes without the bug
    monkeypatch.setattr(verify, "decompose", _as(**bug))
    assert caught_in(texts), f"the bug {bug} went unnoticed"
