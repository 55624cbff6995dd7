"""SPIN against the verifier: the deadlock verdict on ≥ 200 random specs (issue 3).

Each spec (``tests/support/strategies.specs``: nested groups, exports across group
boundaries, connection sets owned by groups, concurrent use; drawn with fixed seeds so the
list is the same on every run) goes through the front end and :func:`semantics.explore.explore`;
:mod:`dcaverify.checks.deadlock` gives our verdict. Its Promela export goes through SPIN.
For every spec:

* SPIN finds an invalid end state exactly when ``check_deadlock`` fails;
* SPIN's errors (``pan -c0``) are exactly our deadlocked states, one each;
* SPIN stores exactly ``1 + stable configurations + deadlocks`` states (the idle initial
  state, each stable configuration once, each deadlock once more at its ``false``), so
  the two implementations reach the same configurations, not just the same verdict;
* SPIN's error trail, replayed as §3 labels, is a path of our LTS that ends in one of
  our deadlocks (so the order of labels inside reactions agrees too).

A spec with a reaction that never ends (a ``:;`` over groups that end at once) is a
divergence in our LTS and an assertion the export trips in SPIN: for those, SPIN runs to
its first error and both must say so (``spin_support.compare_divergent``).

SPIN runs in parallel batches over one reused directory per worker.
"""

from __future__ import annotations

import os
import queue
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, seed, settings

from dcaverify.promela import export
from dcaverify.spin import SpinResult, run_spin
from semantics.explore import explore
from tests.spin.spin_support import compare, compare_divergent, diverges, model_of
from tests.support.strategies import GeneratedSpec, specs

SEEDS = (20261212, 7, 1789, 42)
PER_SEED = 60
MIN_SPECS = 200


def _draw(seed_value: int, n: int) -> list[GeneratedSpec]:
    found: list[GeneratedSpec] = []

    @seed(seed_value)
    @settings(
        max_examples=n,
        database=None,
        phases=[Phase.generate],
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    # Terms of at most four leaves in `main` and two below: the Promela export writes a
    # group's term out once per occurrence, so deeper terms over repeated nested groups
    # give megabytes of Promela (and minutes of C compilation) for tiny LTSs.
    @given(specs(max_depth=2))
    def gather(spec: GeneratedSpec) -> None:
        found.append(spec)

    gather()
    return found


def random_specs() -> list[GeneratedSpec]:
    """The fixed list of distinct random specs of this test."""
    seen: dict[str, GeneratedSpec] = {}
    for s in SEEDS:
        for spec in _draw(s, PER_SEED):
            seen.setdefault(spec.text, spec)
    return list(seen.values())


@pytest.mark.slow
@pytest.mark.timeout(900)  # ~240 C compilations: several minutes on a loaded 2-core machine
def test_spin_agrees_on_random_specs() -> None:
    cases = random_specs()
    assert len(cases) >= MIN_SPECS, f"only {len(cases)} distinct specs drawn"
    prepared = []
    for spec in cases:
        model = model_of(spec.text)
        lts = explore(model, max_states=200_000)
        assert lts.complete
        prepared.append((spec.text, model, lts, export(model).text, diverges(lts)))

    workers = max(2, min(4, os.cpu_count() or 2))
    with tempfile.TemporaryDirectory(prefix="dca-spin-xcheck-") as tmp:
        dirs: queue.Queue[Path] = queue.Queue()
        for i in range(workers):
            dirs.put(Path(tmp) / f"w{i}")

        def one(case: tuple[str, bool]) -> SpinResult:
            promela, divergent = case
            wd = dirs.get()
            try:
                return run_spin(promela, workdir=wd, max_errors=1 if divergent else 0, timeout_s=120)
            finally:
                dirs.put(wd)

        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(one, [(p[3], p[4]) for p in prepared]))

    problems: list[str] = []
    with_deadlock = 0
    divergent = 0
    for (text, model, lts, _, diverging), spin in zip(prepared, results, strict=True):
        if diverging:
            problems += compare_divergent(text, spin)
            divergent += 1
            continue
        problems += compare(text, spin, model, lts)
        with_deadlock += spin.invalid_end_state
    assert not problems, f"{len(problems)} disagreements, first ones:\n\n" + "\n\n".join(problems[:5])
    # The sample exercises both verdicts, not only one of them.
    assert 10 <= with_deadlock <= len(prepared) - 10, f"{with_deadlock} of {len(prepared)} deadlock"
    assert divergent <= len(prepared) // 10, f"{divergent} of {len(prepared)} diverge"
