"""Exploration speed and memory of the flat explorer's engines, side by side (a script, not a test).

Runs the door-opening system of ``examples/door_opening.dca`` and the tidy-up task of
the paper with N objects, ``timeout # (find1:place1, ..., findN:placeN)`` (generated
here, with the controllers of ``examples/tidy_up.dca``), and prints a markdown table::

    .venv/bin/python -m benchmarks.bench_explore [--min-n 2] [--max-n 9] [--max-states 2000000]
                                                 [--python-max-n 9] [--reference-max-n 7]

Each row runs the engines of :func:`semantics.explore.explore`, each in a fresh
interpreter so that memory figures do not mix:

* **native**: the C engine (``semantics/native/``, :mod:`semantics.explore_native`),
  what ``explore`` runs where it is built;
* **python**: the pure-Python engine (``DCA_EXPLORER=python``: memoised reactions,
  int-coded configurations, shared annotations), the fallback;
* **ref**: :func:`semantics.explore_ref.explore_reference`, the plain rules with no
  caches, the reference both are tested against (``tests/semantics/test_explore_native.py``).

*s* is the best of three explorations (one when it takes over 5 s); *stable/s* is
stable configurations per second of exploration (the figure to set
against SPIN's stored states per second, ``benchmarks/bench_verify.py``); *B/stable* is
the growth of the process's resident memory during exploration (the LTS with every
chain state and transition, plus the explorer's tables), divided by the stable
configurations; *engine B/stable* is what the C engine's own tables held (set of stable
configurations, interned running sets and annotations) per stable configuration, apart
from the LTS it returns. All engines run in the same invocation, so the *native ÷ python*
column is a fair ratio even on a loaded machine. Each branch of the tidy-up task has four
local outcomes, so the LTS grows as 4^N; runs that reach ``--max-states`` are marked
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
from semantics.lts import Lts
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


ENGINES = ("native", "python", "ref")


def explore_once(spec: str, engine: str, max_states: int, repeat: int = 3) -> dict[str, object]:
    """Explore ``spec`` with ``engine`` (one of :data:`ENGINES`) in this process: counts,
    seconds (the best of ``repeat`` runs while a run takes under 5 s: the machine may be
    shared), the RSS growth of the first run and, for the native engine, the bytes its own
    tables held."""
    import os

    from semantics import explore_native
    from semantics.explore import ENGINE_VARIABLE, engine_for, explore
    from semantics.explore_ref import explore_reference, exploring, prepare

    model = spec_model(spec)
    engine_bytes = 0
    if engine == "native":
        os.environ.pop(ENGINE_VARIABLE, None)
        lay, _root = prepare(model, None, max_states)
        if engine_for(lay) != "native":
            raise SystemExit("the native explorer is not built: run `pip install -e .`")

        def run() -> Lts:
            nonlocal engine_bytes
            # What explore() does on the native path, keeping the engine's own figures.
            lay, root = prepare(model, None, max_states)
            with exploring(lay):
                lts, stats = explore_native.explore_native(lay, root, max_states, False)
            engine_bytes = stats.table_bytes
            return lts
    elif engine == "python":
        os.environ[ENGINE_VARIABLE] = "python"

        def run() -> Lts:
            return explore(model, max_states=max_states)
    else:

        def run() -> Lts:
            return explore_reference(model, max_states=max_states)

    before = rss_bytes()
    t0 = time.perf_counter()
    lts = run()
    dt = time.perf_counter() - t0
    grown = rss_bytes() - before
    best = dt
    for _ in range(repeat - 1):
        if best > 5.0:
            break
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return {
        "states": lts.n_states,
        "stable": sum(1 for s in lts.states if s.stable),
        "transitions": len(lts.transitions),
        "seconds": best,
        "rss": grown,
        "engine_bytes": engine_bytes,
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


def _cells(d: dict[str, object], stable: float) -> list[str]:
    """Seconds, stable/s and B/stable of one engine's run."""
    return [
        f"{_num(d, 'seconds'):.3f}",
        f"{stable / max(_num(d, 'seconds'), 1e-9):,.0f}",
        f"{_num(d, 'rss') / max(stable, 1):,.0f}",
    ]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    ap.add_argument("--min-n", type=int, default=2)
    ap.add_argument("--max-n", type=int, default=9)
    ap.add_argument("--max-states", type=int, default=2_000_000)
    ap.add_argument("--python-max-n", type=int, default=9, help="largest N run with the Python engine too")
    ap.add_argument("--reference-max-n", type=int, default=7, help="largest N run with the reference too")
    ap.add_argument("--child", nargs=3, metavar=("SPEC", "ENGINE", "MAX_STATES"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        spec, engine, limit = args.child
        if engine not in ENGINES:
            raise SystemExit(f"engine {engine!r}: use one of {', '.join(ENGINES)}")
        print(json.dumps(explore_once(spec, engine, int(limit))))
        return

    print(
        "| spec | states | stable | transitions | native s | native stable/s | native B/stable "
        "| engine B/stable | python s | python stable/s | python B/stable | native ÷ python "
        "| ref s | ref stable/s | complete |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    cases = ([("door opening", "door")] if DOOR.exists() else []) + [
        (f"tidy-up N={n}", f"tidy:{n}") for n in range(args.min_n, args.max_n + 1)
    ]
    for name, spec in cases:
        nat = in_child(spec, "native", args.max_states)
        stable = _num(nat, "stable")
        cols = [
            f"{int(_num(nat, 'states')):,}",
            f"{int(stable):,}",
            f"{int(_num(nat, 'transitions')):,}",
            *_cells(nat, stable),
            f"{_num(nat, 'engine_bytes') / max(stable, 1):,.0f}",
        ]
        n = int(spec.split(":")[1]) if spec.startswith("tidy:") else 0
        for engine, limit, width in (("python", args.python_max_n, 4), ("ref", args.reference_max_n, 2)):
            if n > limit:
                cols += ["–"] * width
                continue
            other = in_child(spec, engine, args.max_states)
            if (other["states"], other["transitions"]) != (nat["states"], nat["transitions"]):
                raise SystemExit(f"{name}: the native and the {engine} explorer disagree: {nat} vs {other}")
            cols += _cells(other, stable)[: width - 1 if engine == "python" else width]
            if engine == "python":
                cols.append(f"{_num(other, 'seconds') / max(_num(nat, 'seconds'), 1e-9):.1f}x")
        cols.append("yes" if nat["complete"] else "no")
        print(f"| {name} | " + " | ".join(cols) + " |", flush=True)
        if not nat["complete"]:
            print(f"\n(stopped: {name} reached --max-states {args.max_states:,}; larger N skipped)")
            break


if __name__ == "__main__":
    main()
