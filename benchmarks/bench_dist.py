"""Zenoh transport vs embedded transport: latencies and throughput, printed as a table.

    .venv/bin/python benchmarks/bench_dist.py [--n 500]

* control hop: one ``request`` (e.g. ``Start``) to an endpoint in another node and its reply
  (the embedded transport: a direct call);
* event hop: a controller's ``done`` put to its supervisor in another node, until the
  supervisor's ``on_report`` runs (embedded: queued on the clock, then delivered);
* raw Zenoh one-way latency: a ``put`` of a client until the subscriber callback of another
  client of the same router — the floor an event hop stands on;
* the event hop and raw Zenoh both over plaintext tcp (``--insecure``) and over mutual TLS
  with the routers' access control (the default), in the same run;
* connection latency and throughput: ``publish`` on an output until ``deliver`` on the
  connected input of another node;
* preemption across 3 hosts: a controller process crashes on hostC, until the
  supervisor on hostA has stopped the other side of ``a # c`` (hostB) — wall clock,
  three loopback routers, one process per instance (embedded: ``fail()`` to ``stop``);
* faults (the README's claims; ``--runs`` runs each, median and worst): a controller
  process crash until its supervisor's ``fail(c)``; a host's executer (its router, with
  its nodes) killed, and frozen with SIGSTOP, until ``fail(c)`` of the node on it — three
  executers on loopback, lease 1 s. tests/dist checks the same faults with a margin for a
  loaded CI machine; the figures are these.

Loopback only (127.0.0.1). Numbers are medians unless marked otherwise.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcagen.dist import keys  # noqa: E402
from dcagen.dist.acl import Placement  # noqa: E402
from dcagen.dist.deploy import DeployConfig, load_deploy  # noqa: E402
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


def _deploy(tmp: Path, tls: bool, hosts: tuple[str, ...] = ("hostA", "hostB", "hostC")) -> Path:
    """A loopback deployment file: mutual TLS with fresh keys in ``tmp/tls``, or plaintext."""
    proto = "tls" if tls else "tcp"
    lines = ['system = "bench"', f'runner_host = "{hosts[0]}"', "lease_ms = 1000"]
    for h in hosts:
        lines.append(f'[hosts.{h}]\nlisten = ["{proto}/127.0.0.1:{_free_port()}"]')
    if tls:
        keys.init_ca(tmp / "tls")
        for h in hosts:
            keys.issue(tmp / "tls", h, addresses=["127.0.0.1"])
        lines.append('[tls]\ndir = "tls"')
    (tmp / "deploy.toml").write_text("\n".join(lines) + "\n")
    return tmp / "deploy.toml"


def _star(tls: bool) -> tuple[DeployConfig, zenoh.Session, zenoh.Session, zenoh.Session]:
    """hostA's router (the hub) with a client of hostA and one of hostB at it."""
    tmp = Path(tempfile.mkdtemp(prefix="dca-bench-"))
    cfg = load_deploy(_deploy(tmp, tls, ("hostA", "hostB")), insecure=not tls)
    router = cfg.open_router("hostA")
    sa = zenoh.open(cfg.client_config("hostA"))
    cb = cfg.client_config("hostA")  # hostB's certificate, at hostA's router
    if tls:
        from dcagen.dist.tls import apply_tls

        apply_tls(cb, cfg.tls_files("hostB"), listen=False)
    sb = zenoh.open(cb)
    return cfg, router, sa, sb


def _pair(tls: bool = True) -> tuple[Transport, Transport, Echo, Callable[[], None]]:
    _, router, sa, sb = _star(tls)
    ca, cb = WallClock(keep_alive=True), WallClock(keep_alive=True)
    hosts = {"": "hostA", "a": "hostA", "a.src": "hostA", "a.x": "hostA", "b": "hostB", "b.dst": "hostB"}
    parents = {"a": "", "a.src": "a", "a.x": "b", "b": "", "b.dst": "b"}
    sets = {"s": "b"}
    a = ZenohTransport(sa, "bench/r1", "a", ca, local={"a", "a.src"},
                       placement=Placement("hostA", "hostA", hosts, parents, sets))  # fmt: skip
    b = ZenohTransport(sb, "bench/r1", "b", cb, local={"b", "b.dst"},
                       placement=Placement("hostB", "hostA", hosts, parents, sets))  # fmt: skip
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


