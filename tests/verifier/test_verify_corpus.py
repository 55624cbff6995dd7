"""The golden corpus of the verifier: ``tests/corpus/verify/*.dca`` with the verdicts and
witness traces expected of them in ``*.expected.json``.

Regenerate after an intended change with ``DCA_UPDATE_GOLDEN=1 pytest tests/verifier``, and
read the diff. Every witness is also replayed on the LTS, and what it shows is checked
(a deadlock ends in a deadlocked state, a lasso's cycle returns to where it began, …).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from dcaverify.checks.deadlock import deadlock_states
from dcaverify.report import report_json
from dcaverify.verdict import CheckName, Status
from dcaverify.verify import run_checks
from semantics.frontend import load_text
from tests.verifier.verifier_support import replay

CORPUS = Path(__file__).resolve().parents[1] / "corpus" / "verify"
SPECS = sorted(CORPUS.glob("*.dca"))
UPDATE = os.environ.get("DCA_UPDATE_GOLDEN") == "1"


def _options(text: str) -> dict[str, int]:
    """``// verify: max_states=N`` on a line of its own sets the exploration limit."""
    opts: dict[str, int] = {}
    for line in text.splitlines():
        if line.startswith("// verify:"):
            for item in line.removeprefix("// verify:").split():
                key, _, value = item.partition("=")
                opts[key] = int(value)
    return opts


def _verdicts(spec: Path) -> tuple[dict[str, object], object, object]:
    text = spec.read_text(encoding="utf-8")
    res = load_text(text, spec.name)
    assert res.ok and res.model is not None, [d.message for d in res.diagnostics]
    report = run_checks(res.model, **_options(text))
    data = report_json(report)
    keep = ("check", "status", "subject", "message", "trace", "cycle_start", "intended", "spans")
    checks = [{k: c[k] for k in keep} for c in data["checks"]]  # type: ignore[union-attr, index]
    return {"lts": data["lts"], "checks": checks}, report, res.model


def test_corpus_is_not_empty() -> None:
    assert len(SPECS) >= 10


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_golden_verdicts(spec: Path) -> None:
    actual, _, _ = _verdicts(spec)
    golden = spec.with_suffix(".expected.json")
    if UPDATE:
        golden.write_text(json.dumps(actual, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    assert golden.exists(), f"{golden.name} is missing: run with DCA_UPDATE_GOLDEN=1 to create it"
    expected = json.loads(golden.read_text(encoding="utf-8"))
    assert actual == expected


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_witnesses_replay(spec: Path) -> None:
    _, report, model = _verdicts(spec)
    for root, results in report.results.items():  # type: ignore[attr-defined]
        lts = report.ltss[root]  # type: ignore[attr-defined]
        for r in results:
            if not r.trace:
                continue
            visited = replay(lts, r.trace)
            end = visited[-1]
            # the steps and the trace are the same witness, every step located but the root's
            assert [s.label for s in r.steps] == list(r.trace)
            if r.cycle_start is not None:
                assert visited[r.cycle_start] == end, "a lasso's cycle must return to where it began"
                assert r.cycle_start < len(r.trace)
            if r.check is CheckName.DEADLOCK and r.status is Status.FAIL:
                targets = deadlock_states(model, lts)  # type: ignore[arg-type]
                assert end in targets
                shortest = lts.shortest_path(frozenset(targets))
                assert shortest is not None and len(r.trace) == len(shortest)
            if r.check is CheckName.CONCURRENT_USE and r.status is Status.FAIL:
                last = r.steps[-1].transition
                assert last in {cs.transition for cs in lts.concurrent_starts}
            if r.check is CheckName.RESOURCE_CONFLICT and r.status is Status.FAIL:
                users = r.subject.split(": ", 1)[1].split(", ")
                assert set(users) <= lts.states[end].running
