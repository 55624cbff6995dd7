"""Deadlock by stubborn sets (``dcaverify.compose.por``) and preemption by goal-directed
stubborn sets (``dcaverify.compose.por_preemption``) against the flat explorer, on spec
families whose operands interact (a script, not a test; prints two markdown tables).

    .venv/bin/python -m benchmarks.bench_por [--max-ring 7] [--max-shared 10] [--max-guarded 20]
        [--max-states 1000000]

Families, generated here (``tests/compose/test_por.py`` uses them too):

* **ring** N: ``((w1 ; n1) , s1[l]) , … , ((wN ; nN) , sN[l])``, each ``n_i`` needing an input
  that the next operand's ``s_{i+1}`` feeds (a connection across operands, in a ring); each
  ``s_i`` may end first, so every set of starved ``n_i`` is its own deadlock;
* **shared** N: ``((a1 ; b1) , m) , … , ((aN ; bN) , m)``, one instance ``m`` in every
  operand (concurrent use), blocked on an input nothing feeds;
* **guarded** N (preemption): ``(((a1 ; b1) # t1) , m) , …``, a ``#`` in every operand and
  one ``m`` in all of them; each side of each ``#`` can win (N ``pass``); **starved** N: the
  same with guards ``t_i`` that need an input nothing feeds, so they never win (N ``fail``,
  each with the nearest run on which its left side wins).

Per row, in one process: the flat explorer and the flat deadlock check (*flat states*,
*flat s*) and the reduced exploration and the same check on it (*POR states*, *POR s*);
*events* is the share of enabled controller events the reduced exploration followed in
the states it expanded; *same* compares the verdicts ``(status, subject, witness length)``
of the two (for preemption: of every ``#``). The flat side stops at ``--max-states``
(then the row says so).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

from dcaverify.checks.deadlock import check_deadlock
from dcaverify.checks.preemption import check_preemption
from dcaverify.compose.por import por_deadlock
from dcaverify.compose.por_preemption import por_preemption
from dcaverify.verdict import CheckResult
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.lts import Lts
from semantics.model import Model

__all__ = ["guarded", "ring", "shared"]


def ring(n: int) -> str:
    """The ring family's spec with ``n`` operands (see the module docstring)."""
    decl = (
        "controller W() { terminates; }\ncontroller Src() { outputs Out; terminates; }\n"
        "controller Need() { inputs In; terminates; needs In; }\n"
    )
    insts = " ".join(f"w{i} instof W(); s{i} instof Src(); n{i} instof Need();" for i in range(n))
    conns = " ".join(
        f"internal_connections(s{(i + 1) % n}, l) {{ s{(i + 1) % n}, Out -> n{i}, In; }}" for i in range(n)
    )
    term = " , ".join(f"((w{i} ; n{i}) , s{i}[l])" for i in range(n))
    return (
        decl
        + f"process main() {{\n instantiated_processes {{ {insts} }}\n {conns}\n"
        + f" internal_event_actions {{ {term} }}\n}}\n"
    )


def shared(n: int, tangled: bool = False) -> str:
    """The shared-instance family's spec with ``n`` operands (see the module docstring); the
    ``m`` s are operands of the root's ``,`` of their own, so ``dca-check`` explores them as
    one cluster and each ``a_i ; b_i`` apart; ``tangled``: ``((a_i ; b_i) , m) ; a_i``
    instead, every operand interacting with every other (the second ``a_i`` never starts:
    ``m`` never ends)."""
    decl = "controller W() { terminates; }\ncontroller M() { inputs In; terminates; needs In; }\n"
    insts = "m instof M(); " + " ".join(f"a{i} instof W(); b{i} instof W();" for i in range(n))
    each = "(((a{i} ; b{i}) , m) ; a{i})" if tangled else "((a{i} ; b{i}) , m)"
    term = " , ".join(each.format(i=i) for i in range(n))
    return (
        decl
        + f"process main() {{\n instantiated_processes {{ {insts} }}\n"
        + f" internal_event_actions {{ {term} }}\n}}\n"
    )


