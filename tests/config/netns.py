"""Robots as Linux network namespaces for the replication tests (10.214.0.0/24, a bridge in a
switch namespace), made and removed here; :meth:`Team.cut` and :meth:`Team.heal` partition
a robot off and bring it back. Needs root and ``ip netns`` (CI runs as root)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from dcagen.config import ConfigStore
from dcagen.config.replica import ReplicaLog
from tests.support.netns import bridge as _bridge
from tests.support.netns import ip as _ip
from tests.support.netns import unavailable as _unavailable


def unavailable() -> str:
    """Why namespaces cannot be made here ("" when they can)."""
    return _unavailable("dcfgprobe")





class Team:
    """Robots ``robot1..N`` at 10.214.0.1..N, each replicating its own database file."""

    PORT = 7460

    def __init__(self, tmp: Path, n: int) -> None:
        self.tmp = tmp
        self.tag = f"dcfg{os.getpid() % 100000}"
        self.sw = f"{self.tag}sw"
        self.names = [f"robot{i + 1}" for i in range(n)]
        self.ns = {r: f"{self.tag}h{i + 1}" for i, r in enumerate(self.names)}
        self.procs: dict[str, subprocess.Popen[str]] = {}
        self.made: list[str] = []
        _bridge(
            self.tag, [self.ns[r] for r in self.names], [self.address(r) for r in self.names],
            self.made,
        )

    def address(self, robot: str) -> str:
        return f"10.214.0.{self.names.index(robot) + 1}"

    def db(self, robot: str) -> Path:
        return self.tmp / f"{robot}.sqlite"

    def start(self, robot: str, connect: list[str]) -> None:
        """``dca config replicate`` on ``robot``, connecting to the robots in ``connect``."""
        ep = ["--listen", f"tcp/{self.address(robot)}:{self.PORT}"]
        for peer in connect:
            ep += ["--connect", f"tcp/{self.address(peer)}:{self.PORT}"]
        p = subprocess.Popen(
            ["ip", "netns", "exec", self.ns[robot], sys.executable, "-m", "dcacli", "config", "replicate",
             "--db", str(self.db(robot)), "--name", robot, "--system", "team", "--sync-period", "0.3", *ep],
            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
        )  # fmt: skip
        self.procs[robot] = p
        assert p.stderr is not None
        line = p.stderr.readline()
        assert "is in step" in line, f"{robot}: {line}{p.stderr.read() if p.poll() is not None else ''}"

    def write(self, robot: str, values: dict[str, object], who: str) -> None:
        """One transaction on ``robot``'s database, as ``dca config set`` there would make it."""
        with ConfigStore.open(self.db(robot)) as store:
            ReplicaLog(store)
            with store.transaction(who) as txn:
                for k, v in values.items():
                    txn.set(k, v)

    def view(self, robot: str) -> tuple[list[tuple[str, str, str]], list[tuple[str, str, int, str]]]:
        with ConfigStore.open(self.db(robot)) as store:
            entries = [(e.key, e.text, e.host) for e in store.entries()]
            history = sorted((r.key, r.host, r.clock, r.text) for r in store.history())
        return entries, history

    def converged(self, robots: list[str], within: float) -> float:
        """Seconds until every robot in ``robots`` has the same entries and history."""
        t0 = time.monotonic()
        while True:
            views = [self.view(r) for r in robots]
            if all(v == views[0] for v in views):
                return time.monotonic() - t0
            if time.monotonic() - t0 > within:
                raise AssertionError(f"not converged within {within} s: {[len(v[1]) for v in views]} changes")
            time.sleep(0.1)

    def cut(self, robot: str) -> None:
        _ip("link", "set", f"{self.tag}b{self.names.index(robot)}", "down", ns=self.sw)

    def heal(self, robot: str) -> None:
        _ip("link", "set", f"{self.tag}b{self.names.index(robot)}", "up", ns=self.sw)

    def close(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