def raw_one_way(n: int, tls: bool) -> float:
    """A put of one client until the subscriber callback of another, through one router."""
    _, router, sa, sb = _star(tls)
    got: list[float] = []
    pub = sa.declare_publisher("dca/bench/r1/ev/hostA/raw")  # a key hostA may put on
    sub = sb.declare_subscriber("dca/bench/r1/ev/hostA/raw", lambda s: got.append(time.perf_counter()))
    time.sleep(0.3)
    xs = []
    for _ in range(n):
        k = len(got)
        t0 = time.perf_counter()
        pub.put(b"{}")
        deadline = time.monotonic() + 2
        while len(got) == k and time.monotonic() < deadline:
            time.sleep(0)
        if len(got) > k:
            xs.append(got[-1] - t0)
    sub.undeclare()
    pub.undeclare()
    for s in (sa, sb, router):
        s.close()
    return statistics.median(xs)


def lockstep_tick(n: int) -> float:
    """Wall seconds per tick of lock-step time with two idle members (on hostB) and the
    master (hostA) at hostA's router over TLS: the floor a tick costs, before any work."""
    from dcagen.dist.lockstep import LockstepClock, TimeMaster

    _, router, sa, sb = _star(True)
    master = TimeMaster(sa, "bench")
    members = [LockstepClock(sb, "bench", f"hostB/r1/m{i}") for i in range(2)]
    time.sleep(0.3)  # the members' subscriptions reach the router
    master.publish(0, 0.0)
    for m in members:
        m.connect(5.0)
    members[0].release()
    until = n * 0.02
    threads = [threading.Thread(target=m.run, kwargs={"until": until}, daemon=True) for m in members]
    for t in threads:
        t.start()
    t0, k = time.perf_counter(), 0
    while k < n and master.failure is None:
        if master.wait(0.05):
            k += 1
            master.publish(k, k * 0.02)
    per = (time.perf_counter() - t0) / max(k, 1)
    for t in threads:
        t.join(5)
    for m in members:
        m.close()
    master.close()
    for s in (sa, sb, router):
        s.close()
    return per


def event_hop(n: int, tls: bool = True) -> tuple[float, float]:
    a, _, echo, close = _pair(tls)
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
    b.set_active("s", True)  # the set's owner (group b, on hostB) switches it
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


def preemption() -> tuple[float, float, float]:
    """Crash of main.c (hostC) -> stop(main.a) (hostB, by the root on hostA): embedded and
    Zenoh, and the crash -> fail(main.c) delay of the Zenoh run."""
    from dcagen.dist.run import LocalLauncher, run_distributed

    tests = ROOT / "tests" / "dist"
    tmp = Path(tempfile.mkdtemp(prefix="dca-bench-"))
    _deploy(tmp, tls=True)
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
    fail = next(e for e in res.trace if e.label == "fail(main.c)")
    z = res.epoch + stop.time - crashed
    to_fail = res.epoch + fail.time - crashed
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
    return e, z, to_fail


def host_loss(how: str) -> float:
    """hostC's executer is killed (``kill``) or frozen (``freeze``) mid-run: seconds from the
    fault to fail(main.c), the instance on it. Three executers on loopback, lease 1 s."""
    from dcagen.dist.executer import ExecuterLauncher
    from dcagen.dist.run import run_distributed

    tests = ROOT / "tests" / "dist"
    from dcagen.dist.auth import write_deploy_keys

    tmp = Path(tempfile.mkdtemp(prefix="dca-bench-"))
    deploy = _deploy(tmp, tls=True)
    write_deploy_keys(tmp / "keys", ("hostA", "hostB", "hostC"))
    with open(deploy, "a") as fh:
        fh.write('[executers]\nkeys_dir = "keys"\n')
    procs: dict[str, subprocess.Popen[str]] = {}
    for h in ("hostA", "hostB", "hostC"):
        procs[h] = subprocess.Popen(
            [sys.executable, "-m", "dcagen.dist.executer", "--host", h, "--deploy", str(deploy),
             "--log-dir", str(tmp / f"logs-{h}"), "--state-dir", str(tmp / f"state-{h}"),
             "--allow-specs", str(tests), "--allow-controllers", str(tests),
             "--pass-env", "DCA_TEST_CRASH", "--pass-env", "DCA_TEST_CRASH_FILE"],
            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=tmp,
        )  # fmt: skip
    t_fault: list[float] = []
    victim = procs["hostC"]

    def fault(_t: object) -> None:
        def later() -> None:
            time.sleep(0.4)
            t_fault.append(time.time())
            os.kill(victim.pid, signal.SIGKILL if how == "kill" else signal.SIGSTOP)

        threading.Thread(target=later, daemon=True).start()

    try:
        for p in procs.values():
            assert p.stderr is not None and "ready" in p.stderr.readline()
        launcher = ExecuterLauncher(load_deploy(str(deploy)))
        try:
            res = run_distributed(
                str(tests / "fault.dca"), str(deploy), str(tests / "dist_controllers.py"),
                launcher=launcher, until=20.0, on_started=fault,
            )  # fmt: skip
        finally:
            launcher.close()
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    fail = next(e for e in res.trace if e.label == "fail(main.c)")
    return res.epoch + fail.time - t_fault[0]