def guarded(n: int, starved: bool = False, tangled: bool = False) -> str:
    """The guarded family's spec with ``n`` operands: ``(((a1 ; b1) # t1) , m) , …``, each
    operand a ``#`` of its own, one instance ``m`` in every operand. ``starved``: the guards
    ``t_i`` need an input nothing feeds, so they never win (a ``fail`` per ``#``, with the
    nearest run on which the left side wins as its witness). The ``m`` s are operands of the
    root's ``,`` of their own, so ``dca-check`` explores them as one cluster and each ``#``
    apart; ``tangled`` puts ``m`` inside each ``#``'s left side, ``((a1 ; b1) , m) # t1`` (a
    ``m`` that ends), so that every operand interacts with every other."""
    decl = "controller W() { terminates; }\ncontroller M() { inputs In; terminates; needs In; }\n"
    guard = "M" if starved else "W"
    insts = f"m instof {'W' if tangled else 'M'}(); " + " ".join(
        f"a{i} instof W(); b{i} instof W(); t{i} instof {guard}();" for i in range(n)
    )
    term = " , ".join(
        f"(((a{i} ; b{i}) , m) # t{i})" if tangled else f"(((a{i} ; b{i}) # t{i}) , m)" for i in range(n)
    )
    return (
        decl
        + f"process main() {{\n instantiated_processes {{ {insts} }}\n"
        + f" internal_event_actions {{ {term} }}\n}}\n"
    )


def _model(text: str) -> Model:
    res = load_text(text, "bench.dca")
    assert res.ok and res.model is not None
    return res.model


def _compare(
    model: Model,
    max_states: int,
    flat_check: Callable[[Model, Lts], list[CheckResult]],
    reduced: Callable[..., Any],
) -> tuple[str, float, Any, float, str]:
    """Time the flat exploration and ``flat_check`` on it, then the ``reduced`` check: the flat
    cell (its states, or the limit it hit), both times, the reduced result and the "same" cell
    (the verdicts' status, subject and witness length equal, where the flat one finished)."""
    t0 = time.perf_counter()
    flat = explore(model, max_states=max_states)
    flat_results = flat_check(model, flat)
    t1 = time.perf_counter()
    red = reduced(model, max_states=max_states)
    t2 = time.perf_counter()
    if flat.complete:
        same = [(r.status, r.subject, len(r.trace)) for r in flat_results] == [
            (r.status, r.subject, len(r.trace)) for r in red.results
        ]
        flat_cell, same_cell = f"{flat.n_states:,}", "yes" if same else "**no**"
    else:
        flat_cell, same_cell = f"> {max_states:,} (limit)", "–"
    return flat_cell, t1 - t0, red, t2 - t1, same_cell


def row(family: str, n: int, max_states: int) -> str:
    """One table row: the flat and the reduced deadlock check of ``family`` at size ``n``."""
    model = _model(ring(n) if family == "ring" else shared(n))
    flat_cell, flat_s, red, red_s, same_cell = _compare(model, max_states, check_deadlock, por_deadlock)
    share = red.stats.explored / max(red.stats.enabled, 1)
    return (
        f"| {family} | {n} | {flat_cell} | {flat_s:.2f} | {red.lts.n_states:,} | {red_s:.2f} "
        f"| {share:.0%} | {same_cell} |"
    )


def preemption_row(family: str, n: int, max_states: int) -> str:
    """One row of the preemption table: the flat and the goal-directed reduced check."""
    model = _model(guarded(n, starved=family == "starved"))
    flat_cell, flat_s, red, red_s, same_cell = _compare(model, max_states, check_preemption, por_preemption)
    share = red.stats.explored / max(red.stats.enabled, 1)
    verdicts = sorted({r.status.value for r in red.results})
    return (
        f"| {family} | {n} | {flat_cell} | {flat_s:.2f} | {red.lts.n_states:,} | {red_s:.2f} "
        f"| {share:.0%} | {n} × {'/'.join(verdicts)} | {same_cell} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max-ring", type=int, default=7)
    ap.add_argument("--max-shared", type=int, default=10)
    ap.add_argument("--max-guarded", type=int, default=20)
    ap.add_argument("--max-states", type=int, default=1_000_000)
    args = ap.parse_args()
    print("| family | N | flat states | flat s | POR states | POR s | events | same |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    for n in range(2, args.max_ring + 1):
        print(row("ring", n, args.max_states), flush=True)
    for n in (2, 4, 6, 8, 10, 12, 16, 20):
        if n <= args.max_shared:
            print(row("shared", n, args.max_states), flush=True)
    print()
    print("| family | N | flat states | flat s | POR states | POR s | events | verdicts | same |")
    print("|---|---:|---:|---:|---:|---:|---:|---|---|")
    for family in ("guarded", "starved"):
        for n in (2, 4, 6, 8, 10, 12, 16, 20):
            if n <= args.max_guarded:
                print(preemption_row(family, n, args.max_states), flush=True)


if __name__ == "__main__":
    main()
