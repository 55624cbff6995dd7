"""The flat engine's checks on LTSs where many controllers use one resource at once (a
script, not a test; prints a markdown table).

    .venv/bin/python -m benchmarks.bench_resource_conflict [--max-states 100000] [--sizes 3x20,5x20]

Specs, generated here (``tests/verifier/test_resource_conflict_scale.py`` uses them too):

* **groups** K×N: ``main`` running ``g1 , … , gK``, each an instance of one group type
  ``(w) # (b1 , … , bN)`` whose ``b`` s all ``use arm``: K·N users that run together, every
  two of them a conflict (3×20: 60 users, 1,770 pairs; the flat resource-conflict check
  took about a minute on its 100,000-state partial LTS while it visited every running pair
  in every state);
* **groups then z** K×N: the same followed by ``; z``, one more user of the arm that runs
  alone: its K·N pairs never overlap, so the check cannot stop once every pair is seen and
  visits every state (its slowest case).

Per row, in one process: the states explored (up to ``--max-states``), the exploration,
the breadth-first tree the checks share (:func:`dcaverify.graph.analysis.analysis`), then
each flat check of :data:`dcaverify.verify.CHECKS` on that LTS (seconds, one run each), and
the resource-conflict finding (pairs, witness length).
"""

from __future__ import annotations

import argparse
import time

from dcaverify.graph.analysis import analysis
from dcaverify.verdict import CheckName
from dcaverify.verify import CHECKS
from semantics.explore import explore
from semantics.frontend import load_text
from semantics.gcpause import gc_paused
from semantics.model import Model


def group_spec(k: int, n: int, then_z: bool = False) -> str:
    """``main`` running ``k`` instances of a group ``(w) # (b1 , … , bn)``, every ``b`` using
    the one arm; with ``then_z``, ``(g1 , … , gk) ; z`` where ``z`` uses the arm too."""
    insts = " ".join(f"b{i} instof B();" for i in range(1, n + 1))
    branches = " , ".join(f"b{i}" for i in range(1, n + 1))
    groups = " ".join(f"g{j} instof G();" for j in range(1, k + 1))
    team = " , ".join(f"g{j}" for j in range(1, k + 1))
    if then_z:
        groups, team = groups + " z instof B();", f"({team}) ; z"
    return (
        "controller W() { terminates; }\ncontroller B() { terminates; uses arm; }\n"
        f"process G() {{\n instantiated_processes {{ w instof W(); {insts} }}\n"
        f" internal_event_actions {{ (w) # ({branches}) }}\n}}\n"
        f"process main() {{\n instantiated_processes {{ {groups} }}\n"
        f" internal_event_actions {{ {team} }}\n}}\n"
    )


def _model(text: str) -> Model:
    res = load_text(text)
    if res.model is None:
        raise SystemExit(f"spec does not elaborate: {[str(d.message) for d in res.diagnostics]}")
    return res.model


def row(k: int, n: int, then_z: bool, max_states: int) -> str:
    """One table row: explore, the shared tree, then each check, timed."""
    model = _model(group_spec(k, n, then_z))
    with gc_paused():
        t0 = time.perf_counter()
        lts = explore(model, "main", max_states=max_states)
        t1 = time.perf_counter()
        _ = analysis(lts).bfs  # here, so that the first check's time does not include it
        t2 = time.perf_counter()
        times: dict[CheckName, float] = {}
        finding = ""
        for name, check in CHECKS.items():
            t = time.perf_counter()
            got = check(model, lts)
            times[name] = time.perf_counter() - t
            if name is CheckName.RESOURCE_CONFLICT:
                fail = [r for r in got if r.failed]
                finding = ", ".join(f"{r.overlaps_total or 1:,} pairs / {len(r.trace)} steps" for r in fail)
    family = "groups then z" if then_z else "groups"
    cells = [f"{family} {k}×{n}", f"{lts.n_states:,}", f"{t1 - t0:.2f}", f"{t2 - t1:.2f}"]
    cells += [f"{times[c]:.2f}" for c in CHECKS] + [finding]
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-states", type=int, default=100_000)
    ap.add_argument("--sizes", default="3x20,5x20,2x40", help="K×N sizes, comma-separated")
    args = ap.parse_args()
    heads = ["spec", "states", "explore s", "tree s", *(f"{c.value} s" for c in CHECKS), "conflict"]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for size in args.sizes.split(","):
        k, n = (int(x) for x in size.split("x"))
        for then_z in (False, True):
            print(row(k, n, then_z, args.max_states), flush=True)


if __name__ == "__main__":
    main()
