"""``dca executer --host NAME --deploy deploy.toml``: the per-host daemon of a distributed run.

The executer of a host runs that host's Zenoh router (the endpoints of
``[hosts."NAME"]``; its lease is the deployment's ``lease_ms``, so when the host
freezes or dies the others drop it, and everything on it, within the lease) and
answers signed requests on ``dca/<system>/exec/<host>`` (:mod:`dcagen.dist.auth`:
Ed25519 by the requester's key, bound to this host and system, fresh, nonces kept in
its state directory across restarts):

* ``start`` — start one node process (:mod:`dcagen.dist.node`) of a run, under a
  guard (:mod:`dcagen.dist.guard`). The argv is built here from a fixed template; the
  request supplies names (checked against strict patterns), a spec and a controllers
  module that this host's configuration allows (:mod:`dcagen.dist.policy`), never a
  directory, a command or an environment variable.
* ``stop_run`` — make sure every process of a run is gone (``SIGTERM``, then
  ``SIGKILL`` after the grace period); the reply lists what had to be killed.
* ``ping`` — liveness and authentication check.

Every reply, a refusal too, is signed with this host's executer key and names the
request it answers; a refusal's reason is logged. Nothing a request holds can raise
out of the query callback: whatever the checks did not foresee is refused as
malformed. Each node's exit is logged and put, signed, on
``dca/<system>/exec/<host>/exit``.

No orphans: each node runs below a guard that gets ``SIGTERM`` when the executer dies
(``PR_SET_PDEATHSIG``, from one long-lived spawner thread, because the signal follows
the forking *thread*), stops the node within the grace period and reaps every
process below it; the executer is a child subreaper too and ends any process that
comes up to it (its guard was killed), and when it stops it ends its nodes the same
way (``SIGTERM``, grace, ``SIGKILL``) before the spawner thread ends.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from dcagen.dist.auth import (
    AuthError,
    KeyFileError,
    Verifier,
    deploy_keys,
    load_private_key,
    load_public_key,
    nonce_of,
    sign_notice,
    sign_reply,
)
from dcagen.dist.deploy import NAME_RE, PATH_RE, DeployConfig, DeployError, load_deploy
from dcagen.dist.guard import PR_SET_CHILD_SUBREAPER, prctl
from dcagen.dist.policy import (
    ExecPolicy,
    PolicyError,
    RequestRefused,
    add_executer_arguments,
    default_state_dir,
    load_policy,
)
from dcagen.dist.requester import ExecuterClient, ExecuterError, ExecuterLauncher
from dcagen.dist.run import NodeCommand, NodePlan

log = logging.getLogger("dca.executer")

#: the arguments of each operation, exactly (anything else is refused)
OPS: dict[str, frozenset[str]] = {
    "ping": frozenset(),
    "start": frozenset({"run", "node", "root", "instances", "spec", "controllers", "epoch"}),
    "stop_run": frozenset({"run", "grace"}),
}

__all__ = ["Executer", "ExecuterClient", "ExecuterError", "ExecuterLauncher", "RequestRefused", "serve"]


@dataclass
class _Child:
    run: str
    node: str
    proc: subprocess.Popen[bytes]
    log_path: Path


class Executer:
    """One host's executer (see the module docs)."""

    def __init__(
        self, cfg: DeployConfig, host: str, policy: ExecPolicy, *, request_pub: Ed25519PublicKey | None,
        key: Ed25519PrivateKey, log_dir: Path | None = None,
    ) -> None:  # fmt: skip
        if host not in cfg.hosts:
            raise DeployError(f'{cfg.path}: no [hosts."{host}"] for this executer')
        self.cfg = cfg
        self.host = host
        self.policy = policy
        self.key = key
        self.state_dir = policy.state_dir or default_state_dir(cfg.system, host)
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self.state_dir.chmod(0o700)
        self.work_dir = self.state_dir / "work"  # every node's working directory: empty, ours
        self.work_dir.mkdir(exist_ok=True)
        self.verifier = Verifier(request_pub, host, cfg.system, state_dir=self.state_dir)
        self.children: list[_Child] = []
        self._spawned: set[int] = set()  #: every guard's pid, from the moment it exists
        self.refused: list[str] = []  #: the reason of every refused request, in order
        self._lock = threading.Lock()
        self._stop = threading.Event()
        tmp = Path(os.environ.get("TMPDIR", "/tmp"))
        self.log_dir = log_dir or tmp / f"dca-executer-{host}-{os.getpid()}"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        prctl(PR_SET_CHILD_SUBREAPER, 1)  # what a killed guard leaves comes up to us (see _reap)
        self._spawn_q: queue.Queue[Any] = queue.Queue()
        self._spawn_thread = threading.Thread(target=self._spawner, daemon=True)
        self._spawn_thread.start()
        self.session = cfg.open_router(host)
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
        """Answer one request; never raises (a Zenoh callback must not)."""
        re_nonce = ""
        try:
            data = query.payload.to_bytes() if query.payload is not None else b""
            re_nonce = nonce_of(data)
            try:
                req = self.verifier.verify(data)
                answer = self._do(req.op, req.body)
                reply = sign_reply(self.key, self.host, self.cfg.system, req.nonce, answer=answer)
            except (AuthError, RequestRefused) as e:
                reply = self._refuse(str(e), re_nonce)
            except Exception as e:  # a bug here must still be a logged refusal, not a dead callback
                log.exception("executer %s: request failed", self.host)
                reply = self._refuse(f"malformed: {type(e).__name__}: {e}", re_nonce)
            query.reply(query.key_expr, reply)
        except Exception:
            log.exception("executer %s: cannot answer a request", self.host)
        finally:
            with contextlib.suppress(Exception):
                query.drop()

    def _refuse(self, why: str, re_nonce: str) -> bytes:
        reason = f"refused: {why}"
        with self._lock:
            self.refused.append(reason)
        log.warning("executer %s: %s", self.host, reason)
        return sign_reply(self.key, self.host, self.cfg.system, re_nonce, reason=reason)

    def _do(self, op: str, body: dict[str, Any]) -> dict[str, Any]:
        want = OPS.get(op)
        if want is None:
            raise RequestRefused(f"unknown operation {op!r} ({', '.join(OPS)})")
        if set(body) != want:
            extra, missing = sorted(set(body) - want), sorted(want - set(body))
            raise RequestRefused(
                f"{op}: the arguments must be exactly {', '.join(sorted(want)) or 'none'}"
                + (f"; unknown: {', '.join(extra)}" if extra else "")
                + (f"; missing: {', '.join(missing)}" if missing else "")
            )
        if op == "ping":
            return {"ok": True, "host": self.host}
        if op == "start":
            return self._start(body)
        return self._stop_run(body)

    def _start(self, b: dict[str, Any]) -> dict[str, Any]:
        def name(k: str, rx: Any = NAME_RE) -> str:
            v = b[k]
            if not isinstance(v, str) or not rx.match(v):
                raise RequestRefused(f"start: {k} = {v!r} is not a valid name")
            return v

        run, node, root = name("run"), name("node"), name("root", PATH_RE)
        inst = b["instances"]
        ok = isinstance(inst, list) and all(isinstance(p, str) and PATH_RE.match(p) for p in inst)
        if not ok or not inst or len(inst) > 10_000:
            raise RequestRefused("start: instances must be a non-empty list of instance paths")
        spec = self.policy.spec(b["spec"])
        module, module_dir = self.policy.controllers_module(b["controllers"])
        epoch = b["epoch"]
        if isinstance(epoch, bool) or not isinstance(epoch, int | float) or not abs(epoch) < 1e11:
            raise RequestRefused("start: epoch must be a wall-clock time in seconds")
        deploy = str(Path(self.cfg.path).resolve())
        cmd = NodeCommand(NodePlan(node, self.host, tuple(inst)), run, deploy, spec, module, str(module_dir),
                          root, float(epoch), self.cfg.insecure)  # fmt: skip
        log_path = self.log_dir / f"{run}-{node}.log"
        fut: Future[subprocess.Popen[bytes]] = Future()
        self._spawn_q.put((cmd.argv(os.getpid(), self.policy.grace), log_path, fut))
        proc = fut.result(timeout=30)
        with self._lock:
            self.children.append(_Child(run, node, proc, log_path))
        log.info("executer %s: started node %s of run %s (pid %d)", self.host, node, run, proc.pid)
        return {"ok": True, "pid": proc.pid}

    def _stop_run(self, b: dict[str, Any]) -> dict[str, Any]:
        run = b["run"]
        if not isinstance(run, str) or not NAME_RE.match(run):
            raise RequestRefused(f"stop_run: run = {run!r} is not a valid name")
        grace = self.policy.stop_grace(b["grace"])
        killed = self.end_processes(lambda c: c.run == run, grace=grace)
        return {"ok": True, "killed": killed}

    # ------------------------------------------------------------ processes
    def _spawner(self) -> None:
        # One long-lived thread forks every guard: PR_SET_PDEATHSIG fires when the thread
        # that forked a child ends, so it must not be one of Zenoh's callback threads, and
        # it ends only after every guard it started is gone (close()).
        while True:
            item = self._spawn_q.get()
            if item is None:
                return
            argv, log_path, fut = item
            try:
                # Forked and registered under the lock: the reaper's scan for adopted
                # processes (_end_adopted, under the same lock) would otherwise see a guard
                # not yet in `_spawned`, kill it and reap it, and Popen would then read the
                # lost status as exit 0.
                with open(log_path, "wb") as fh, self._lock:
                    proc = subprocess.Popen(
                        argv, cwd=self.work_dir, env=self.policy.environment(), stdin=subprocess.DEVNULL,
                        stdout=fh, stderr=fh, start_new_session=True,
                    )  # fmt: skip
                    self._spawned.add(proc.pid)
                fut.set_result(proc)
            except OSError as e:
                fut.set_exception(RequestRefused(f"start: cannot start the node: {e}"))

    def end_processes(self, which: Callable[[_Child], bool], grace: float) -> list[str]:
        """Stop the nodes ``which`` selects: ``SIGTERM`` to each guard (its node's ``stop()``
        hooks run), then ``SIGKILL`` to the process group of what is left after ``grace``
        (plus the guard's own clean-up time); the nodes that had to be killed."""
        with self._lock:
            mine = [c for c in self.children if which(c)]
        for c in mine:
            if c.proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(c.proc.pid, signal.SIGTERM)
        deadline = time.monotonic() + grace + 1.0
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
        self._end_adopted()
        return killed

    def _end_adopted(self) -> None:
        """Kill and reap the processes that came up to this subreaper: what a killed guard
        left behind (a node's guard reaps everything else itself)."""
        with self._lock:  # no guard is forked meanwhile (see _spawner)
            for pid in _children_of(os.getpid()):
                if pid not in self._spawned:
                    with contextlib.suppress(ProcessLookupError, ChildProcessError):
                        os.kill(pid, signal.SIGKILL)
                        os.waitpid(pid, 0)

    def _reap(self) -> None:
        reported: set[int] = set()
        rounds = 0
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
                        self.session.put(f"{self.cfg.prefix}/exec/{self.host}/exit",
                                         sign_notice(self.key, self.host, self.cfg.system, msg))  # fmt: skip
            with self._lock:  # forget the ones that ended and were reported
                self.children = [c for c in self.children if c.proc.pid not in reported]
                self._spawned -= reported
                reported &= {c.proc.pid for c in self.children}
            rounds += 1
            if rounds % 10 == 0:  # a scan of /proc: twice a second is soon enough
                self._end_adopted()
            self._stop.wait(0.05)

    def close(self) -> None:
        """Stop every node still running (``SIGTERM``, grace, ``SIGKILL``), then leave the network."""
        with contextlib.suppress(Exception):
            self._q.undeclare()
        self._stop.set()
        self.end_processes(lambda c: True, grace=self.policy.grace)
        self._spawn_q.put(None)  # only now: the guards' death signal follows this thread
        self._spawn_thread.join(timeout=5)
        with contextlib.suppress(Exception):
            self._token.undeclare()
        self.session.close()


