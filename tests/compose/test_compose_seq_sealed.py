"""Where a part of a root ``;``, ``:`` or ``:;`` says the root's fate was sealed
(docs/compositional.md, "Non-termination of a root `:` and `:;`"): a part whose own start is
doomed names the step of its witness's prefix — the end runs of the parts before it — after
which the root can no longer end, as the flat check does ("after step N of the witness",
or "on any run" when even the first state is doomed): under ``:`` an earlier part could
still end ✗ (which ends the root) until some step of its ✓-end run, or a ``#`` part's
decision was still open. Hand cases with the flat engine's exact message, a differential
test over the strategy's root-sequence specs, and the old answer ("on any run" whenever the
part's start is doomed) caught by the hand cases."""

from __future__ import annotations

import re

import pytest
from hypothesis import HealthCheck, given, settings

from dcaverify.compose import nonterm
from dcaverify.compose.context import Ctx
from dcaverify.compose.nonterm_parts import Tables
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult
from dcaverify.verify import Engine, VerifyReport, run_checks
from tests.compose.compose_support import WATCHDOG_SHAPES, specs
from tests.verifier.verifier_support import load, replay

_DECLS = (
    "controller T() { terminates; }\ncontroller TF() { terminates; may fail; }\n"
    "controller R() { runs forever; }\ncontroller M() { may terminate; }\n"
    "process G() { instantiated_processes { f instof TF(); w instof T(); }"
    " internal_event_actions { f # w } }\n"
)

#: the root-sequence shapes of the strategy (a `;`, `:` or `:;` at the root, `#` parts too)
_SEQ_SHAPES = ("seq", "cond", "rec", *WATCHDOG_SHAPES, "rec-dis")
_NT = frozenset({CheckName.NON_TERMINATION})
_STEP = re.compile(r"on any run|after step (\d+) of the witness")


def _spec(insts: dict[str, str], term: str) -> str:
    body = " ".join(f"{n} instof {t}();" for n, t in insts.items())
    return _DECLS + (
        f"process main() {{ instantiated_processes {{ {body} }} internal_event_actions {{ {term} }} }}\n"
    )


# (instances, root term, the step the flat check names: 0 for "on any run"); `r` runs for
# ever, so the last part's start is doomed in every case
_CASES = [
    # `a` may fail (which ends the root) until its ✓ end: start(main), start(a), done(a)
    ({"a": "TF", "r": "R"}, "a : r", 3),
    # sealed in the second part's ✓-end run, the first part's run before it
    ({"a": "TF", "b": "TF", "r": "R"}, "a : b : r", 5),
    # `b` cannot fail: sealed in the first part, whose later part's start is doomed too
    ({"a": "TF", "b": "T", "r": "R"}, "a : b : r", 3),
    # the operand that can fail ends second: sealed at the part's last step
    ({"a": "T", "f": "TF", "r": "R"}, "(a , f) : r", 5),
    # ... or first: once `f` ended ✓ the part can only end ✓
    ({"f": "TF", "a": "T", "r": "R"}, "(f , a) : r", 4),
    # a `#` part's decision still open until `f` wins it ✓ (then `w` is stopped)
    ({"f": "TF", "w": "T", "r": "R"}, "(f # w) : r", 4),
    # a nested `#` group (`g` runs `f # w`) decided by `f`'s ✓ end
    ({"g": "G", "a": "T", "r": "R"}, "(g , a) : r", 6),
    # a part that may terminate between them: sealed before it starts
    ({"a": "T", "f": "TF", "m": "M", "r": "R"}, "(a , f) : m : r", 5),
    # `P :; Q`: only a ✗ end of P ends the root, and Q never ends
    ({"p": "TF", "r": "R"}, "p :; r", 3),
    ({"f": "TF", "w": "T", "r": "R"}, "(f # w) :; r", 4),
    # `;`: every end of `a` starts `r`, so even the first state is doomed
    ({"a": "TF", "r": "R"}, "a ; r", 0),
]


def _nonterm(rep: VerifyReport) -> dict[tuple[str, str, bool, bool], CheckResult]:
    """The non-termination results by subject, status, intended-ness and form."""
    return {
        (r.subject, r.status.value, r.intended, "can never end" in r.message): r
        for r in rep.all_results
        if r.check is CheckName.NON_TERMINATION
    }


def _step(message: str) -> int | None:
    """The step a "can never end" message names (0: on any run); ``None``: it names none."""
    m = _STEP.search(message)
    return None if m is None else int(m.group(1) or 0)


def _both(text: str) -> tuple[VerifyReport, VerifyReport]:
    model = load(text)
    flat = run_checks(model, engine=Engine.FLAT, only=_NT)
    comp = run_checks(model, engine=Engine.COMPOSITIONAL, only=_NT)
    return flat, comp


@pytest.mark.parametrize(("insts", "term", "step"), _CASES, ids=[f"{t} [{s}]" for _i, t, s in _CASES])
def test_a_part_whose_start_is_doomed_names_the_flat_step_in_its_prefix(
    insts: dict[str, str], term: str, step: int
) -> None:
    flat, comp = _both(_spec(insts, term))
    assert comp.engines["main"].decided_by["non-termination"] == "compositional", comp.engines["main"].note
    mine, theirs = _nonterm(comp), _nonterm(flat)
    assert mine.keys() == theirs.keys()
    sealed = [r for key, r in theirs.items() if key[3]]
    assert sealed, "the root can never end"
    for key, r in mine.items():
        assert r.message == theirs[key].message
        assert r.trace == theirs[key].trace
    assert {_step(r.message) for r in sealed} == {step}


def _check_against_flat(text: str) -> None:
    """The compositional non-termination messages are the flat ones: exactly where the two
    witnesses are one run; where the compositional witness is another run as short, the
    same words, naming the step after which its own witness has entered the flat doomed
    states (the flat check's rule, judged on the flat LTS)."""
    flat, comp = _both(text)
    if not flat.complete:
        return
    lts = flat.ltss["main"]
    may_end = analysis(lts).may_end
    mine, theirs = _nonterm(comp), _nonterm(flat)
    assert mine.keys() == theirs.keys(), text
    for key, r in mine.items():
        ref = theirs[key]
        if r.trace == ref.trace:
            assert r.message == ref.message, text
            continue
        assert _STEP.sub("X", r.message) == _STEP.sub("X", ref.message), text
        if key[3]:
            states = replay(lts, r.trace)
            entered = next(i for i, s in enumerate(states) if s not in may_end)
            assert _step(r.message) == entered, text


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs(_SEQ_SHAPES))
@pytest.mark.timeout(600)
def test_random_root_sequence_specs_get_the_flat_non_termination_messages(text: str) -> None:
    _check_against_flat(text)


def test_the_old_answer_on_any_run_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    # the answer before the walk of the prefix: "on any run" whenever the part's start is doomed
    def anywhere(ctx: Ctx, cache: dict[int, Tables]) -> int:
        return 0

    monkeypatch.setattr(nonterm, "_sealed_before", anywhere)
    for insts, term, step in _CASES:
        flat, comp = _both(_spec(insts, term))
        mine, theirs = _nonterm(comp), _nonterm(flat)
        wrong = any(r.message != theirs[key].message for key, r in mine.items())
        # every case sealed in the prefix is caught; "on any run" is right for the `;` one
        assert wrong == (step != 0), term
