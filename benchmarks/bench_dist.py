"""Zenoh transport vs embedded transport: latencies and throughput, printed as a table.

    .venv/bin/python benchmarks/bench_dist.py [--n 500]

* control hop: one ``request`` (e.g. ``Start``) to an endpoint in another node and its reply
  (the embedded transport: a direct call);
* event hop: a controller's ``done`` put to its supervisor in another node, until the
  supervisor's ``on_report`` runs (embedded: queued on the clock, then delivered);
* raw Zenoh one-way latency: a ``put`` of a client until the subscriber callback of another
  client of the same router — the floor an event hop stands on. Raw and hop are measured
  over the same sessions, sample by sample in turn, after a warm-up (median, p99 and their
  ratio), over plaintext tcp (``--insecure``) and over mutual TLS with the routers' access
  control (the default); ``--breakdown`` also stamps the moments of a hop;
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

Loopback only (127.0.0.1). Numbers are medians unless marked otherwise; the first line
printed is the machine's load average (latencies grow with it: compare ratios).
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
from typing import Any

import zenoh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcagen.dist import keys  # noqa: E402
from dcagen.dist.acl import Placement  # noqa: E402
from dcagen.dist.deploy import DeployConfig, load_deploy  # noqa: E402
from dcagen.dist.lockstep import NodeClock  # noqa: E402
from dcagen.dist.wire import encode  # noqa: E402
from dcagen.dist.zenoh_transport import ZenohTransport  # noqa: E402
from dcagen.runtime import EmbeddedTransport, WallClock  # noqa: E402
from dcagen.runtime.messages import Init, Ready, Reply, Report, Request, Start, Started  # noqa: E402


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


def _pair(tls: bool = True) -> tuple[ZenohTransport, ZenohTransport, Echo, Callable[[], None]]:
    _, router, sa, sb = _star(tls)
    ca, cb = NodeClock(), NodeClock()  # what make_clock gives a node on the wall clock
    hosts = {"": "hostA", "a": "hostA", "a.src": "hostA", "a.x": "hostA", "b": "hostB", "b.dst": "hostB"}
    parents = {"a": "", "a.src": "a", "a.x": "b", "b": "", "b.dst": "b"}
    sets = {"s": "b"}
    # As node.py makes them: a node that binds only supervisors lets them react to events on
    # Zenoh's threads (inline_events); a and b bind one supervisor each.
    groups = {"a", "b"}
    a = ZenohTransport(sa, "bench/r1", "a", ca, local={"a", "a.src"}, groups=groups, inline_events=True,
                       placement=Placement("hostA", "hostA", hosts, parents, sets))  # fmt: skip
    b = ZenohTransport(sb, "bench/r1", "b", cb, local={"b", "b.dst"}, groups=groups, inline_events=True,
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


RAW_KEY = "dca/bench/r1/ev/hostA/raw"  # a key hostA may put on, beside the event keys


def hop_latency(n: int, tls: bool, warmup: int = 200) -> tuple[list[float], list[float]]:
    """Raw Zenoh one-way and the event hop, over the same two sessions and router, sample by
    sample in turn (so that load on the machine colours both alike): ``(raw, hop)`` seconds.

    raw: a publisher's put of a payload as long as an event's record, until the subscriber
    callback of the other session; hop: ``event()`` of a controller's ``done`` in node a
    until the supervisor's ``on_report`` in node b (encode, put, the callback, decode, and
    the reaction: on that callback's thread when b's clock is idle, as in a node of
    supervisors, else after a handoff to b's clock thread). The caller waits on an event
    that either sets: it takes no CPU (a spinning waiter would compete with the threads it
    measures for the GIL). The first ``warmup`` pairs are dropped."""
    a, b, echo, close = _pair(tls)
    done = threading.Event()
    echo.on = done.set
    raw: list[float] = []

    def on_raw(_: zenoh.Sample) -> None:
        raw.append(time.perf_counter())
        done.set()

    sub = b.session.declare_subscriber(RAW_KEY, on_raw)
    pub = a.session.declare_publisher(RAW_KEY)
    payload = bytes(len(encode(Report("a.x", 0, 1), a.link.tick())))
    time.sleep(0.3)  # the subscription reaches the router
    rs, hs = [], []
    for i in range(warmup + n):
        done.clear()
        t0 = time.perf_counter()
        pub.put(payload)
        if done.wait(2):
            rs.append(raw[-1] - t0)
        time.sleep(0.0002)
        done.clear()
        t0 = time.perf_counter()
        a.event("b", Report("a.x", i, 1))
        if done.wait(2):
            hs.append(echo.reports[-1] - t0)
        time.sleep(0.0002)
    sub.undeclare()
    pub.undeclare()
    close()
    return rs[warmup:], hs[warmup:]


def embedded_event_hop(n: int) -> float:
    et, e, clock = _embedded()
    es = []
    for i in range(n):
        t0 = time.perf_counter()
        et.event("b", Report("a.x", i, 1))
        clock.run()
        es.append(e.reports[-1] - t0)
    return statistics.median(es)


def p99(xs: list[float]) -> float:
    return sorted(xs)[min(len(xs) - 1, int(len(xs) * 0.99))]


#: the moments of an event hop that :func:`breakdown` stamps, in order: (stamp, what it is)
STAMPS = (
    ("encode", "event() has found the source's sender and ticked the clock: encode starts"),
    ("encoded", "encoded (EventCodec.encode); the put starts"),
    ("check", "b's subscriber callback has the payload's bytes and starts decoding"),
    ("decoded", "decoded and checked (EventCodec.decode); handing over starts"),
    ("handed over", "in WallClock.run_or_post (it runs the delivery at once when b's clock is idle)"),
    ("report", "the supervisor's on_report"),
)


def breakdown(n: int, tls: bool, warmup: int = 200) -> None:
    """Where an event hop's time goes: the median time of each moment of :data:`STAMPS`
    after ``event()`` is called, over ``n`` hops (after ``warmup``), from probes wrapped
    around the functions the hop calls (so each reads a little later than it would without
    them)."""
    from dcagen.dist.wire import EventCodec

    enc, dec, rop = EventCodec.encode, EventCodec.decode, WallClock.run_or_post
    st: dict[str, float] = {}
    pc = time.perf_counter

    def p_enc(self: EventCodec, msg: Report, lc: int) -> bytes:
        st["encode"] = pc()
        out = enc(self, msg, lc)
        st["encoded"] = pc()
        return out

    def p_dec(self: EventCodec, data: bytes) -> Any:
        st["check"] = pc()
        out = dec(self, data)
        st["decoded"] = pc()
        return out

    def p_rop(self: WallClock, fn: Callable[[], None]) -> None:
        st["handed over"] = pc()
        rop(self, fn)

    # The planes take these functions when they are made: probes first, then the pair.
    EventCodec.encode, EventCodec.decode = p_enc, p_dec  # type: ignore[method-assign]
    WallClock.run_or_post = p_rop  # type: ignore[method-assign]
    try:
        a, b, echo, close = _pair(tls)
        done = threading.Event()
        echo.on = done.set
        rows: list[dict[str, float]] = []
        clock_b = b.clock
        assert isinstance(clock_b, WallClock)
        for i in range(warmup + n):
            st.clear()
            done.clear()
            t0 = pc()
            a.event("b", Report("a.x", i, 1))
            if done.wait(2):
                rows.append({**st, "start": t0, "report": echo.reports[-1]})
            time.sleep(0.0002)
        at_once = clock_b.ran_at_once
        close()
    finally:
        EventCodec.encode, EventCodec.decode = enc, dec  # type: ignore[method-assign]
        WallClock.run_or_post = rop  # type: ignore[method-assign]
    rows = rows[warmup:]
    print(f"where an event hop's time goes ({'TLS + ACL' if tls else 'tcp'}, {len(rows)} hops, medians;")
    print(f"{at_once} of {warmup + n} events ran at once on the receiving thread, b's clock being idle):\n")
    print("| moment | µs after event() | µs after the one before |\n|---|---|---|")
    before = "start"
    for stamp, what in STAMPS:
        at = statistics.median(r[stamp] - r["start"] for r in rows) * 1e6
        step = statistics.median(r[stamp] - r[before] for r in rows) * 1e6
        print(f"| {what} | {at:.1f} | {step:.1f} |")
        before = stamp
    print()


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


def _us(xs: list[float]) -> str:
    return f"{statistics.median(xs) * 1e6:.0f} µs"


def _spread(xs: list[float], unit: float, fmt: str, suffix: str) -> str:
    return f"{statistics.median(xs) * unit:{fmt}}{suffix} (worst {max(xs) * unit:{fmt}}{suffix})"


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=500)
    p.add_argument("--runs", type=int, default=5, help="runs of each fault measure")
    p.add_argument("--hops-only", action="store_true", help="only the hop latencies (no faults)")
    p.add_argument("--breakdown", action="store_true", help="also where an event hop's time goes")
    args = p.parse_args()
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} cores\n")
    rows: list[tuple[str, str, str]] = []
    us = 1e6
    e, z = control_hop(args.n)
    rows.append(("control hop (request + reply)", f"{e * us:.1f} µs", f"{z * us:.0f} µs"))
    e = embedded_event_hop(args.n)
    ratios = []
    for tls, name in ((False, "tcp (--insecure)"), (True, "TLS + ACL (the default)")):
        raw, hop = hop_latency(args.n, tls)
        r = statistics.median(hop) / statistics.median(raw)
        ratios.append(f"{r:.2f}×")
        rows.append((f"raw Zenoh one-way, {name}", "—", f"{_us(raw)} (p99 {p99(raw) * us:.0f} µs)"))
        rows.append((f"event hop, {name}", f"{e * us:.1f} µs", f"{_us(hop)} (p99 {p99(hop) * us:.0f} µs)"))
    rows.append(("event hop / raw one-way, tcp / TLS (target ≤ 1.3)", "—", " / ".join(ratios)))
    if args.breakdown:
        breakdown(args.n, tls=True)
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
