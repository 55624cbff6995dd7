"""SPIN against the verifier: the deadlock verdict on ≥ 200 random specs (issue 3).

Each spec (``tests/support/strategies.specs``, drawn with fixed seeds so the list is the
same on every run) goes through the front end and :func:`semantics.explore.explore`;
:mod:`dcaverify.checks.deadlock` gives our verdict. Its Promela export goes through SPIN.
For every spec:

* SPIN finds an invalid end state exactly when ``check_deadlock`` fails;
* SPIN's errors (``pan -c0``) are exactly our deadlocked states, one each;
* SPIN stores exactly ``1 + stable configurations + deadlocks`` states (the idle initial
  state, each stable configuration once, each deadlock once more at its ``false``), so
  the two implementations reach the same configurations, not just the same verdict;
* SPIN's error trail, replayed as §3 labels, is a path of our LTS that ends in one of
  our deadlocks (so the order of labels inside reactions agrees too).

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

from dcaverify.checks.deadlock import check_deadlock, deadlock_states
from dcaverify.promela import export
from dcaverify.spin import SpinResult, run_spin
from dcaverify.verdict import Status
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.lts import Lts
from semantics.model import Model
from tests.support.strategies import GeneratedSpec, specs

SEEDS = (20261212, 7, 1789, 42)
PER_SEED = 80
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
    @given(specs())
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


def _model(text: str) -> Model:
    res = load_text(text)
    assert res.ok and res.model is not None, f"generated spec does not elaborate:\n{text}\n{res.diagnostics}"
    return res.model


def _walk(lts: Lts, labels: list[str]) -> int | None:
    """Follow ``labels`` from the initial state (the LTS is deterministic per label); the end state."""
    cur = lts.initial
    for lab in labels:
        nxt = [lts.transitions[t].dst for t in lts.out[cur] if str(lts.transitions[t].label) == lab]
        if len(nxt) != 1:
            return None
        cur = nxt[0]
    return cur


def compare(text: str, spin: SpinResult, model: Model, lts: Lts) -> list[str]:
    """Every disagreement between SPIN and us on one spec (empty: they agree)."""
    problems: list[str] = []
    dead = deadlock_states(model, lts)
    verdict = any(r.status is Status.FAIL for r in check_deadlock(model, lts))
    if verdict != bool(dead):
        problems.append(f"check_deadlock says {verdict} but deadlock_states finds {len(dead)}")
    if not spin.complete or spin.assertion_violated:
        problems.append(f"SPIN did not finish cleanly (stopped: {spin.stopped})")
    if spin.invalid_end_state != verdict:
        problems.append(f"SPIN invalid end state: {spin.invalid_end_state}, our deadlock verdict: {verdict}")
    if spin.errors != len(dead):
        problems.append(f"SPIN errors {spin.errors} != our deadlocked states {len(dead)}")
    stable = sum(1 for s in lts.states if s.stable)
    if spin.states_stored != 1 + stable + len(dead):
        problems.append(
            f"SPIN stored {spin.states_stored} states; expected 1 + {stable} stable + {len(dead)} deadlocks"
        )
    if dead:
        if spin.trail is None:
            problems.append("SPIN reported an error but gave no trail")
        else:
            end = _walk(lts, spin.trail)
            if end is None:
                problems.append(f"SPIN's trail is not a trace of our LTS: {spin.trail}")
            elif end not in dead:
                problems.append(f"SPIN's trail ends in state {end}, not one of our deadlocks: {spin.trail}")
    return [f"{p}\n--- spec:\n{text}" for p in problems]


@pytest.mark.slow
def test_spin_agrees_on_random_specs() -> None:
    cases = random_specs()
    assert len(cases) >= MIN_SPECS, f"only {len(cases)} distinct specs drawn"
    prepared = []
    for spec in cases:
        model = _model(spec.text)
        lts = explore(model, max_states=200_000)
        assert lts.complete
        prepared.append((spec.text, model, lts, export(model).text))

    workers = max(2, min(4, os.cpu_count() or 2))
    with tempfile.TemporaryDirectory(prefix="dca-spin-xcheck-") as tmp:
        dirs: queue.Queue[Path] = queue.Queue()
        for i in range(workers):
            dirs.put(Path(tmp) / f"w{i}")

        def one(promela: str) -> SpinResult:
            wd = dirs.get()
            try:
                return run_spin(promela, workdir=wd, max_errors=0, timeout_s=120)
            finally:
                dirs.put(wd)

        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(one, [p[3] for p in prepared]))

    problems: list[str] = []
    with_deadlock = 0
    for (text, model, lts, _), spin in zip(prepared, results, strict=True):
        problems += compare(text, spin, model, lts)
        with_deadlock += spin.invalid_end_state
    assert not problems, f"{len(problems)} disagreements, first ones:\n\n" + "\n\n".join(problems[:5])
    # The sample exercises both verdicts, not only one of them.
    assert 10 <= with_deadlock <= len(prepared) - 10, f"{with_deadlock} of {len(prepared)} deadlock"
