"""Parse benchmark: time :func:`semantics.parse.parse` on large generated specs.

Run ``python -m benchmarks.bench_parse``; it prints a markdown table (median of 5 runs).
:func:`generate_spec` is also used by the lead's parse+elaborate benchmark.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable

N_CONTROLLER_TYPES = 10
GROUP_SIZE = 10


def _controllers() -> list[str]:
    out = []
    for j in range(N_CONTROLLER_TYPES):
        term = ("terminates", "may terminate", "runs forever")[j % 3] if j else "terminates"
        fail = " may fail;" if j % 4 == 3 else ""
        out.append(f"controller C{j}(h) {{ inputs In; outputs Out; {term}; needs In;{fail} }}")
    return out


def _term(names: list[str]) -> str:
    """A term over ``names`` mixing every operator, each name once."""
    ops = [", ", " ; ", " # ", " : ", " :; "]
    parts: list[str] = []
    for i in range(0, len(names), 2):
        pair = names[i : i + 2]
        parts.append(f"({pair[0]}{ops[(i // 2) % 5]}{pair[1]})" if len(pair) == 2 else pair[0])
    return ", ".join(parts)


def generate_spec(n_instances: int) -> str:
    """A valid spec with ``n_instances`` instance declarations in total.

    Leaf groups hold :data:`GROUP_SIZE` controller instances (a chain of connection sets,
    each activated in the term); upper groups hold :data:`GROUP_SIZE` group instances,
    level by level, up to one ``main``. Every type is instantiated exactly once, so the
    elaborated model has about ``n_instances`` instances (plus ``main``).
    """
    if n_instances < 1:
        raise ValueError("n_instances must be at least 1")
    lines = _controllers()
    remaining = n_instances
    level: list[str] = []  # group types of the current level
    g = 0
    # Leaf groups of controllers.
    while remaining > 0:
        k = min(GROUP_SIZE, remaining)
        remaining -= k
        name = f"Leaf{g}"
        g += 1
        body = [f"process {name}(h) {{", "    host(h)", "    instantiated_processes {"]
        body += [f"        c{i} instof C{(g + i) % N_CONTROLLER_TYPES}(h);" for i in range(k)]
        body.append("    }")
        body.append("    external_io { In = c0, In; Out = c" + str(k - 1) + ", Out; }")
        for i in range(k - 1):
            body.append(f"    internal_connections(c{i}, l{i}) {{ c{i}, Out -> c{i + 1}, In; }}")
        labelled = [f"c{i}[l{i}]" if i < k - 1 else f"c{i}" for i in range(k)]
        body.append(f"    internal_event_actions {{ {_term(labelled)} }}")
        body.append("}")
        lines.append("\n".join(body))
        level.append(name)
    # Upper levels of groups, until one group is left.
    depth = 0
    while len(level) > 1:
        depth += 1
        upper: list[str] = []
        for start in range(0, len(level), GROUP_SIZE):
            members = level[start : start + GROUP_SIZE]
            name = f"Group{depth}_{start // GROUP_SIZE}"
            body = [f"process {name}(h) {{", "    host(h)", "    instantiated_processes {"]
            body += [f"        g{i} instof {m}(h);" for i, m in enumerate(members)]
            body.append("    }")
            for i in range(len(members) - 1):
                body.append(f"    internal_connections(g{i}, w{i}) {{ g{i}, Out -> g{i + 1}, In; }}")
            labelled = [f"g{i}[w{i}]" if i < len(members) - 1 else f"g{i}" for i in range(len(members))]
            body.append(f"    internal_event_actions {{ {', '.join(labelled)} }}")
            body.append("}")
            lines.append("\n".join(body))
            upper.append(name)
        level = upper
    lines.append(
        "process main() {\n"
        "    instantiated_processes {\n"
        f'        top instof {level[0]}("localhost");\n'
        "    }\n"
        "    internal_event_actions { top }\n"
        "}"
    )
    return "\n\n".join(lines) + "\n"


def _median_times(fn: Callable[[], object], repeat: int = 5) -> tuple[float, float]:
    """Median wall-clock and median CPU time of ``repeat`` calls (CPU time is the steadier
    number on a shared machine)."""
    wall, cpu = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def main(argv: list[str] | None = None) -> int:
    """Print a markdown table: parse time (median of 5) for several spec sizes."""
    from semantics.parse import parse

    sizes = [int(a) for a in (argv if argv is not None else sys.argv[1:])] or [100, 1000, 10_000]
    parse("")  # build the parser once, outside the timings
    print("| instances | bytes | lines | parse wall (s) | parse CPU (s) |")
    print("|---:|---:|---:|---:|---:|")
    for n in sizes:
        text = generate_spec(n)
        spec, diags = parse(text, "bench.dca")
        if spec is None:
            print(f"generated spec does not parse: {diags[0]}", file=sys.stderr)
            return 1
        wall, cpu = _median_times(lambda text=text: parse(text, "bench.dca"))  # type: ignore[misc]
        print(f"| {n} | {len(text.encode())} | {text.count(chr(10))} | {wall:.3f} | {cpu:.3f} |")
    print("\n(median of 5 runs each)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
