"""Exploration speed: states per second of ``semantics.explore`` (a script, not a test).

Runs the door-opening system of ``examples/door_opening.dca`` and the tidy-up task of
the paper with N objects, ``timeout # (find1:place1, ..., findN:placeN)`` (generated
here, with the controllers of ``examples/tidy_up.dca``), and prints a markdown table::

    .venv/bin/python -m benchmarks.bench_explore [--max-n 12] [--max-states 2000000]

Each branch of the tidy-up task has four local outcomes (finding, placing, placed,
failed), so the LTS grows as 4^N; runs that reach ``--max-states`` are marked
incomplete and the larger N are skipped.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from semantics.explore import explore
from semantics.frontend import load_file, load_text
from semantics.model import Model

ROOT = Path(__file__).resolve().parents[1]


def tidy_up_spec(n: int) -> str:
    """The tidy-up task with ``n`` objects, as spec text."""
    insts = "\n".join(
        f'        find{i} instof FindObject("robot", "o{i}");\n'
        f'        place{i} instof PlaceObject("robot", "o{i}");'
        for i in range(1, n + 1)
    )
    branches = ", ".join(f"find{i} : place{i}" for i in range(1, n + 1))
    return f"""
controller Timeout(host, seconds) {{ terminates; }}
controller FindObject(host, object) {{ terminates; may fail; }}
controller PlaceObject(host, object) {{ terminates; uses arm; }}
process main() {{
    instantiated_processes {{
        timeout instof Timeout("robot", 120);
{insts}
    }}
    internal_event_actions {{ timeout # ({branches}) }}
}}
"""


def model_of(text: str | None, path: Path | None = None) -> Model:
    res = load_file(str(path)) if path is not None else load_text(text or "")
    if res.model is None:
        raise SystemExit(f"spec does not elaborate: {[str(d.message) for d in res.errors]}")
    return res.model


def measure(name: str, model: Model, max_states: int, progress: bool) -> tuple[str, int, int, float, bool]:
    t0 = time.perf_counter()
    lts = explore(model, max_states=max_states, progress=progress)
    dt = time.perf_counter() - t0
    stable = sum(1 for s in lts.states if s.stable)
    print(
        f"| {name} | {lts.n_states:,} | {stable:,} | {len(lts.transitions):,} | {dt:.3f} | "
        f"{lts.n_states / max(dt, 1e-9):,.0f} | {'yes' if lts.complete else 'no'} |",
        flush=True,
    )
    return name, lts.n_states, len(lts.transitions), dt, lts.complete


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--min-n", type=int, default=2)
    ap.add_argument("--max-n", type=int, default=12)
    ap.add_argument("--max-states", type=int, default=1_000_000)
    ap.add_argument("--progress", action="store_true", help="show a progress bar on stderr")
    args = ap.parse_args(argv)

    print("| spec | states | stable | transitions | seconds | states/s | complete |")
    print("|---|---:|---:|---:|---:|---:|---|")
    door = ROOT / "examples" / "door_opening.dca"
    if door.exists():
        measure("door opening", model_of(None, door), args.max_states, args.progress)
    for n in range(args.min_n, args.max_n + 1):
        *_, complete = measure(f"tidy-up N={n}", model_of(tidy_up_spec(n)), args.max_states, args.progress)
        if not complete:
            print(f"\n(stopped: N={n} reached --max-states {args.max_states:,}; larger N skipped)")
            break


if __name__ == "__main__":
    main()
