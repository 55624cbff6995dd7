"""Benchmarks of the configuration repository (``dcagen.config``): prints markdown tables.

    python -m benchmarks.bench_config [--quick] [--keys N]

1. reads, embedded: ``self.config[key]`` from a controller's ``calc()`` (a dict: the
   parameters were resolved at start-up), one ``ConfigStore.lookup`` (an SQLite query),
   and the start-up cost of resolving 1,000 declared parameters;
2. write-to-visible across hosts: from a committed write on robot1 until robot2's own
   database holds it — by a writer inside robot1's replicating process (published as it
   commits), and by another process on robot1 (``dca config set``; the replicating process
   finds it within its 50 ms file poll);
3. convergence after a partition heals, with ``--keys`` (10,000) keys written on each side
   during the partition: from the heal until both databases hold all of them;
4. the replica log under many writes (in one process, no network): its size after 2,000
   transactions on two replicas to 100 keys, with compaction (the team acknowledging and the
   leader folding after every 100) and without, and the time one compaction takes.

Rows 2 and 3 run on two network namespaces (``ip netns``, root) when they can be made, else
on loopback (the table says which). Wall-clock time on this machine; no assertion anywhere.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from dcagen.config import ConfigStore, Parameter
from dcagen.config.replica import ReplicaLog
from dcagen.config.replica_zenoh import ZenohReplica
from dcagen.runtime import (
    Controller,
    ControllerTypeDecl,
    Deployment,
    GroupTypeDecl,
    InstanceDecl,
    Runtime,
)

ROOT = Path(__file__).resolve().parents[1]


def _fmt_us(seconds: float) -> str:
    return f"{seconds * 1e6:,.2f} µs" if seconds < 1e-3 else f"{seconds * 1e3:,.1f} ms"


class Reader(Controller):
    PARAMETERS = (Parameter("door.force_limit", float, unit="N"),)


def _deployment(n_params: int) -> tuple[Deployment, type[Controller]]:
    params = tuple(Parameter(f"robot.p{i}", float) for i in range(n_params))
    many = type("Many", (Controller,), {"PARAMETERS": params})
    dep = Deployment(
        root="main",
        instances=(
            InstanceDecl("main", "Main", "group", "robot1"),
            InstanceDecl("main.c", "C", "controller", "robot1", parent="main"),
        ),
        group_types=(GroupTypeDecl("Main", (), (("c", "C"),), None),),
        controller_types=(ControllerTypeDecl("C"),),
    )
    return dep, many


def embedded_reads(tmp: Path) -> list[tuple[str, str]]:
    store = ConfigStore.open(tmp / "embedded.sqlite", create=True, host="robot1")
    with store.transaction("bench") as txn:
        txn.set("door.force_limit", 60.0)
        for i in range(1000):
            txn.set(f"robot.p{i}", float(i))
    dep, _ = _deployment(0)
    rt = Runtime(dep, {"C": Reader}, config=store)
    impl = rt.controllers["main.c"].impl
    n = 200_000
    t0 = time.perf_counter()
    for _ in range(n):
        impl.config["door.force_limit"]
    per_read = (time.perf_counter() - t0) / n
    samples = []
    for i in range(5000):
        t0 = time.perf_counter()
        store.lookup(f"robot.p{i % 1000}")
        samples.append(time.perf_counter() - t0)
    dep, many = _deployment(1000)
    starts = []
    for _ in range(5):
        t0 = time.perf_counter()
        Runtime(dep, {"C": many}, config=store)
        starts.append(time.perf_counter() - t0)
    store.close()
    return [
        ("`self.config[key]` in `calc()` (per read)", _fmt_us(per_read)),
        ("`ConfigStore.lookup` (SQLite, median)", _fmt_us(statistics.median(samples))),
        ("start-up: resolve 1,000 declared parameters", _fmt_us(min(starts))),
    ]


# ---------------------------------------------------------------- across hosts
class Hosts:
    """Two robots replicating their own database files: network namespaces if possible."""

    def __init__(self, tmp: Path) -> None:
        sys.path.insert(0, str(ROOT))
        from tests.config.netns import Team, unavailable

        self.why = unavailable()
        self.tmp = tmp
        self.team: Team | None = None
        self.procs: list[subprocess.Popen[str]] = []
        if not self.why:
            self.team = Team(tmp, 2)
            self.where = "two network namespaces"
        else:
            self.where = f"loopback ({self.why})"

    def db(self, robot: str) -> Path:
        return self.tmp / f"{robot}.sqlite"

    def start(self) -> None:
        if self.team is not None:
            self.team.start("robot1", [])
            self.team.start("robot2", ["robot1"])
            return
        from tests.dist.dist_helpers import free_port

        p1, p2 = free_port(), free_port()
        for robot, listen, connect in (("robot1", p1, []), ("robot2", p2, [p1])):
            cmd = [sys.executable, "-m", "dcacli", "config", "replicate", "--db", str(self.db(robot)),
                   "--name", robot, "--system", "bench", "--sync-period", "0.3",
                   "--listen", f"tcp/127.0.0.1:{listen}"]  # fmt: skip
            cmd += [a for c in connect for a in ("--connect", f"tcp/127.0.0.1:{c}")]
            p = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
            assert p.stderr is not None
            assert "is in step" in p.stderr.readline()
            self.procs.append(p)

    def cut(self) -> bool:
        if self.team is None:
            return False
        self.team.cut("robot2")
        return True

    def heal(self) -> None:
        assert self.team is not None
        self.team.heal("robot2")

    def close(self) -> None:
        if self.team is not None:
            self.team.close()
        for p in self.procs:
            p.terminate()
            p.wait(timeout=10)


def _count(db: Path, sql: str, args: tuple[object, ...] = ()) -> int:
    con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True, timeout=10)
    try:
        (n,) = con.execute(sql, args).fetchone()
        return int(n)
    finally:
        con.close()


def _wait(cond: Callable[[], bool], within: float, poll: float) -> float:
    t0 = time.perf_counter()
    while not cond():
        if time.perf_counter() - t0 > within:
            return float("nan")
        time.sleep(poll)
    return time.perf_counter() - t0


def _visible(db: Path, key: str, text: str) -> Callable[[], bool]:
    return lambda: _count(db, "SELECT COUNT(*) FROM entries WHERE key = ? AND value = ?", (key, text)) == 1


def across_hosts(tmp: Path, keys: int, rounds: int) -> tuple[str, list[tuple[str, str]]]:
    hosts = Hosts(tmp)
    rows: list[tuple[str, str]] = []
    try:
        hosts.start()
        # another process on robot1 (this one) writes into robot1's file
        store = ConfigStore.open(hosts.db("robot1"))
        ReplicaLog(store)
        file_lat = []
        for i in range(rounds):
            store.set("bench.file", i, who="bench")
            file_lat.append(_wait(_visible(hosts.db("robot2"), "bench.file", str(i)), 10, 0.001))
        store.close()
        rows.append(("write by another process on robot1 -> visible in robot2's database (median)",
                     _fmt_us(statistics.median(file_lat))))  # fmt: skip
        rows.append(_converge(hosts, keys))
    finally:
        hosts.close()
    inproc = _in_process(tmp, rounds)
    label = "write inside the replicating process -> visible in the peer's database (median, loopback)"
    rows.insert(0, (label, _fmt_us(statistics.median(inproc))))
    return hosts.where, rows


def _in_process(tmp: Path, rounds: int) -> list[float]:
    import zenoh

    from tests.dist.dist_helpers import free_port

    def peer(listen: int, connect: list[int]) -> zenoh.Session:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{listen}"]))
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in connect]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        return zenoh.open(conf)

    pa, pb = free_port(), free_port()
    a = ConfigStore.open(tmp / "ipa.sqlite", create=True, host="robotA")
    b = ConfigStore.open(tmp / "ipb.sqlite", create=True, host="robotB")
    sa, sb = peer(pa, []), peer(pb, [pa])
    ra = ZenohReplica(a, sa, name="robotA", system="benchip")
    rb = ZenohReplica(b, sb, name="robotB", system="benchip")
    time.sleep(0.5)
    out = []
    for i in range(rounds):
        t0 = time.perf_counter()
        a.set("bench.inproc", i, who="bench")
        while (e := b.lookup("bench.inproc")) is None or e.value() != i:
            time.sleep(0.0002)
        out.append(time.perf_counter() - t0)
    ra.close()
    rb.close()
    sa.close()
    sb.close()
    return out


def _converge(hosts: Hosts, keys: int) -> tuple[str, str]:
    label = f"convergence after the heal, {keys:,} keys written on each side"
    if not hosts.cut():
        return (label, "not measured: needs network namespaces to partition")
    t0 = time.perf_counter()
    for robot in ("robot1", "robot2"):
        with ConfigStore.open(hosts.db(robot)) as store:
            ReplicaLog(store)
            with store.transaction("bench") as txn:
                for i in range(keys):
                    txn.set(f"{robot}.k{i}", i)
                txn.set("shared.k", robot)  # the same key on both sides
    wrote = time.perf_counter() - t0
    time.sleep(1.0)
    hosts.heal()
    sql = "SELECT COUNT(*) FROM entries WHERE key LIKE 'robot%.k%'"
    took = _wait(
        lambda: _count(hosts.db("robot1"), sql) == 2 * keys and _count(hosts.db("robot2"), sql) == 2 * keys,
        300, 0.05,
    )  # fmt: skip
    return (label, f"{took:,.2f} s (writing them took {wrote:,.1f} s)")


def compaction(tmp: Path, transactions: int = 2000, keys: int = 100) -> list[tuple[str, str]]:
    """Row set 4: the log's size with and without compaction, and one compaction's cost."""

    def team(tag: str) -> tuple[ReplicaLog, ReplicaLog]:
        logs = []
        for name in ("robot1", "robot2"):
            store = ConfigStore.open(tmp / f"{tag}-{name}.sqlite", create=True)
            store.claim_name(name)
            logs.append(ReplicaLog(store))
        return logs[0], logs[1]

    def exchange(a: ReplicaLog, b: ReplicaLog) -> None:
        b.apply(a.missing(b.state()))
        a.apply(b.missing(a.state()))

    sizes: dict[bool, int] = {}
    folds: list[float] = []
    for compact in (False, True):
        a, b = team("compact" if compact else "plain")
        for i in range(transactions // 2):
            for log in (a, b):
                log.store.set(f"{log.store.host}.k{i % keys}", float(i), who="bench")
            if (i + 1) % 50 == 0:
                exchange(a, b)
                if compact:
                    a.acknowledge("robot2", b.state())
                    t0 = time.perf_counter()
                    a.compact(("robot1", "robot2"))
                    folds.append(time.perf_counter() - t0)
                    exchange(a, b)
        sizes[compact] = len(a.missing(b"\x00"))
    label = f"replica log after {transactions:,} transactions to {2 * keys} keys"
    return [
        (f"{label}, without compaction", f"{sizes[False] / 1024:,.0f} KiB"),
        (f"{label}, compacted every 100", f"{sizes[True] / 1024:,.0f} KiB"),
        ("one compaction (median; 100 new elements and the snapshot)", _fmt_us(statistics.median(folds))),
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="1,000 keys and 20 rounds")
    p.add_argument("--keys", type=int, default=10_000)
    args = p.parse_args(argv)
    keys, rounds = (1000, 20) if args.quick else (args.keys, 100)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        print("### Configuration repository: reads (embedded)\n")
        print("| what | time |\n| --- | ---: |")
        for what, value in embedded_reads(tmp):
            print(f"| {what} | {value} |")
        where, rows = across_hosts(tmp, keys, rounds)
        print(f"\n### Configuration repository: across hosts ({where})\n")
        print("| what | time |\n| --- | ---: |")
        for what, value in rows:
            print(f"| {what} | {value} |")
        print("\n### Configuration repository: the replica log (compaction)\n")
        print("| what | value |\n| --- | ---: |")
        for what, value in compaction(tmp):
            print(f"| {what} | {value} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
