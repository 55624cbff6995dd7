"""Dead code (``docs/language.md`` §4.6): an instantiated process that is never
started on any run (no ``start(x)`` in the LTS). Reported as ``warn``: the spec is
still correct, but part of it never runs.

Only the topmost never-started instance of a subtree is reported (its descendants cannot
start either; the message counts them). On a partial LTS an instance may start beyond
the state limit, so the warning says so.
"""

from __future__ import annotations

from dcaverify.checks.outcome import PARTIAL
from dcaverify.verdict import CheckName, CheckResult, Status
from semantics.lts import LabelKind, Lts
from semantics.model import Model
from semantics.span import Span

__all__ = ["check_dead_code", "dead_code_results"]


def check_dead_code(model: Model, lts: Lts) -> list[CheckResult]:
    """Instances below the root that no transition starts; see the module docstring."""
    tt = lts.table
    used = (tt.labels[lid] for lid in set(tt.label))
    started = {lab.instance for lab in used if lab.kind is LabelKind.START}
    return dead_code_results(model, lts.root, started, lts.complete)


def dead_code_results(model: Model, root: str, started: set[str], complete: bool) -> list[CheckResult]:
    """The verdicts when exactly ``started`` are started on some run (whichever engine found them)."""
    results: list[CheckResult] = []

    def visit(path: str) -> None:
        if path not in started:
            below = len(model.descendants(path)) - 1
            inst = model.instances[path]
            parent = inst.parent
            msg = f"`{path}` ({inst.type_name}) is never started on any run"
            if below:
                msg += f", nor the {below} instance{'s' if below > 1 else ''} below it"
            if parent is not None:
                msg += f"; the event actions of `{parent}` never reach it"
            if not complete:
                msg += f" ({PARTIAL})"
            spans = (inst.span,) if inst.span is not None and inst.span != Span.unknown() else ()
            results.append(
                CheckResult(CheckName.DEAD_CODE, Status.WARN, path, msg, spans=spans, partial=not complete)
            )
            return
        for child in model.instances[path].children:
            visit(child)

    visit(root)
    if not results:
        what = "every instance is started on some run"
        if complete:
            return [CheckResult(CheckName.DEAD_CODE, Status.PASS, root, what)]
        return [
            CheckResult(
                CheckName.DEAD_CODE,
                Status.WARN,
                root,
                f"{PARTIAL}: {what} in the explored part",
                partial=True,
            )
        ]
    return results
