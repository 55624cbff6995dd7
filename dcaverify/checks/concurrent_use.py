"""Concurrent use (``docs/language.md`` §4.6): an instance started while it is
already running, as in ``a, a``.

The explorer records every such ``start(x)`` (:attr:`semantics.lts.Lts.concurrent_starts`).
One ``fail`` per instance, with the shortest trace that ends with the offending
``start(x)``; its spans are the term position that started it again and the instance's
declaration.
"""

from __future__ import annotations

from dcaverify.checks.outcome import more_may_exist, partial_pass, result
from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName, CheckResult, Status
from dcaverify.witness import Witness, pos_span
from semantics.lts import Lts
from semantics.model import Model

__all__ = ["check_concurrent_use"]


def check_concurrent_use(model: Model, lts: Lts) -> list[CheckResult]:
    """Instances started twice at once; see the module docstring."""
    an = analysis(lts)
    by_instance: dict[str, list[int]] = {}
    for cs in lts.concurrent_starts:
        by_instance.setdefault(cs.instance, []).append(cs.transition)
    if not by_instance:
        return [
            partial_pass(
                model, lts, CheckName.CONCURRENT_USE, lts.root, "no instance is started while running"
            )
        ]
    results: list[CheckResult] = []
    for inst in sorted(by_instance):
        ti = an.nearest_transition(by_instance[inst])
        if ti is None:
            continue
        t = lts.transitions[ti]
        where = pos_span(model, t.pos)
        at = f" at {where}" if where is not None else ""
        msg = (
            f"`{inst}` is started{at} while it is already running: one instance cannot run twice at once "
            f"(declare a second instance of its type for the second use)"
        )
        decl = model.instances[inst].span if inst in model.instances else None
        results.append(
            result(
                model,
                lts,
                CheckName.CONCURRENT_USE,
                Status.FAIL,
                inst,
                msg,
                Witness(tuple(an.path_through(ti))),
                [where, decl],
            )
        )
    if not lts.complete:
        results.append(more_may_exist(model, lts, CheckName.CONCURRENT_USE))
    return results
