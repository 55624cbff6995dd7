"""Zenoh transport vs embedded transport: latencies and throughput, printed as a table.

    .venv/bin/python benchmarks/bench_dist.py [--n 500]

* control hop: one ``request`` (e.g. ``Start``) to an endpoint in another node and its reply
  (the embedded transport: a direct call);
* event hop: a controller's ``done`` put to its supervisor in another node, until the
  supervisor's ``on_report`` runs (embedded: queued on the clock, then delivered);
* connection latency and throughput: ``publish`` on an output until ``deliver`` on the
  connected input of another node;
* preemption across 3 hosts: a controller process crashes on hostC, until the
  supervisor on hostA has stopped the other side of ``a # c`` (hostB) — wall clock,
  three loopback routers, one process per instance (embedded: ``fail()`` to ``stop``).

Loopback only (tcp/127.0.0.1). Numbers are medians unless marked otherwise.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcagen.dist.deploy import zenoh_config  # noqa: E402
from dcagen.dist.zenoh_transport import ZenohTransport  # noqa: E402
from dcagen.runtime import EmbeddedTransport, WallClock  # noqa: E402
from dcagen.runtime.messages import Init, Ready, Reply, Report, Request, Start, Started  # noqa: E402
from dcagen.runtime.transport import Transport  # noqa: E402


class Echo:
    def __init__(self) -> None:
        self.reports: list[float] = []
        self.on: Callable[[], None] | None = None

    def handle(self, msg: Request) -> Reply:
        return Started(msg.target) if isinstance(msg, Start) else Ready(msg.target)

    def on_report(self, msg: Report) -> None:
        self.reports.append(time.perf_counter())
        if self.on is not None:
            self.on()


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pair() -> tuple[Transport, Transport, Echo, Callable[[], None]]:
    port = _free_port()
    router = zenoh.open(zenoh_config("router", [f"tcp/127.0.0.1:{port}"], []))
    sa = zenoh.open(zenoh_config("client", [], [f"tcp/127.0.0.1:{port}"]))
    sb = zenoh.open(zenoh_config("client", [], [f"tcp/127.0.0.1:{port}"]))
    ca, cb = WallClock(keep_alive=True), WallClock(keep_alive=True)
    a = ZenohTransport(sa, "bench", "a", ca, local={"a", "a.src"})
    b = ZenohTransport(sb, "bench", "b", cb, local={"b", "b.dst"})
    for t in (a, b):
        t.declare_connection_set("s", [("a.src.Out", "b.dst.In")])
    echo = Echo()
    a.bind("a", Echo())
    b.bind("b", echo)
    stop = threading.Event()
    tb = threading.Thread(target=lambda: cb.run(stop=stop.is_set), daemon=True)
    tb.start()
    a.wait_alive(["b"], 5.0)

    def close() -> None:
        stop.set()
        cb.halt()
        tb.join(2)
        for t in (a, b):
            t.close()
        for s in (sa, sb, router):
            s.close()

    return a, b, echo, close


def _embedded() -> tuple[EmbeddedTransport, Echo, WallClock]:
    clock = WallClock()
    t = EmbeddedTransport(clock)
    e = Echo()
    t.bind("b", e)
    t.declare_connection_set("s", [("a.src.Out", "b.dst.In")])
    return t, e, clock


def control_hop(n: int) -> tuple[float, float]:
    a, _, _, close = _pair()
    zs = []
    for i in range(n):
        t0 = time.perf_counter()
        a.request("b", Init("b")) if i % 2 else a.request("b", Start("b", i))
        zs.append(time.perf_counter() - t0)
    close()
    et, _, _ = _embedded()
    es = []
    for i in range(n):
        t0 = time.perf_counter()
        et.request("b", Start("b", i))
        es.append(time.perf_counter() - t0)
    return statistics.median(es), statistics.median(zs)


def event_hop(n: int) -> tuple[float, float]:
    a, _, echo, close = _pair()
    zs = []
    for i in range(n):
        k = len(echo.reports)
        t0 = time.perf_counter()
        a.event("b", Report("a.x", i, 1))
        while len(echo.reports) == k:
            time.sleep(0)
        zs.append(echo.reports[-1] - t0)
    close()
    et, e, clock = _embedded()
    es = []
    for i in range(n):
        t0 = time.perf_counter()
        et.event("b", Report("a.x", i, 1))
        clock.run()
        es.append(e.reports[-1] - t0)
    return statistics.median(es), statistics.median(zs)


def connection(n: int) -> tuple[tuple[float, float], tuple[float, float]]:
    a, b, _, close = _pair()
    got: list[float] = []
    b.subscribe("b.dst.In", lambda v: got.append(time.perf_counter()))
    a.set_active("s", True)
    lat = []
    for i in range(min(n, 300)):
        k = len(got)
        t0 = time.perf_counter()
        a.publish("a.src.Out", i)
        while len(got) == k:
            time.sleep(0)
        lat.append(got[-1] - t0)
    got.clear()
    m = n * 20
    t0 = time.perf_counter()
    for i in range(m):
        a.publish("a.src.Out", i)
    deadline = time.monotonic() + 10
    while len(got) < m and time.monotonic() < deadline:
        time.sleep(0.001)
    z_thr = len(got) / (time.perf_counter() - t0)
    close()
    et, _, _ = _embedded()
    eg: list[float] = []
    et.subscribe("b.dst.In", lambda v: eg.append(time.perf_counter()))
    et.set_active("s", True)
    el = []
    for i in range(300):
        t0 = time.perf_counter()
        et.publish("a.src.Out", i)
        el.append(eg[-1] - t0)
    t0 = time.perf_counter()
    for i in range(m):
        et.publish("a.src.Out", i)
    e_thr = m / (time.perf_counter() - t0)
    return (statistics.median(el), statistics.median(lat)), (e_thr, z_thr)


def preemption() -> tuple[float, float]:
    """Crash of main.c (hostC) -> stop(main.a) (hostB, by the root on hostA)."""
    from dcagen.dist.run import LocalLauncher, run_distributed

    tests = ROOT / "tests" / "dist"
    tmp = Path(tempfile.mkdtemp(prefix="dca-bench-"))
    lines = ['system = "bench"', 'runner_host = "hostA"', "lease_ms = 1000"]
    for h in ("hostA", "hostB", "hostC"):
        lines.append(f'[hosts.{h}]\nlisten = ["tcp/127.0.0.1:{_free_port()}"]')
    (tmp / "deploy.toml").write_text("\n".join(lines) + "\n")
    os.environ["DCA_TEST_CRASH"] = "main.c"
    os.environ["DCA_TEST_CRASH_FILE"] = str(tmp / "crash")
    launcher = LocalLauncher()
    try:
        res = run_distributed(
            str(tests / "fault.dca"), str(tmp / "deploy.toml"), str(tests / "dist_controllers.py"),
            launcher=launcher, until=30.0,
        )  # fmt: skip
    finally:
        launcher.close()
        del os.environ["DCA_TEST_CRASH"]
    crashed = float((tmp / "crash").read_text())
    stop = next(e for e in res.trace if e.label == "stop(main.a)")
    z = res.epoch + stop.time - crashed
    # embedded: fail() of c to stop(a), one process, wall clock
    sys.path.insert(0, str(tests))
    from dcagen.dist.node import build_deployment, controller_table
    from dcagen.runtime import Runtime

    dep = build_deployment(str(tests / "fault.dca"), None)
    rt = Runtime(dep, controller_table(str(tests / "dist_controllers.py"), dep), clock=WallClock())
    rt.init()
    rt.start()
    t0 = time.perf_counter()
    rt.controllers["main.c"].end(False, reason="crash")
    rt.clock.run(stop=lambda: rt.ended)
    e = time.perf_counter() - t0
    return e, z


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=500)
    args = p.parse_args()
    rows: list[tuple[str, str, str]] = []
    us = 1e6
    e, z = control_hop(args.n)
    rows.append(("control hop (request + reply)", f"{e * us:.1f} µs", f"{z * us:.0f} µs"))
    e, z = event_hop(args.n)
    rows.append(("event latency per supervisor hop", f"{e * us:.1f} µs", f"{z * us:.0f} µs"))
    (el, zl), (et, zt) = connection(args.n)
    rows.append(("connection latency (push)", f"{el * us:.1f} µs", f"{zl * us:.0f} µs"))
    rows.append(("connection throughput (push)", f"{et:,.0f} msg/s", f"{zt:,.0f} msg/s"))
    e, z = preemption()
    rows.append(("preemption across 3 hosts (crash → stop)", f"{e * 1e3:.2f} ms", f"{z * 1e3:.1f} ms"))
    w = max(len(r[0]) for r in rows)
    print(f"| {'measure':<{w}} | embedded | Zenoh (loopback) |")
    print(f"|{'-' * (w + 2)}|----------|------------------|")
    for name, a, b in rows:
        print(f"| {name:<{w}} | {a} | {b} |")


if __name__ == "__main__":
    main()
