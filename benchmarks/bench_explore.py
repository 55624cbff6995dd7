"""Exploration speed and memory of ``semantics.explore`` against the plain rules (a script, not a test).

Runs the door-opening system of ``examples/door_opening.dca`` and the tidy-up task of
the paper with N objects, ``timeout # (find1:place1, ..., findN:placeN)`` (generated
here, with the controllers of ``examples/tidy_up.dca``), and prints a markdown table::

    .venv/bin/python -m benchmarks.bench_explore [--min-n 2] [--max-n 9] [--max-states 2000000]
                                                 [--reference-max-n 9]

Each row runs, each in a fresh interpreter so that memory figures do not mix:

* **fast**: :func:`semantics.explore.explore` (memoised reactions, int-coded
  configurations, shared annotations);
* **ref**: :func:`semantics.explore_ref.explore_reference`, the plain rules with no
  caches: the explorer as it was before the fast one, kept as the reference that
  ``tests/semantics/test_explore_fast.py`` checks the fast one against.

*s* is the best of three explorations (one when it takes over 5 s); *stable/s* is
stable configurations per second of exploration (the figure to set
against SPIN's stored states per second, ``benchmarks/bench_verify.py``); *B/stable* is
the growth of the process's resident memory during exploration (the LTS with every
chain state and transition, plus the explorer's tables), divided by the stable
configurations. Both sides run in the same invocation, so the *speed-up* column is a
fair ratio even on a loaded machine. Each branch of the tidy-up task has four local
outcomes, so the LTS grows as 4^N; runs that reach ``--max-states`` are marked
incomplete and the larger N are skipped.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from semantics.frontend import load_file, load_text
from semantics.model import Model

ROOT = Path(__file__).resolve().parents[1]
DOOR = ROOT / "examples" / "door_opening.dca"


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


def spec_model(spec: str) -> Model:
    """``"door"`` (``examples/door_opening.dca``), ``"file:PATH"`` or ``"tidy:N"``."""
    if spec == "door":
        return model_of(None, DOOR)
    if spec.startswith("file:"):
        return model_of(None, Path(spec[5:]))
    return model_of(tidy_up_spec(int(spec.split(":", 1)[1])))


def rss_bytes() -> int:
    """The resident set size of this process now (Linux ``/proc/self/statm``)."""
    import os

    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE")


def explore_once(spec: str, engine: str, max_states: int, repeat: int = 3) -> dict[str, object]:
    """Explore ``spec`` with ``engine`` (``fast`` or ``ref``) in this process: counts, seconds
    (the best of ``repeat`` runs while a run takes under 5 s: the machine may be shared),
    and the RSS growth of the first run."""
    from semantics.explore import explore
    from semantics.explore_ref import explore_reference

    model = spec_model(spec)
    fn = explore if engine == "fast" else explore_reference
    before = rss_bytes()
    t0 = time.perf_counter()
    lts = fn(model, max_states=max_states)
    dt = time.perf_counter() - t0
    grown = rss_bytes() - before
    best = dt
    for _ in range(repeat - 1):
        if best > 5.0:
            break
        t0 = time.perf_counter()
        fn(model, max_states=max_states)
        best = min(best, time.perf_counter() - t0)
    return {
        "states": lts.n_states,
        "stable": sum(1 for s in lts.states if s.stable),
        "transitions": len(lts.transitions),
        "seconds": best,
        "rss": grown,
        "complete": lts.complete,
    }


def in_child(spec: str, engine: str, max_states: int) -> dict[str, object]:
    """:func:`explore_once` in a fresh interpreter (memory figures of one run alone)."""
    out = subprocess.run(
        [sys.executable, "-m", "benchmarks.bench_explore", "--child", spec, engine, str(max_states)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def _num(d: dict[str, object], key: str) -> float:
    v = d[key]
    assert isinstance(v, (int, float))
    return float(v)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--min-n", type=int, default=2)
    ap.add_argument("--max-n", type=int, default=9)
    ap.add_argument("--max-states", type=int, default=2_000_000)
    ap.add_argument("--reference-max-n", type=int, default=9, help="largest N run with the reference too")
    ap.add_argument("--child", nargs=3, metavar=("SPEC", "ENGINE", "MAX_STATES"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        spec, engine, limit = args.child
        print(json.dumps(explore_once(spec, engine, int(limit))))
        return

    print(
        "| spec | states | stable | transitions | fast s | fast stable/s | fast B/stable "
        "| ref s | ref stable/s | ref B/stable | speed-up | complete |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    cases = ([("door opening", "door")] if DOOR.exists() else []) + [
        (f"tidy-up N={n}", f"tidy:{n}") for n in range(args.min_n, args.max_n + 1)
    ]
    for name, spec in cases:
        fast = in_child(spec, "fast", args.max_states)
        stable = _num(fast, "stable")
        cols = [
            f"{int(_num(fast, 'states')):,}",
            f"{int(stable):,}",
            f"{int(_num(fast, 'transitions')):,}",
            f"{_num(fast, 'seconds'):.3f}",
            f"{stable / max(_num(fast, 'seconds'), 1e-9):,.0f}",
            f"{_num(fast, 'rss') / max(stable, 1):,.0f}",
        ]
        n = int(spec.split(":")[1]) if spec.startswith("tidy:") else 0
        if n <= args.reference_max_n:
            ref = in_child(spec, "ref", args.max_states)
            if (ref["states"], ref["transitions"]) != (fast["states"], fast["transitions"]):
                raise SystemExit(f"{name}: the fast and the reference explorer disagree: {fast} vs {ref}")
            cols += [
                f"{_num(ref, 'seconds'):.3f}",
                f"{stable / max(_num(ref, 'seconds'), 1e-9):,.0f}",
                f"{_num(ref, 'rss') / max(stable, 1):,.0f}",
                f"{_num(ref, 'seconds') / max(_num(fast, 'seconds'), 1e-9):.1f}x",
            ]
        else:
            cols += ["–"] * 4
        cols.append("yes" if fast["complete"] else "no")
        print(f"| {name} | " + " | ".join(cols) + " |", flush=True)
        if not fast["complete"]:
            print(f"\n(stopped: {name} reached --max-states {args.max_states:,}; larger N skipped)")
            break


if __name__ == "__main__":
    main()
