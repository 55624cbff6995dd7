"""How a check states its verdict: a :class:`~dcaverify.verdict.CheckResult` with its
witness mapped to labels and source spans, and the wording of a partial exploration.

**Partial explorations.** An LTS cut off by the state limit (``Lts.complete`` false) can
only show what is there: a violation found with a witness is a real run of the spec, so
it stays a ``fail`` with ``partial=False``; a claim that something is *absent* ("no
deadlock", "never wins", "never started") may be refuted beyond the limit, so it is a
``warn`` with ``partial=True`` and a message that says so (:data:`PARTIAL`). So every
result whose verdict could change on the whole LTS carries ``partial=True``, and a check
whose findings may be incomplete ends them with a partial "more may exist"
(:func:`more_may_exist`). What the term alone decides (no ``#`` composite in the spec)
is not partial.
"""

from __future__ import annotations

from collections.abc import Iterable

from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness, steps_of
from semantics.lts import Lts
from semantics.model import Model
from semantics.span import Span

__all__ = ["PARTIAL", "more_may_exist", "partial_pass", "result"]

PARTIAL = "state limit reached, the result is partial"


def result(
    model: Model,
    lts: Lts,
    check: CheckName,
    status: Status,
    subject: str,
    message: str,
    witness: Witness | None = None,
    spans: Iterable[Span | None] = (),
    intended: bool = False,
    partial: bool = False,
) -> CheckResult:
    """A :class:`CheckResult` with its witness mapped to labels and source spans."""
    path: tuple[int, ...] = () if witness is None else (*witness.path, *witness.cycle)
    cycle_start = None if witness is None or not witness.cycle else len(witness.path)
    uniq: list[Span] = []
    for s in spans:
        if s is not None and s != Span.unknown() and s not in uniq:
            uniq.append(s)
    return CheckResult(
        check=check,
        status=status,
        subject=subject,
        message=message,
        trace=tuple(str(lts.transitions[ti].label) for ti in path),
        steps=steps_of(model, lts, path),
        spans=tuple(uniq),
        intended=intended,
        cycle_start=cycle_start,
        partial=partial,
    )


def partial_pass(model: Model, lts: Lts, check: CheckName, subject: str, what: str) -> CheckResult:
    """What a check says when it found nothing: ``pass``, or a partial ``warn`` on a partial LTS."""
    if lts.complete:
        return result(model, lts, check, Status.PASS, subject, what)
    return result(
        model, lts, check, Status.WARN, subject, f"{PARTIAL}: {what} in the explored part", partial=True
    )


def more_may_exist(model: Model, lts: Lts, check: CheckName, what: str = "more may exist") -> CheckResult:
    """The partial ``warn`` that follows the findings of a check on a partial LTS."""
    return result(model, lts, check, Status.WARN, lts.root, f"{PARTIAL}: {what}", partial=True)
