"""Non-termination of a root ``P :; Q`` and of a root ``:`` whose part can end ✗ before parts
that never end, decided part by part (docs/compositional.md, "Non-termination of a root `:`
and `:;`"): both forms, intended or not, the flat engine's verdicts; every witness a flat
run (a lasso closes; its last state doomed iff the finding says the root can never end),
the component through both parts of a ``:;`` with the flat engine's stem; and deliberate
bugs in the fates — the loop's component left out, P's restart taken to be able to end
whatever P's ✗ ends, the ✗-doomed states of a `:` part read as "cannot end" — caught by
the same comparison."""

from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings

from dcaverify.compose import engine, loop
from dcaverify.compose.context import Ctx
from dcaverify.compose.fate import ROOT, Fate
from dcaverify.verdict import CheckName, CheckResult
from dcaverify.verify import Engine, run_checks
from tests.compose.compose_support import LOOP_SHAPES, specs
from tests.compose.test_compose_loop import LOOP_TERMS
from tests.compose.test_compose_watchdog import caught_in, compare, watchdog
from tests.verifier.verifier_support import load

_TERMS = (
    *LOOP_TERMS,
    "init : (BR) : cleanup",
    "(timeout # (BR)) : cleanup",
    # `timeout` may end ✗, `init` (M) need not end: a quiescent state that can only end ✓
    "(timeout , init) : cleanup",
)
_LOOP_DECLS = "controller Fails() { runs forever; may fail; }\ncontroller Stays() { runs forever; }\n"


def _texts() -> list[str]:
    """The watchdog terms with each kind of part: P ending ✗ or not, Q ending or not, a `:`
    part that can end ✗ before one that never ends, `runs forever` on the root or not."""
    out = []
    for term in _TERMS:
        for timeout in ("T", "TF", "R"):
            for init in ("T", "F", "M"):
                for cleanup in ("T", "Stays"):
                    out.append(_LOOP_DECLS + watchdog(2, term, timeout, init=init, cleanup=cleanup))
    return out


def _declared(text: str) -> str:
    return text.replace(
        "internal_event_actions {", "properties { runs forever; } internal_event_actions {", 1
    )


def _nonterm(text: str, eng: Engine) -> list[CheckResult]:
    rep = run_checks(load(text), engine=eng)
    return [r for r in rep.all_results if r.check is CheckName.NON_TERMINATION]


@pytest.mark.timeout(300)
def test_loops_and_conditional_sequences_get_the_flat_non_termination_verdicts() -> None:
    kinds: set[tuple[str, bool, bool]] = set()
    for text in _texts():
        for t in (text, _declared(text)):
            assert compare(t), t
            info = run_checks(load(t), engine=Engine.COMPOSITIONAL).engines["main"]
            assert info.decided_by["non-termination"] == "compositional", info.note
            kinds.update(
                (r.status.value, r.intended, "can never end" in r.message) for r in _nonterm(t, Engine.FLAT)
            )
    # both forms, intended and not, occur among these specs
    assert {
        ("fail", False, True),
        ("fail", False, False),
        ("warn", True, True),
        ("warn", True, False),
    } <= kinds


def test_the_component_through_both_parts_has_the_flat_stem_and_message() -> None:
    # `init` ends ✓ only: the root can never end, and every run cycles through both parts;
    # where P loops on its own (an inner `:;`), the shortest cycle through P's start stays in P
    for text, intended in (
        (watchdog(2, "init :; (BR)"), False),
        (_declared(watchdog(2, "init :; (BR)")), True),
        (watchdog(1, "((init :; timeout) # cleanup) :; (BR)"), False),
        (watchdog(1, "(init , (timeout :; cleanup)) :; (BR)"), False),
    ):
        (flat,) = _nonterm(text, Engine.FLAT)
        (mine,) = _nonterm(text, Engine.COMPOSITIONAL)
        assert (mine.status, mine.intended, mine.message) == (flat.status, flat.intended, flat.message)
        assert mine.cycle_start == flat.cycle_start and len(mine.trace) == len(flat.trace)
        assert mine.intended is intended


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs((*LOOP_SHAPES, "cond", "cond-dis")))
@pytest.mark.timeout(600)
def test_random_loop_and_conditional_specs_get_the_flat_non_termination_verdicts(text: str) -> None:
    compare(text)


def _no_component(ctxs: list[Ctx]) -> list[CheckResult]:
    return []


def _restart_always_ends(ctxs: list[Ctx]) -> list[Fate]:
    return [replace(f, ok_ends=f.ok_loops, fail_ends=True) for f in _real_fates(ctxs)]


def _cond_as_can_end(dec: object, ctxs: list[Ctx]) -> list[Fate]:
    # a `:` part's ✓ end taken to leave the root able to end: its ✗-doomed states missed
    return [ROOT for _ in ctxs]


_real_fates = loop.loop_fates


@pytest.mark.parametrize(
    "bug",
    [
        (engine, "through_both", _no_component),
        (engine, "loop_fates", _restart_always_ends),
        (engine, "_cond_fates", _cond_as_can_end),
    ],
    ids=["no loop component", "restart always ends", "`:` part can end"],
)
@pytest.mark.timeout(300)
def test_a_deliberate_bug_in_the_fates_is_caught(
    bug: tuple[object, str, object], monkeypatch: pytest.MonkeyPatch
) -> None:
    texts = _texts()
    assert all(compare(t) for t in texts)  # the comparison passes without the bug
    module, name, fake = bug
    monkeypatch.setattr(module, name, fake)
    assert caught_in(texts), f"the bug {name} went unnoticed"
