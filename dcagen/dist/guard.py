"""The guard of one node: ``python -P -m dcagen.dist.guard --grace S --parent-pid P -- NODE-ARGV``.

An executer starts each node through a guard, a small process that runs no user code
and therefore cannot hang in it. The guard

* is a child *subreaper* (Linux ``PR_SET_CHILD_SUBREAPER``): every process the node's
  controllers start, even one that leaves the node's session, stays below the guard
  when its own parent ends, instead of becoming an orphan of ``init``;
* gets ``SIGTERM`` when the executer dies (``PR_SET_PDEATHSIG``), whatever killed it;
* on ``SIGTERM`` (``SIGINT``, ``SIGHUP``) sends the node ``SIGTERM`` (the node stops its
  controllers: their ``stop()`` hooks run) and waits up to ``--grace`` seconds, then
  sends ``SIGKILL``;
* once the node is gone, ends every process still below it (``SIGTERM``, a short wait,
  ``SIGKILL``) and reaps them, then exits with the node's exit code.

The node gets ``--parent-pid`` (the guard) and ``--stop-grace`` appended: it dies with
the guard, and bounds its own shutdown by the same grace period.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence

PR_SET_PDEATHSIG = 1
PR_SET_CHILD_SUBREAPER = 36
#: how long processes left below the guard get between SIGTERM and SIGKILL
LEFTOVER_GRACE_S = 0.5


def prctl(option: int, value: int) -> bool:
    """Linux ``prctl(option, value)``; False where it is not available."""
    try:
        return int(ctypes.CDLL(None, use_errno=True).prctl(option, value, 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def descendants(pid: int) -> list[int]:
    """The live processes below ``pid`` (from /proc), children first."""
    parent: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if fields[0] != "Z":
                parent[int(d)] = int(fields[1])
    out: list[int] = []
    frontier = {pid}
    while frontier:
        nxt = sorted(c for c, p in parent.items() if p in frontier and c not in out)
        out += nxt
        frontier = set(nxt)
    return out


def end_all(below: int, grace: float) -> None:
    """``SIGTERM`` every process below ``below``, ``SIGKILL`` what is left after ``grace``
    seconds, and reap what the caller may reap."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for p in descendants(below):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(p, sig)
        deadline = time.monotonic() + (grace if sig == signal.SIGTERM else 2.0)
        while time.monotonic() < deadline:
            reap()
            if not descendants(below):
                return
            time.sleep(0.02)
    reap()


def reap() -> list[tuple[int, int]]:
    """Reap every child that ended: ``(pid, exit code)``."""
    out: list[tuple[int, int]] = []
    while True:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return out
        if pid == 0:
            return out
        out.append((pid, os.waitstatus_to_exitcode(status)))


def guard_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m dcagen.dist.guard")
    p.add_argument("--grace", type=float, default=2.0)
    p.add_argument("--parent-pid", type=int, default=0)
    p.add_argument("node", nargs=argparse.REMAINDER, help="-- and the node's command line")
    args = p.parse_args(argv)
    cmd = args.node[1:] if args.node[:1] == ["--"] else args.node
    if not cmd:
        p.error("give the node's command line after --")
    prctl(PR_SET_CHILD_SUBREAPER, 1)
    prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if args.parent_pid and os.getppid() != args.parent_pid:
        return 3  # the executer died before prctl took effect
    stopping: list[int] = []

    def on_signal(signum: int, _frame: object) -> None:
        stopping.append(signum)

    for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(s, on_signal)
    grace = min(max(args.grace, 0.0), 10.0)
    node = subprocess.Popen([*cmd, "--parent-pid", str(os.getpid()), "--stop-grace", repr(grace)])
    code: int | None = None
    kill_at: float | None = None
    while code is None:
        for pid, c in reap():
            if pid == node.pid:
                code = c
        if code is not None:
            break
        if stopping and kill_at is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(node.pid, signal.SIGTERM)
            kill_at = time.monotonic() + grace
        if kill_at is not None and time.monotonic() >= kill_at:
            with contextlib.suppress(ProcessLookupError):
                os.kill(node.pid, signal.SIGKILL)
            kill_at = float("inf")
        time.sleep(0.02)
    end_all(os.getpid(), LEFTOVER_GRACE_S)
    return code


if __name__ == "__main__":
    rc = guard_main()
    sys.stderr.flush()
    os._exit(rc & 0xFF if rc >= 0 else 128 - rc)
