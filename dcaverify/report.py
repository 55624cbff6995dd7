"""Verdicts for people and for programs.

:func:`render_report` prints what a model checker prints: per root the size of its
LTS, then each result on one line with its status (``✓`` pass, ``✗`` fail, ``!`` warn),
the check, the subject and the message; under a result with a witness, the witness,
numbered across the report, one numbered step per line with the place of the term
position that caused it (``file:line:column``) and the text of that source line::

    main: 6 states, 5 transitions
      ✗ deadlock         main.b: deadlock: `main.b` waits for input `In`, which nothing feeds, …
          witness 1 (5 steps):
             1. start(main)          door.dca:5:1    process main() {
             2. start(main.a)        door.dca:7:28   internal_event_actions { a ; (f # b) }
          …
    1 failed, 4 passed, 2 warnings

Many findings of one kind (400 preemption warnings of a fleet of 100 robots) are one line
with their count, the first few subjects and one witness (:mod:`dcaverify.aggregate`).
A lasso is printed with ``↻`` before the steps that repeat for ever. A witness of more than
:data:`LONG_WITNESS` steps (a run through many independent operands' first reactions)
shows its first :data:`HEAD_STEPS` and its last :data:`TAIL_STEPS` steps (and its whole
cycle), and says how many it leaves out; ``--json`` lists them all. When an exploration
stopped at the state limit, the summary line says so and names every partial verdict::

    0 failed, 0 passed, 2 warnings; inconclusive: the state limit stopped the exploration,
    so these verdicts are partial: deadlock (main), non-termination (main)

:func:`report_json` is the ``--json`` object: ``{"complete": BOOL, "checks": [...], "lts":
{"states": N, "transitions": M}}`` (several roots: the sums, and ``"roots"`` with one entry
per root); each check is :meth:`~dcaverify.verdict.CheckResult.to_json` (``"partial"``
included) plus its ``"root"`` and its witness ``"steps"``, each with its label and place
(:func:`dcaverify.witness.steps_json`); ``"complete"`` is false when an exploration stopped at the
state limit; ``"limits"`` and ``"stopped"`` (``{ROOT: MESSAGE}``) say which engine gave up at
the memory limit or stopped at the state limit, where, after how many states, at how much memory.
An aggregated finding is one entry: its first member's object, with the
aggregate's subject and message and ``"members": {"total", "listed", "subjects"}`` (at most
:data:`~dcaverify.verdict.MAX_LISTED` subjects), and the first member's witness steps.
"""

from __future__ import annotations

from dataclasses import replace

from dcaverify.aggregate import Aggregate, aggregate
from dcaverify.verdict import AGGREGATE_ABOVE, CheckResult, Status, WitnessStep
from dcaverify.verify import VerifyReport
from dcaverify.witness import steps_json
from semantics.model import Model

__all__ = ["partial_summary", "render_report", "render_result", "report_json"]

#: Subjects and messages longer than these are shown shortened in the text report (the ``#``
#: of the tidy-up task with 1,000 objects is 20,000 characters of text).
LONG_SUBJECT = 400
LONG_MESSAGE = 1_200
#: Witnesses longer than this are shown shortened in the text report.
LONG_WITNESS = 120
HEAD_STEPS = 10
TAIL_STEPS = 60

_TINT = {Status.PASS: "\x1b[32m", Status.FAIL: "\x1b[1;31m", Status.WARN: "\x1b[33m"}
_RESET = "\x1b[0m"
_DIM = "\x1b[2m"


def _source_line(model: Model, step: WitnessStep, cache: dict[str, list[str]]) -> tuple[str, str]:
    if step.span is None:
        return "", ""
    sp = step.span
    where = f"{sp.file}:{sp.line}:{sp.column}"
    text = model.sources.get(sp.file)
    if text is None:
        return where, ""
    lines = cache.get(sp.file)
    if lines is None:
        lines = cache[sp.file] = text.splitlines()
    line = lines[sp.line - 1].strip() if 1 <= sp.line <= len(lines) else ""
    if len(line) > 80:
        line = line[:77] + "..."
    return where, line


