"""``dca executer --host NAME --deploy deploy.toml``: the per-host daemon of a distributed run.

The executer of a host runs that host's Zenoh router (the endpoints of
``[hosts."NAME"]``; its lease is the deployment's ``lease_ms``, so when the host
freezes or dies the others drop it, and everything on it, within the lease) and
answers signed requests on ``dca/<system>/exec/<host>``:

* ``start`` — start one node process (:mod:`dcagen.dist.node`) of a run. The argv is
  built here from a fixed template; the request only supplies validated names and
  existing paths, never a command: nothing from a spec reaches a shell.
* ``stop_run`` — make sure every process of a run is gone (``SIGTERM``, then
  ``SIGKILL`` after the grace period); the reply lists what had to be killed.
* ``ping`` — liveness and authentication check.

Requests are checked by :class:`dcagen.dist.auth.Verifier` (HMAC-SHA256 with the
deployment key, timestamp window, nonce replay protection). A refused request gets
an error reply with the reason, and the reason is logged. Each node's exit is
logged and put on ``dca/<system>/exec/<host>/exit``.

Node processes die with the executer (``PR_SET_PDEATHSIG``), and the executer kills
what is left of its runs when it stops: no orphans.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from dcagen.dist.auth import AuthError, Verifier, sign_request
from dcagen.dist.deploy import NAME_RE, PATH_RE, DeployConfig, DeployError, load_deploy
from dcagen.dist.node import is_package, open_checked
from dcagen.dist.run import NodeCommand, NodePlan

log = logging.getLogger("dca.executer")

MODULE_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class RequestRefused(ValueError):
    """A request was authentic but asks for something this executer will not do."""


@dataclass
class _Child:
    run: str
    node: str
    proc: subprocess.Popen[bytes]
    log_path: Path


class Executer:
    """One host's executer (see the module docs)."""

    def __init__(self, cfg: DeployConfig, host: str, *, log_dir: Path | None = None) -> None:
        if host not in cfg.hosts:
            raise DeployError(f'{cfg.path}: no [hosts."{host}"] for this executer')
        self.cfg = cfg
        self.host = host
        self.verifier = Verifier(cfg.key)
        self.children: list[_Child] = []
        self.refused: list[str] = []  #: the reason of every refused request, in order
        self._lock = threading.Lock()
        self._stop = threading.Event()
        tmp = Path(os.environ.get("TMPDIR", "/tmp"))
        self.log_dir = log_dir or tmp / f"dca-executer-{host}-{os.getpid()}"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._spawn_q: queue.Queue[Any] = queue.Queue()
        self._spawn_thread = threading.Thread(target=self._spawner, daemon=True)
        self._spawn_thread.start()
        self.session = zenoh.open(cfg.router_config(host))
        if host != cfg.runner_host:  # the hub of the star: be connected before saying "ready"
            deadline = time.monotonic() + 10.0
            while not list(self.session.info.routers_zid()) and time.monotonic() < deadline:
                time.sleep(0.02)
            if not list(self.session.info.routers_zid()):
                log.warning("executer %s: the router of %s is not reachable yet", host, cfg.runner_host)
        P = cfg.prefix
        self._q = self.session.declare_queryable(f"{P}/exec/{host}", self._on_query)
        self._token = self.session.liveliness().declare_token(f"{P}/executer/{host}")
        self._reaper = threading.Thread(target=self._reap, daemon=True)
        self._reaper.start()

    # ------------------------------------------------------------ requests
    def _on_query(self, query: zenoh.Query) -> None:
        try:
            data = query.payload.to_bytes() if query.payload is not None else b""
            try:
                op, body = self.verifier.verify(data)
                answer = self._do(op, body)
            except (AuthError, RequestRefused) as e:
                reason = f"refused: {e}"
                with self._lock:
                    self.refused.append(reason)
                log.warning("executer %s: %s", self.host, reason)
                query.reply_err(reason.encode())
                return
            query.reply(query.key_expr, json.dumps(answer).encode())
        finally:
            query.drop()

    def _do(self, op: str, body: Any) -> dict[str, Any]:
        if not isinstance(body, dict):
            raise RequestRefused("the request body must be an object")
        if op == "ping":
            return {"ok": True, "host": self.host}
        if op == "start":
            return self._start(body)
        if op == "stop_run":
            return self._stop_run(body)
        raise RequestRefused(f"unknown operation {op!r} (start, stop_run, ping)")

    def _start(self, b: dict[str, Any]) -> dict[str, Any]:
        def name(k: str, rx: re.Pattern[str] = NAME_RE) -> str:
            v = b.get(k)
            if not isinstance(v, str) or not rx.match(v):
                raise RequestRefused(f"start: {k} = {v!r} is not a valid name")
            return v

        run, node, root = name("run"), name("node"), name("root", PATH_RE)
        inst = b.get("instances")
        ok = isinstance(inst, list) and all(isinstance(p, str) and PATH_RE.match(p) for p in inst)
        if not ok or not inst:
            raise RequestRefused("start: instances must be a non-empty list of instance paths")
        spec, cwd = b.get("spec"), b.get("cwd")
        if not isinstance(spec, str) or not (
            (Path(spec).is_file() and spec.endswith(".dca")) or is_package(spec)
        ):
            raise RequestRefused(f"start: spec {spec!r} is neither a .dca file nor a generated package here")
        if not isinstance(cwd, str) or not Path(cwd).is_dir():
            raise RequestRefused(f"start: cwd {cwd!r} is no directory on this host")
        ctl = b.get("controllers")
        if not isinstance(ctl, str) or not (
            MODULE_RE.match(ctl) or (ctl.endswith(".py") and Path(cwd, ctl).is_file())
        ):
            raise RequestRefused(f"start: controllers {ctl!r} is neither a module name nor a .py file")
        epoch = b.get("epoch")
        if not isinstance(epoch, int | float):
            raise RequestRefused("start: epoch must be a number")
        deploy = self.cfg.path
        cmd = NodeCommand(NodePlan(node, self.host, tuple(inst)), run, str(Path(deploy).resolve()),
                          spec, ctl, root, float(epoch), cwd)  # fmt: skip
        log_path = self.log_dir / f"{run}-{node}.log"
        fut: Future[subprocess.Popen[bytes]] = Future()
        self._spawn_q.put((cmd.argv(os.getpid()), cwd, log_path, fut))
        proc = fut.result(timeout=30)
        with self._lock:
            self.children.append(_Child(run, node, proc, log_path))
        log.info("executer %s: started node %s of run %s (pid %d)", self.host, node, run, proc.pid)
        return {"ok": True, "pid": proc.pid}

    def _stop_run(self, b: dict[str, Any]) -> dict[str, Any]:
        run = b.get("run")
        if not isinstance(run, str) or not NAME_RE.match(run):
            raise RequestRefused(f"stop_run: run = {run!r} is not a valid name")
        grace = float(b.get("grace", 2.0))
        killed = self.end_processes(lambda c: c.run == run, grace=min(max(grace, 0.0), 10.0))
        return {"ok": True, "killed": killed}

    # ------------------------------------------------------------ processes
    def _spawner(self) -> None:
        # One long-lived thread forks every node: PR_SET_PDEATHSIG fires when the thread
        # that forked a child ends, so it must not be one of Zenoh's callback threads.
        while True:
            item = self._spawn_q.get()
            if item is None:
                return
            argv, cwd, log_path, fut = item
            try:
                with open(log_path, "wb") as fh:
                    proc = subprocess.Popen(
                        argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=fh, stderr=fh,
                        start_new_session=True,
                    )  # fmt: skip
                fut.set_result(proc)
            except OSError as e:
                fut.set_exception(RequestRefused(f"start: cannot start the node: {e}"))

    def end_processes(self, which: Any, grace: float) -> list[str]:
        with self._lock:
            mine = [c for c in self.children if which(c)]
        deadline = time.monotonic() + grace
        for c in mine:
            while c.proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
        killed = []
        for c in mine:
            if c.proc.poll() is None:
                killed.append(c.node)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(c.proc.pid, signal.SIGKILL)
                c.proc.wait()
        return killed

    def _reap(self) -> None:
        reported: set[int] = set()
        while not self._stop.is_set():
            with self._lock:
                kids = list(self.children)
            for c in kids:
                code = c.proc.poll()
                if code is not None and c.proc.pid not in reported:
                    reported.add(c.proc.pid)
                    log.info("executer %s: node %s of run %s exited with %d", self.host, c.node, c.run, code)
                    msg = {"run": c.run, "node": c.node, "code": code, "host": self.host}
                    with contextlib.suppress(Exception):
                        self.session.put(f"{self.cfg.prefix}/exec/{self.host}/exit", json.dumps(msg).encode())
            with self._lock:  # forget the ones that ended and were reported
                self.children = [c for c in self.children if c.proc.pid not in reported]
                reported &= {c.proc.pid for c in self.children}
            self._stop.wait(0.05)

    def close(self) -> None:
        """Kill every process still running, then leave the network."""
        self._stop.set()
        self._spawn_q.put(None)
        self.end_processes(lambda c: True, grace=0.5)
        with contextlib.suppress(Exception):
            self._token.undeclare()
            self._q.undeclare()
        self.session.close()


