"""Front-end benchmark: parse + elaborate a generated spec of 10,000 instances.

Run ``python -m benchmarks.bench_frontend [N ...]``; it prints a markdown table with the
median of 5 runs of each phase (the target for 10,000 instances is under 2 s in all on
the project's 2-core machine). Two shapes:

* :func:`tree_spec`: groups of 10 controllers chained by connection sets, 10 groups per
  upper level with exported ports chained too, one ``main`` (like
  :func:`benchmarks.bench_parse.generate_spec`, whose upper levels connect ports that
  they do not export, so that it parses but does not elaborate);
* :func:`flat_spec`: one group with N controllers and a single N-leaf term, to check that
  elaboration stays linear in the size of one term.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable

GROUP = 10


def tree_spec(n: int) -> str:
    """A valid spec with ``n`` controller instances in a tree of groups of :data:`GROUP`."""
    lines = ["controller C(h) { inputs In; outputs Out; terminates; needs In; }"]
    level: list[str] = []
    remaining, g = n, 0
    while remaining > 0:
        k = min(GROUP, remaining)
        remaining -= k
        name = f"Leaf{g}"
        g += 1
        insts = " ".join(f"c{i} instof C(h);" for i in range(k))
        conns = " ".join(
            f"internal_connections(c{i}, l) {{ c{i}, Out -> c{i + 1}, In; }}" for i in range(k - 1)
        )
        term = " ; ".join(f"c{i}[l]" if i < k - 1 else f"c{i}" for i in range(k))
        lines.append(
            f"process {name}(h) {{ host(h) instantiated_processes {{ {insts} }} "
            f"external_io {{ In = c0, In; Out = c{k - 1}, Out; }} {conns} "
            f"internal_event_actions {{ {term} }} }}"
        )
        level.append(name)
    depth = 0
    while len(level) > 1:
        depth += 1
        upper: list[str] = []
        for start in range(0, len(level), GROUP):
            members = level[start : start + GROUP]
            name = f"Group{depth}_{start // GROUP}"
            k = len(members)
            insts = " ".join(f"g{i} instof {m}(h);" for i, m in enumerate(members))
            conns = " ".join(
                f"internal_connections(g{i}, w) {{ g{i}, Out -> g{i + 1}, In; }}" for i in range(k - 1)
            )
            term = ", ".join(f"g{i}[w]" if i < k - 1 else f"g{i}" for i in range(k))
            lines.append(
                f"process {name}(h) {{ instantiated_processes {{ {insts} }} "
                f"external_io {{ In = g0, In; Out = g{k - 1}, Out; }} {conns} "
                f"internal_event_actions {{ {term} }} }}"
            )
            upper.append(name)
        level = upper
    lines.append(
        f'process main() {{ instantiated_processes {{ top instof {level[0]}("h"); }} '
        "internal_event_actions { top } }"
    )
    return "\n".join(lines) + "\n"


def flat_spec(n: int) -> str:
    """One ``main`` with ``n`` controller instances and a term that names each once."""
    names = [f"c{i}" for i in range(n)]
    decls = "".join(f'        {x} instof C("h");\n' for x in names)
    conns = "".join(
        f"    internal_connections(c{i}, l) {{ c{i}, Out -> c{i + 1}, In; }}\n" for i in range(n - 1)
    )
    term = ", ".join(f"{x}[l]" if i < n - 1 else x for i, x in enumerate(names))
    return (
        "controller C(h) { inputs In; outputs Out; terminates; }\n"
        f"process main() {{\n    instantiated_processes {{\n{decls}    }}\n{conns}"
        f"    internal_event_actions {{ {term} }}\n}}\n"
    )


def _median(fn: Callable[[], object], repeat: int = 5) -> tuple[float, float]:
    """Median wall-clock and CPU seconds of ``repeat`` calls (CPU time is what to compare
    when the machine is shared: wall time then includes other processes' turns)."""
    walls, cpus = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def main(argv: list[str] | None = None) -> int:
    from semantics.elaborate import elaborate
    from semantics.frontend import load_text
    from semantics.parse import parse

    sizes = [int(a) for a in (argv if argv is not None else sys.argv[1:])] or [1_000, 10_000]
    parse("")  # build the parser outside the timings
    print("| spec | instances | parse (s) | elaborate (s) | `load_text`: both (s) | its CPU time (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    for shape, make in (("tree of groups", tree_spec), ("one flat group", flat_spec)):
        for n in sizes:
            text = make(n)
            spec, diags = parse(text, "bench.dca")
            if spec is None:
                print(f"generated spec does not parse: {diags[0]}", file=sys.stderr)
                return 1
            model, diags = elaborate(spec)
            if model is None:
                print(f"generated spec does not elaborate: {diags[0]}", file=sys.stderr)
                return 1
            t_parse, _ = _median(lambda text=text: parse(text, "bench.dca"))  # type: ignore[misc]
            t_elab, _ = _median(lambda spec=spec: elaborate(spec))  # type: ignore[misc]
            # load_text: parse + elaborate as the tools run them (garbage collector paused)
            total, cpu = _median(lambda text=text: load_text(text, "bench.dca"))  # type: ignore[misc]
            row = [shape, str(len(model.instances)), *(f"{t:.3f}" for t in (t_parse, t_elab, total, cpu))]
            print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