def _spread(xs: list[float], unit: float, fmt: str, suffix: str) -> str:
    return f"{statistics.median(xs) * unit:{fmt}}{suffix} (worst {max(xs) * unit:{fmt}}{suffix})"


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=500)
    p.add_argument("--runs", type=int, default=5, help="runs of each fault measure")
    p.add_argument("--hops-only", action="store_true", help="only the hop latencies (no faults)")
    args = p.parse_args()
    rows: list[tuple[str, str, str]] = []
    us = 1e6
    e, z = control_hop(args.n)
    rows.append(("control hop (request + reply)", f"{e * us:.1f} µs", f"{z * us:.0f} µs"))
    raw_tcp, raw_tls = raw_one_way(args.n, tls=False), raw_one_way(args.n, tls=True)
    e, z_tcp = event_hop(args.n, tls=False)
    _, z = event_hop(args.n, tls=True)
    rows.append(("raw Zenoh one-way, tcp (put → callback)", "—", f"{raw_tcp * us:.0f} µs"))
    rows.append(("raw Zenoh one-way, TLS + ACL", "—", f"{raw_tls * us:.0f} µs"))
    rows.append(("event hop, tcp (--insecure)", f"{e * us:.1f} µs", f"{z_tcp * us:.0f} µs"))
    rows.append(("event hop, TLS + ACL (the default)", f"{e * us:.1f} µs", f"{z * us:.0f} µs"))
    rows.append(("event hop TLS / raw one-way tcp (target ≤ 1.3)", "—", f"{z / raw_tcp:.2f}×"))
    rows.append(("event hop TLS / raw one-way TLS", "—", f"{z / raw_tls:.2f}×"))
    if args.hops_only:
        _print(rows)
        return
    (el, zl), (et, zt) = connection(args.n)
    rows.append(("connection latency (push)", f"{el * us:.1f} µs", f"{zl * us:.0f} µs"))
    rows.append(("connection throughput (push)", f"{et:,.0f} msg/s", f"{zt:,.0f} msg/s"))
    tick = lockstep_tick(args.n)
    rows.append(("lock-step tick, 2 idle members (TLS + ACL)", "—", f"{tick * 1e3:.2f} ms"))
    pre = [preemption() for _ in range(args.runs)]
    e, z = statistics.median(p[0] for p in pre), statistics.median(p[1] for p in pre)
    rows.append(("preemption across 3 hosts (crash → stop)", f"{e * 1e3:.2f} ms", f"{z * 1e3:.1f} ms"))
    rows.append(("controller crash → fail(x)", "—", _spread([p[2] for p in pre], 1e3, ".1f", " ms")))
    kill = [host_loss("kill") for _ in range(args.runs)]
    rows.append(("killed host → fail of its instances", "—", _spread(kill, 1e3, ".0f", " ms")))
    freeze = [host_loss("freeze") for _ in range(args.runs)]
    rows.append(("frozen host → fail (lease 1 s)", "—", _spread(freeze, 1.0, ".2f", " s")))
    _print(rows)


def _print(rows: list[tuple[str, str, str]]) -> None:
    w = max(len(r[0]) for r in rows)
    print(f"| {'measure':<{w}} | embedded | Zenoh (loopback) |")
    print(f"|{'-' * (w + 2)}|----------|------------------|")
    for name, a, b in rows:
        print(f"| {name:<{w}} | {a} | {b} |")


if __name__ == "__main__":
    main()
