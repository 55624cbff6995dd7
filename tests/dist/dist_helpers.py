"""Shared helpers of the distributed tests: loopback deployment files, embedded reference runs."""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHAIN = str(HERE / "chain.dca")
CONTROLLERS = str(HERE / "dist_controllers.py")

#: Extra seconds a timed assertion allows on a loaded 2-core CI machine, where a process can
#: wait that long for a core. The figures themselves (crash -> fail in milliseconds, a lost
#: host within the lease) are measured by benchmarks/bench_dist.py; the tests check the
#: mechanism (the right labels, the right reason) with this margin.
SLACK_S = 3.0


def did_not_end_code() -> int:
    """The exit code of ``dca run`` (and ``python -m dcagen.dist.run``) for a run that hit ``--until``."""
    from dcagen.runtime import RunResult, RunStatus

    return RunResult(RunStatus.TIMEOUT).exit_code


def user_env(**extra: str) -> dict[str, str]:
    """A user's environment: the toolkit is installed, nothing is on ``PYTHONPATH``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(extra)
    return env


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def make_keys(directory: Path, hosts: tuple[str, ...], addresses: dict[str, list[str]] | None = None) -> Path:
    """A project CA and one certificate per host in ``directory`` (as `dca keys` makes them);
    ``addresses[host]`` become that certificate's subject alternative names (default 127.0.0.1)."""
    from dcagen.dist import keys

    keys.init_ca(directory)
    for h in hosts:
        keys.issue(directory, h, addresses=(addresses or {}).get(h, ["127.0.0.1"]))
    return directory


def tls_lines(directory: str = "tls") -> str:
    """The ``[tls]`` table of a deployment file whose keys are in ``directory``."""
    return f'[tls]\ndir = "{directory}"'


def loopback_deploy(
    tmp: Path,
    *,
    system: str = "t",
    placement: str = "instance",
    hosts: tuple[str, ...] = ("hostA", "hostB", "hostC"),
    lease_ms: int = 1000,
    extra: str = "",
    executer_keys: bool = False,
    tls: bool = True,
) -> Path:
    """A deploy.toml with one router per host on 127.0.0.1 (free ports): mutual TLS with a CA
    and host certificates in ``tmp/tls`` (``tls=False``: plaintext tcp/, which loads only
    with ``insecure=True``); with ``executer_keys``, the executers' signing keys in
    ``tmp/keys`` (``[executers]``)."""
    lines = [
        f'system = "{system}"',
        f'runner_host = "{hosts[0]}"',
        f'placement = "{placement}"',
        f"lease_ms = {lease_ms}",
    ]
    lines.append(extra)
    proto = "tls" if tls else "tcp"
    for h in hosts:
        lines.append(f'[hosts.{h}]\nlisten = ["{proto}/127.0.0.1:{free_port()}"]')
    if tls:
        make_keys(tmp / "tls", hosts)
        lines.append(tls_lines("tls"))
    if executer_keys:
        from dcagen.dist.auth import write_deploy_keys

        write_deploy_keys(tmp / "keys", hosts)
        lines.append('[executers]\nkeys_dir = "keys"')
    p = tmp / "deploy.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


def embedded_labels(spec: str = CHAIN, controllers: str = CONTROLLERS) -> list[str]:
    """The labels of the same spec on the embedded transport (simulated time)."""
    from dcagen.dist.node import build_deployment, controller_table
    from dcagen.runtime import Runtime

    dep = build_deployment(spec, None)
    rt = Runtime(dep, controller_table(controllers, dep))
    res = rt.run(until=60.0)
    return [e.label for e in res.trace]


def node_stats(err_dir: Path) -> list[dict[str, object]]:
    out = []
    for f in sorted(err_dir.glob("*.err")):
        for line in f.read_text().splitlines():
            if line.startswith("dca-node-stats "):
                out.append(json.loads(line.split(" ", 1)[1]))
    return out


def descendants(pid: int) -> set[int]:
    """Every live process whose ancestry reaches ``pid`` (from /proc)."""
    parent: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
                if fields[0] != "Z":
                    parent[int(d)] = int(fields[1])
            except (OSError, IndexError):
                continue
    out: set[int] = set()
    frontier = {pid}
    while frontier:
        nxt = {c for c, p in parent.items() if p in frontier and c not in out}
        out |= nxt
        frontier = nxt
    return out


def processes_left(token: str, within: float = 5.0 + SLACK_S) -> list[int]:
    """The processes with ``token`` on their command line that are still there after waiting
    up to ``within`` seconds for them to end (a loaded machine ends processes slowly)."""
    deadline = time.monotonic() + within
    left = processes_with_arg(token)
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = processes_with_arg(token)
    return left


def processes_with_arg(token: str) -> list[int]:
    """Live processes whose command line holds ``token`` (e.g. a run id)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/cmdline", "rb") as fh:
                    argv = fh.read().split(b"\0")
                with open(f"/proc/{d}/stat") as fh:
                    state = fh.read().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state != "Z" and token.encode() in argv:
                out.append(int(d))
    return out