def _children_of(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(d))
            except (OSError, IndexError, ValueError):
                continue
    return out


# ====================================================================== CLI
def executer_main(argv: Sequence[str] | None = None) -> int:
    """``dca executer --host NAME --deploy FILE ...``: serve until SIGTERM/SIGINT. Exit 2: bad input."""
    p = argparse.ArgumentParser(prog="dca executer", description="the per-host daemon of distributed runs")
    add_executer_arguments(p)
    return serve(p.parse_args(argv))


def serve(args: argparse.Namespace) -> int:
    """Be ``args.host``'s executer for ``args.deploy`` until SIGTERM/SIGINT: 0, or 2 for bad input."""
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(asctime)s %(name)s: %(message)s"
    )
    try:
        cfg = load_deploy(args.deploy, insecure=args.insecure)
        if args.host not in cfg.hosts:
            raise DeployError(f'{args.deploy}: no [hosts."{args.host}"] for this executer')
        policy = load_policy(
            args.config, specs=args.allow_specs, controllers=args.allow_controllers, env=args.pass_env,
            state_dir=args.state_dir, grace=args.grace,
        )  # fmt: skip
        keys = deploy_keys(cfg.path)
        ex = Executer(cfg, args.host, policy, request_pub=load_public_key(keys.request_pub),
                      key=load_private_key(keys.executer_key(args.host)),
                      log_dir=Path(args.log_dir) if args.log_dir else None)  # fmt: skip
    except (DeployError, KeyFileError, PolicyError, OSError) as e:
        sys.stderr.write(f"dca executer: {e}\n")
        return 2
    if not policy.specs or not policy.controllers:
        log.warning(
            "executer %s: no spec or controllers directory is allowed: it will start nothing", args.host
        )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    sys.stderr.write(f"executer {args.host}: ready\n")
    sys.stderr.flush()
    try:
        while not stop.wait(0.2):
            pass
    finally:
        ex.close()
    return 0


if __name__ == "__main__":
    sys.exit(executer_main())