# ====================================================================== the client side
class ExecuterError(RuntimeError):
    """An executer refused or did not answer a request."""


class ExecuterClient:
    """Signed requests to the executers of a deployment, from a client session on ``host``."""

    def __init__(self, cfg: DeployConfig, host: str | None = None, *, timeout: float = 10.0) -> None:
        self.cfg = cfg
        self.timeout = timeout
        host = host or cfg.runner_host
        self.session = open_checked(cfg.client_config(host), f"executer client on {host}")
        self.exits: list[dict[str, Any]] = []
        self._sub = self.session.declare_subscriber(f"{cfg.prefix}/exec/*/exit", self._on_exit)

    def _on_exit(self, s: zenoh.Sample) -> None:
        with contextlib.suppress(ValueError):
            self.exits.append(json.loads(s.payload.to_bytes()))

    def send_raw(self, host: str, payload: bytes, *, timeout: float | None = None) -> dict[str, Any]:
        """Send ``payload`` as is (tests send forged and replayed ones)."""
        t = self.timeout if timeout is None else timeout
        replies = list(self.session.get(f"{self.cfg.prefix}/exec/{host}", payload=payload, timeout=t))
        if not replies:
            raise ExecuterError(
                f"executer {host}: no answer (none is reachable, or it did not reply within {t:g} s; "
                "is `dca executer` running there?)"
            )
        r = replies[0]
        if r.ok is None:
            raise ExecuterError(
                f"executer {host}: {r.err.payload.to_string() if r.err is not None else 'error'}"
            )
        out = json.loads(r.ok.payload.to_bytes())
        assert isinstance(out, dict)
        return out

    def request(
        self, host: str, op: str, body: dict[str, Any], *, timeout: float | None = None
    ) -> dict[str, Any]:
        return self.send_raw(host, sign_request(self.cfg.key, op, body), timeout=timeout)

    def wait_executers(self, hosts: Sequence[str], timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        missing = list(hosts)
        while missing and time.monotonic() < deadline:
            missing = [h for h in missing if not self._has_token(h)]
            if missing:
                time.sleep(0.05)
        if missing:
            raise ExecuterError(
                f"no executer answers for host(s) {', '.join(missing)} (start `dca executer` there)"
            )

    def _has_token(self, host: str) -> bool:
        return bool(list(self.session.liveliness().get(f"{self.cfg.prefix}/executer/{host}", timeout=1.0)))

    def close(self) -> None:
        self._sub.undeclare()
        self.session.close()


class ExecuterLauncher:
    """A :class:`dcagen.dist.run.Launcher` that asks each host's executer to start its nodes."""

    def __init__(self, cfg: DeployConfig) -> None:
        self.cfg = cfg
        self.client: ExecuterClient | None = None
        self.runs: set[str] = set()
        self.started: list[tuple[str, str, int]] = []  #: (host, node, pid)

    def prepare(self, cfg: DeployConfig) -> None:
        if self.client is None:
            self.client = ExecuterClient(cfg)
        self.client.wait_executers(sorted({h for h in cfg.hosts}))

    def start(self, commands: Sequence[NodeCommand]) -> None:
        assert self.client is not None
        for c in commands:
            body = {
                "run": c.run_id, "node": c.plan.node, "instances": list(c.plan.instances),
                "spec": c.spec, "controllers": c.controllers, "root": c.root, "epoch": c.epoch,
                "cwd": c.cwd,
            }  # fmt: skip
            self.runs.add(c.run_id)
            out = self.client.request(c.plan.host, "start", body)
            self.started.append((c.plan.host, c.plan.node, int(out.get("pid", 0))))

    def failures(self) -> list[str]:
        if self.client is None:
            return []
        return [f"node {e['node']} on {e['host']} exited with {e['code']}" for e in self.client.exits]

    def finish(self, timeout: float) -> None:
        if self.client is None:
            return
        for host in sorted({h for h, _, _ in self.started}):
            for run in self.runs:
                with contextlib.suppress(ExecuterError):
                    self.client.request(host, "stop_run", {"run": run, "grace": timeout}, timeout=timeout + 2)

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None


# ====================================================================== CLI
def executer_main(argv: Sequence[str] | None = None) -> int:
    """``dca executer --host NAME --deploy FILE``: serve until SIGTERM/SIGINT. Exit 2: bad input."""
    p = argparse.ArgumentParser(prog="dca executer", description="the per-host daemon of distributed runs")
    p.add_argument("--host", required=True, help="this host's name in the deployment file")
    p.add_argument("--deploy", required=True, help="the deployment file (deploy.toml)")
    p.add_argument("--log-dir", default=None, help="where node logs go (default: a temp directory)")
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    return serve(args.deploy, args.host, log_dir=args.log_dir, verbose=args.verbose)


def serve(deploy: str, host: str, *, log_dir: str | None = None, verbose: bool = False) -> int:
    """Be ``host``'s executer for ``deploy`` until SIGTERM/SIGINT: 0, or 2 for bad input."""
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING, format="%(asctime)s %(name)s: %(message)s"
    )
    try:
        cfg = load_deploy(deploy)
        if not cfg.key:
            raise DeployError(f"{deploy}: no key or key_file: an executer needs the deployment key")
        ex = Executer(cfg, host, log_dir=Path(log_dir) if log_dir else None)
    except DeployError as e:
        sys.stderr.write(f"{e}\n")
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    sys.stderr.write(f"executer {host}: ready\n")
    sys.stderr.flush()
    try:
        while not stop.wait(0.2):
            pass
    finally:
        ex.close()
    return 0


if __name__ == "__main__":
    sys.exit(executer_main())
