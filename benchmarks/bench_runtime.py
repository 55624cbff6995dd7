"""Benchmarks of the embedded runtime (``dcagen.runtime``): prints markdown tables.

    python -m benchmarks.bench_runtime [--quick]

1. per-event supervisor overhead: one controller event and its whole reaction, in a
   flat group (``,`` nothing restarts; ``:;`` one stop-free restart per event);
2. preemption latency: from the winner's ``done`` to the last ``stop``, for trees of
   depth 1…10 and 10…10,000 controllers (``w # (everything else)``);
3. start-up time (create + two-phase init/confirm + run signal) of trees of 50 and
   1,000 processes;
4. events per second as the tree grows, and how many reach the root's supervisor
   (each event is handled by its own group's supervisor: the rate should stay flat).

Controllers are puppets ended by the benchmark itself (no timers), so the numbers are
the runtime's own cost. Wall-clock time on this machine; no assertion anywhere.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable, Sequence

from dcagen.runtime import (
    Controller,
    ControllerTypeDecl,
    Deployment,
    GroupTypeDecl,
    InstanceDecl,
    Leaf,
    Node,
    Op,
    Runtime,
    SimClock,
    Term,
    TraceEvent,
)


class Puppet(Controller):
    """Does nothing; the benchmark ends it."""


def _chain(op: Op, terms: list[Term]) -> Term:
    return terms[0] if len(terms) == 1 else Node(op, tuple(terms))


class TreeBuilder:
    """Builds deployments programmatically (no front end): groups and puppet controllers."""

    def __init__(self) -> None:
        self.instances: list[InstanceDecl] = []
        self.groups: list[GroupTypeDecl] = []
        self.n_types = 0

    def group(self, path: str, parent: str | None, kids: list[tuple[str, str]], term: Term | None) -> None:
        self.n_types += 1
        tname = f"G{self.n_types}"
        self.groups.append(
            GroupTypeDecl(
                tname, (), tuple((k, "Puppet" if kind == "c" else "(group)") for k, kind in kids), term
            )
        )
        self.instances.append(InstanceDecl(path, tname, "group", "h", (), parent))

    def controller(self, path: str, parent: str) -> None:
        self.instances.append(InstanceDecl(path, "Puppet", "controller", "h", (), parent))

    def deployment(self, root: str) -> Deployment:
        return Deployment(root, tuple(self.instances), tuple(self.groups), (ControllerTypeDecl("Puppet"),))


def _runtime(dep: Deployment, sinks: list[Callable[[TraceEvent], None]] | None = None) -> Runtime:
    return Runtime(dep, {"Puppet": Puppet}, clock=SimClock(), sinks=sinks or [])


# ---------------------------------------------------------------- 1. per-event overhead
def flat(n: int, op: Op) -> Deployment:
    b = TreeBuilder()
    kids = [(f"c{i}", "c") for i in range(n)]
    if op is Op.REC:
        term: Term = Node(Op.REC, (Leaf("c0"), Leaf("c1")))
        kids = kids[:2]
    else:
        term = _chain(op, [Leaf(k) for k, _ in kids])
    b.group("main", None, kids, term)
    for k, _ in kids:
        b.controller(f"main.{k}", "main")
    return b.deployment("main")


def bench_event_overhead(quick: bool) -> list[tuple[str, str, str]]:
    rows = []
    n = 2_000 if quick else 20_000
    for label, op in (("`,` (no restart)", Op.PAR), ("`;` (one start per event)", Op.SEQ)):
        dep = flat(n, op)
        rt = _runtime(dep)
        rt.recorder.events = []  # keep the default recorder from growing the cost
        rt.init()
        rt.start()
        procs = [rt.controllers[f"main.c{i}"] for i in range(n)]
        with _NoGc():
            t0 = time.perf_counter()
            for p in procs:
                p.end(True)
            dt = time.perf_counter() - t0
        rows.append((label, f"{n}", f"{dt / n * 1e6:.1f}"))
    dep = flat(2, Op.REC)
    rt = _runtime(dep)
    rt.init()
    rt.start()
    a, b = rt.controllers["main.c0"], rt.controllers["main.c1"]
    m = n
    with _NoGc():
        t0 = time.perf_counter()
        for _ in range(m // 2):
            a.end(True)
            b.end(True)
        dt = time.perf_counter() - t0
    rows.append(("`a :; b` (a start per event)", f"{m}", f"{dt / m * 1e6:.1f}"))
    return rows


# ---------------------------------------------------------------- 2. preemption latency
def preemption_tree(depth: int, n_ctrl: int) -> Deployment:
    """``main = w # g1``; ``g_k = (its share of controllers , g_{k+1})``; depth = nesting of groups."""
    b = TreeBuilder()
    per = [n_ctrl // depth + (1 if i < n_ctrl % depth else 0) for i in range(depth)]
    b.group("main", None, [("w", "c"), ("g1", "g")], Node(Op.DIS, (Leaf("w"), Leaf("g1"))))
    b.controller("main.w", "main")
    path = "main.g1"
    parent = "main"
    for k in range(depth):
        kids = [(f"c{i}", "c") for i in range(per[k])]
        leaves: list[Term] = [Leaf(c) for c, _ in kids]
        if k + 1 < depth:
            kids.append((f"g{k + 2}", "g"))
            leaves.append(Leaf(f"g{k + 2}"))
        if not leaves:
            leaves = [Leaf("pad")]
            kids = [("pad", "c")]
        b.group(path, parent, kids, _chain(Op.PAR, leaves))
        for c, kind in kids:
            if kind == "c":
                b.controller(f"{path}.{c}", path)
        parent, path = path, f"{path}.g{k + 2}"
    return b.deployment("main")


def bench_preemption(quick: bool) -> list[tuple[str, str, str, str]]:
    rows = []
    cases = [(d, 100) for d in (1, 2, 5, 10)] + [(5, n) for n in (10, 100, 1_000, 10_000)]
    if quick:
        cases = [(d, 100) for d in (1, 10)] + [(5, n) for n in (10, 1_000)]
    for depth, n in cases:
        samples = []
        for _ in range(3 if n >= 1000 else 7):
            dep = preemption_tree(depth, n)
            last_stop = [0.0]

            def sink(ev: TraceEvent, last_stop: list[float] = last_stop) -> None:
                if ev.kind.value == "stop":
                    last_stop[0] = time.perf_counter()

            rt = _runtime(dep, [sink])
            rt.init()
            rt.start()
            with _NoGc():
                t0 = time.perf_counter()
                rt.controllers["main.w"].end(True)
                samples.append(last_stop[0] - t0)
        med = statistics.median(samples)
        rows.append((f"{depth}", f"{n}", f"{med * 1e3:.2f}", f"{med / n * 1e6:.2f}"))
    return rows


# ---------------------------------------------------------------- 3. start-up
def balanced_tree(n_processes: int, fanout: int = 5) -> Deployment:
    """A tree of groups (fan-out ``fanout``) with controllers at the leaves, ``n_processes`` instances."""
    b = TreeBuilder()
    count = 0
    queue: list[tuple[str, str | None]] = [("main", None)]
    plan: dict[str, list[tuple[str, str]]] = {}
    order: list[tuple[str, str | None]] = []
    count = 1
    while queue:
        path, parent = queue.pop(0)
        order.append((path, parent))
        kids: list[tuple[str, str]] = []
        for i in range(fanout):
            if count >= n_processes:
                break
            count += 1
            kids.append((f"n{i}", "?"))
        plan[path] = kids
        for k, _ in kids:
            queue.append((f"{path}.{k}", path))
    # A node with children is a group; a node without is a controller.
    for path, parent in order:
        kids = plan[path]
        if kids or parent is None:
            typed = [(k, "g" if plan[f"{path}.{k}"] else "c") for k, _ in kids]
            term = _chain(Op.PAR, [Leaf(k) for k, _ in typed]) if typed else None
            b.group(path, parent, typed, term)
        else:
            assert parent is not None
            b.controller(path, parent)
    return b.deployment("main")


def bench_startup(quick: bool) -> list[tuple[str, str, str, str, str]]:
    rows = []
    for n in (50, 1_000) if quick else (50, 1_000, 10_000):
        samples = []
        for _ in range(5):
            dep = balanced_tree(n)
            with _NoGc():
                t0 = time.perf_counter()
                rt = _runtime(dep)
                t1 = time.perf_counter()
                rt.init()
                t2 = time.perf_counter()
                rt.start()
                t3 = time.perf_counter()
            samples.append((t1 - t0, t2 - t1, t3 - t2))
        c, i, s = (statistics.median(x) for x in zip(*samples, strict=True))
        rows.append((f"{n}", f"{len(dep.groups())}", f"{c * 1e3:.2f}", f"{i * 1e3:.2f}", f"{s * 1e3:.2f}"))
    return rows


# ---------------------------------------------------------------- 4. throughput as the tree grows
def loop_tree(n_groups: int) -> Deployment:
    """``main = (g0, g1, ...)``, each ``g_i = a :; b``: events stay inside their group."""
    b = TreeBuilder()
    b.group(
        "main",
        None,
        [(f"g{i}", "g") for i in range(n_groups)],
        _chain(Op.PAR, [Leaf(f"g{i}") for i in range(n_groups)]),
    )
    for i in range(n_groups):
        p = f"main.g{i}"
        b.group(p, "main", [("a", "c"), ("b", "c")], Node(Op.REC, (Leaf("a"), Leaf("b"))))
        b.controller(f"{p}.a", p)
        b.controller(f"{p}.b", p)
    return b.deployment("main")


def bench_throughput(quick: bool) -> list[tuple[str, str, str, str]]:
    rows = []
    events = 20_000 if quick else 100_000
    for g in (1, 10, 100, 1_000) if quick else (1, 10, 100, 1_000, 5_000):
        dep = loop_tree(g)
        rt = _runtime(dep)
        rt.recorder.events = []
        rt.init()
        rt.start()
        root = rt.supervisors["main"]
        rt.recorder.events.clear()
        procs = [(rt.controllers[f"main.g{i}.a"], rt.controllers[f"main.g{i}.b"]) for i in range(g)]
        before = root.events_handled
        with _NoGc():
            t0 = time.perf_counter()
            k = 0
            while k < events:
                for a, b in procs:
                    a.end(True)
                    b.end(True)
                    k += 2
                    if k >= events:
                        break
                rt.recorder.events.clear()
            dt = time.perf_counter() - t0
        rows.append((f"{g}", f"{3 * g + 1}", f"{events / dt:,.0f}", f"{root.events_handled - before}"))
    return rows


class _NoGc:
    """Timed sections run without the cyclic garbage collector (as ``timeit`` does): its
    pauses grow with the number of live objects and would blur what the runtime costs."""

    def __enter__(self) -> None:
        gc.collect()
        gc.disable()

    def __exit__(self, *exc: object) -> None:
        gc.enable()


def _table(head: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run)")
    args = ap.parse_args(argv)
    print("### Per-event supervisor overhead\n")
    print(_table(("term", "events", "µs / event"), bench_event_overhead(args.quick)))
    print("\n### Preemption latency (winner's event -> last stop)\n")
    print(_table(("depth", "controllers stopped", "latency (ms)", "µs / stop"), bench_preemption(args.quick)))
    print("\n### Start-up (create, two-phase init + confirm, run signal)\n")
    print(
        _table(
            ("processes", "supervisors", "create (ms)", "init+confirm (ms)", "run signal (ms)"),
            bench_startup(args.quick),
        )
    )
    print("\n### Events per second as the tree grows\n")
    print(_table(("groups", "processes", "events / s", "events at the root"), bench_throughput(args.quick)))


if __name__ == "__main__":
    main()