def _elide(text: str, limit: int) -> str:
    """``text``, or its first ``limit`` characters and how many it leaves out."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}… ({len(text) - limit:,} more characters; `--json` has them all)"


def render_result(r: CheckResult, model: Model, number: int | None = None, color: bool = False) -> str:
    """One result: its status line and, if it has one, its witness (numbered ``number``)."""
    sym = r.status.symbol
    subject, message = _elide(r.subject, LONG_SUBJECT), _elide(r.message, LONG_MESSAGE)
    head = f"{sym} {r.check.value:<18} {subject}: {message}"
    if color:
        head = f"{_TINT[r.status]}{sym}{_RESET} {r.check.value:<18} \x1b[1m{subject}\x1b[0m: {message}"
    lines = [head]
    if r.steps and number is not None:
        kind = "lasso" if r.cycle_start is not None else "trace"
        lines.append(f"    witness {number} ({kind}, {len(r.steps)} steps):")
        n = len(r.steps)
        skip = range(0)
        if n > LONG_WITNESS:
            tail = n - TAIL_STEPS if r.cycle_start is None else min(n - TAIL_STEPS, r.cycle_start)
            skip = range(HEAD_STEPS, max(HEAD_STEPS, tail))
        shown = [k for k in range(n) if k not in skip]
        cache: dict[str, list[str]] = {}
        places = {k: _source_line(model, r.steps[k], cache) for k in shown}
        width = max(len(r.steps[k].label) for k in shown)
        wwidth = max((len(p[0]) for p in places.values()), default=0)
        for k in shown:
            if skip and k == skip.stop:
                gap = f"steps {skip.start + 1:,} to {skip.stop:,} not shown"
                lines.append(f"      … {gap} (`--json` lists every step) …")
            step, (where, text) = r.steps[k], places[k]
            if r.cycle_start is not None and k == r.cycle_start:
                lines.append("       ↻ from here the run repeats for ever:")
            row = f"      {k + 1:>3}. {step.label:<{width}}  {where:<{wwidth}}  {text}".rstrip()
            if color and text:
                row = f"      {k + 1:>3}. {step.label:<{width}}  {_DIM}{where:<{wwidth}}{_RESET}  {text}"
            lines.append(row)
    return "\n".join(lines)


def render_report(report: VerifyReport, model: Model, color: bool = False) -> str:
    """The human report of ``report`` (see the module docstring)."""
    out: list[str] = []
    number = 0
    for root, results in report.results.items():
        size = report.lts_sizes.get(root, {})
        line = f"{root}: {size.get('states', 0):,} states, {size.get('transitions', 0):,} transitions"
        info = report.engines.get(root)
        if info is not None and info.compositional:
            comp = info.compositional
            flat = [c for c, e in info.decided_by.items() if e == "flat"]
            line = (
                f"{root}: decided compositionally: {comp['operands']:,} independent operands of "
                f"{info.split} "
                f"({comp['distinct']:,} distinct, {comp['states']:,} states explored)"
            )
            if flat:
                line += f"; flat engine for {', '.join(flat)}"
                if info.flat:
                    line += f" ({info.flat['states']:,} states, {info.flat['transitions']:,} transitions)"
        lts = report.ltss.get(root)
        if lts is not None and not lts.complete:
            line += " (state limit reached: the LTS is partial)"
        out.append(line)
        for why in (report.limits.get(root), report.stopped.get(root)):
            if why:
                out.append(f"  ! {why}")
        for row in aggregate(results):
            r = row if isinstance(row, CheckResult) else _as_result(row)
            n = None
            if r.steps:
                number += 1
                n = number
            block = render_result(r, model, n, color)
            out.append("\n".join("  " + row for row in block.splitlines()))
    c = report.counts()
    parts = [f"{c[Status.FAIL]} failed", f"{c[Status.PASS]} passed"]
    if c[Status.WARN]:
        parts.append(f"{c[Status.WARN]} warning{'s' if c[Status.WARN] != 1 else ''}")
    summary = ", ".join(parts)
    tint = _TINT[Status.FAIL] if c[Status.FAIL] else _TINT[Status.PASS]
    if not report.complete or report.partial:
        tint = _TINT[Status.FAIL] if c[Status.FAIL] else _TINT[Status.WARN]
        summary += "; " + partial_summary(report)
    if color:
        summary = f"{tint}{summary}{_RESET}"
    out.append(summary)
    return "\n".join(out)


def _as_result(agg: Aggregate) -> CheckResult:
    """An aggregate as the one result the text report prints (its first member's witness)."""
    return replace(agg.first, subject=agg.subject, message=agg.message)


def _names(partial: list[tuple[str, CheckResult]]) -> str:
    """``deadlock (main), dead-code (main)``; counted per check and root when there are many."""
    if len(partial) <= AGGREGATE_ABOVE:
        return ", ".join(f"{r.check.value} ({root})" for root, r in partial)
    counts: dict[tuple[str, str], int] = {}
    for root, r in partial:
        counts[(r.check.value, root)] = counts.get((r.check.value, root), 0) + 1
    return ", ".join(f"{c} ({root})" + (f" ×{n:,}" if n > 1 else "") for (c, root), n in counts.items())


def partial_summary(report: VerifyReport) -> str:
    """What the summary line adds when an exploration stopped at the state limit."""
    partial = report.partial
    if report.limits and any(r in report.limits for r, _ in partial):
        names = _names(partial)
        return f"inconclusive: an engine gave up (see above), so these verdicts are partial: {names}"
    if not partial:
        return "inconclusive: the state limit stopped the exploration (raise --max-states)"
    names = _names(partial)
    return f"inconclusive: the state limit stopped the exploration, so these verdicts are partial: {names}"


def report_json(report: VerifyReport) -> dict[str, object]:
    """The ``--json`` object (see the module docstring)."""
    checks: list[dict[str, object]] = []
    for root, results in report.results.items():
        for row in aggregate(results):
            obj = row.to_json()
            checks.append(
                {
                    **obj,
                    "root": root,
                    "steps": steps_json(row.first.steps if isinstance(row, Aggregate) else row.steps),
                }
            )
    states = sum(s.get("states", 0) for s in report.lts_sizes.values())
    transitions = sum(s.get("transitions", 0) for s in report.lts_sizes.values())
    lts: dict[str, object] = {"states": states, "transitions": transitions}
    if len(report.lts_sizes) > 1:
        lts["roots"] = {root: dict(size) for root, size in report.lts_sizes.items()}
    out: dict[str, object] = {"complete": report.complete, "checks": checks, "lts": lts}
    if report.engines:
        out["engines"] = {root: info.to_json() for root, info in report.engines.items()}
    if report.limits:
        out["limits"] = dict(report.limits)
    if report.stopped:
        out["stopped"] = dict(report.stopped)
    return out
