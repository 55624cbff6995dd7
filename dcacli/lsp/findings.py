"""The verifier's findings as located things: where each is shown and what points to its witness.

Shared by the language server (a diagnostic per finding, with the witness as related
information) and the SARIF writer (:mod:`dcacli.sarif`: a result per finding, with the witness
as a code flow). A finding is a :class:`~dcaverify.verdict.CheckResult` that failed or warns;
passes are not findings.

Where a finding is shown: the first of its ``spans`` (the term or declaration the check names);
for a finding about a whole root (``main`` can never end), the root's declaration; else the
first witness step that has a place; else nowhere in particular (``span`` is ``None``, and the
caller shows it at the top of the spec).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from dcaverify.verdict import CheckResult, Status
from dcaverify.verify import VerifyReport
from semantics.model import Model
from semantics.span import Span

__all__ = ["Finding", "Step", "findings"]


@dataclass(frozen=True)
class Step:
    """One step of a witness: its number (1-based), label, place (if any), and whether the
    run repeats for ever from it (the start of a lasso's cycle)."""

    number: int
    label: str
    span: Span | None
    cycle_start: bool = False

    @property
    def text(self) -> str:
        more = " (from here the run repeats for ever)" if self.cycle_start else ""
        return f"step {self.number}: {self.label}{more}"


@dataclass(frozen=True)
class Finding:
    """A failing or warning verdict of root ``root``, placed at ``span``."""

    root: str
    result: CheckResult
    span: Span | None
    also: tuple[Span, ...]  # the result's other spans (the other side of a conflict, …)
    steps: tuple[Step, ...]

    @property
    def message(self) -> str:
        r = self.result
        text = f"{r.check.value}: {r.subject}: {r.message}"
        if r.partial:
            text += " (partial: the exploration stopped at the state limit)"
        return text


def _known(span: Span | None) -> Span | None:
    return None if span is None or span == Span.unknown() else span


def _place(model: Model, root: str, r: CheckResult) -> Span | None:
    for s in r.spans:
        if _known(s) is not None:
            return s
    inst = model.instances.get(root)
    if inst is not None and _known(inst.span) is not None:
        return inst.span
    return next((s.span for s in r.steps if _known(s.span) is not None), None)


def findings(model: Model, report: VerifyReport) -> Iterator[Finding]:
    """Every failing or warning verdict of ``report``, in report order."""
    for root, results in report.results.items():
        for r in results:
            if r.status is Status.PASS:
                continue
            steps = tuple(
                Step(k + 1, s.label, _known(s.span), r.cycle_start == k) for k, s in enumerate(r.steps)
            )
            place = _place(model, root, r)
            also = tuple(s for s in r.spans if _known(s) is not None and s != place)
            yield Finding(root, r, place, also, steps)
