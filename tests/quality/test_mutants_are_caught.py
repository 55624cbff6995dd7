"""Quality tests, in hypothesis's sense: the random cross-checks find real bugs.

Each deliberate mutation of the explorer (``tests/quality/mutants.py``) must make the
random reference cross-check fail — the very property the suite runs
(``explore_agrees_with_the_reference``), on the shared strategy, with a fixed seed and a
bounded number of examples — while the same run passes on the unmutated explorer.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, Phase, given, seed, settings

from tests.quality.mutants import MUTANTS, mutated
from tests.reference.test_reference_vs_explore import explore_agrees_with_the_reference
from tests.support.strategies import GeneratedSpec, specs

SEED = 20261219
EXAMPLES = 300  # each mutant is caught by at least 10 of these (see the test below)


def failing_examples(prop: Callable[[GeneratedSpec], None]) -> list[str]:
    """Run ``prop`` on the fixed sample of random specs; the texts of the specs it fails on."""
    failed: list[str] = []

    @seed(SEED)
    @settings(
        max_examples=EXAMPLES,
        database=None,
        deadline=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(specs())
    def check(spec: GeneratedSpec) -> None:
        try:
            prop(spec)
        except AssertionError:
            failed.append(spec.text)

    check()
    return failed


def test_the_cross_check_passes_on_the_explorer_as_it_is() -> None:
    assert failing_examples(explore_agrees_with_the_reference) == []


@pytest.mark.parametrize("mutant", sorted(MUTANTS))
def test_the_random_cross_check_catches_the_mutant(mutant: str) -> None:
    with mutated(mutant):
        failed = failing_examples(explore_agrees_with_the_reference)
    # A margin, so that a small change of the strategy does not lose the mutant.
    assert len(failed) >= 10, f"{mutant}: caught by only {len(failed)} of {EXAMPLES} specs"


def test_a_mutant_is_undone_after_its_block() -> None:
    from semantics import rules

    before = {name: getattr(rules.Reactor, method) for name, (method, _f) in MUTANTS.items()}
    for name in MUTANTS:
        with mutated(name):
            assert getattr(rules.Reactor, MUTANTS[name][0]) is MUTANTS[name][1]
    assert {name: getattr(rules.Reactor, m) for name, (m, _f) in MUTANTS.items()} == before
