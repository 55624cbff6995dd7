"""The requester's side of the executer protocol: signed requests, authenticated replies.

Only the runner (``dca run --deploy``) makes an :class:`ExecuterClient`: it reads the
requester's private key (:mod:`dcagen.dist.auth`). A request goes to every queryable on
the target's key (``QueryTarget.ALL``, no consolidation), and of the replies only one
that the target host's executer signed for *this* request counts; the others (a fake
queryable's, a recorded reply to another request) are ignored and recorded in
:attr:`ExecuterClient.ignored`. Exit notices are taken only when signed likewise.
:class:`ExecuterLauncher` is the :class:`dcagen.dist.run.Launcher` built on it.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Sequence
from typing import Any

import zenoh
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

from dcagen.dist.auth import (
    AuthError,
    DeployKeys,
    KeyFileError,
    deploy_keys,
    load_private_key,
    load_public_key,
    nonce_of,
    sign_request,
    verify_notice,
    verify_reply,
)
from dcagen.dist.deploy import DeployConfig
from dcagen.dist.node import open_checked
from dcagen.dist.run import NodeCommand

__all__ = ["ExecuterClient", "ExecuterError", "ExecuterLauncher"]


class ExecuterError(RuntimeError):
    """An executer refused or did not answer a request."""


class ExecuterClient:
    """Signed requests to the executers of a deployment, from a client session on ``host``.

    Only the requester (the runner) makes one: it reads the requester's private key.
    A reply counts only if the target host's executer signed it for this request; other
    replies (a fake queryable's, say) are ignored and counted in :attr:`ignored`."""

    def __init__(
        self, cfg: DeployConfig, host: str | None = None, *, timeout: float = 10.0,
        keys: DeployKeys | None = None,
    ) -> None:  # fmt: skip
        self.cfg = cfg
        self.timeout = timeout
        self.keys = keys or deploy_keys(cfg.path)
        self.key = load_private_key(self.keys.request_key)
        self._pubs: dict[str, Ed25519PublicKey] = {}
        host = host or cfg.runner_host
        self.session = open_checked(cfg.client_config(host), f"executer client on {host}")
        self.exits: list[dict[str, Any]] = []
        self.ignored: list[str] = []  #: why each unauthenticated reply or notice was ignored
        self._sub = self.session.declare_subscriber(f"{cfg.prefix}/exec/*/exit", self._on_exit)

    def pub(self, host: str) -> Ed25519PublicKey:
        if host not in self._pubs:
            self._pubs[host] = load_public_key(self.keys.executer_pub(host))
        return self._pubs[host]

    def _on_exit(self, s: zenoh.Sample) -> None:
        try:
            host = str(s.key_expr).split("/")[-2]
            notice = verify_notice(self.pub(host), s.payload.to_bytes(), host=host, system=self.cfg.system)
            self.exits.append(notice)
        except (AuthError, KeyFileError, IndexError) as e:
            self.ignored.append(f"exit notice: {e}")

    def send_raw(self, host: str, payload: bytes, *, timeout: float | None = None) -> dict[str, Any]:
        """Send ``payload`` as is (tests send forged and replayed ones) and return the
        answer of the first reply that ``host``'s executer signed for it."""
        t = self.timeout if timeout is None else timeout
        nonce = nonce_of(payload)
        pub = self.pub(host)
        replies = list(self.session.get(
            f"{self.cfg.prefix}/exec/{host}", payload=payload, timeout=t,
            target=zenoh.QueryTarget.ALL, consolidation=zenoh.ConsolidationMode.NONE,
        ))  # fmt: skip
        # Every reply is looked at, also past the authentic one: the order in which replies
        # arrive is the network's, and each fake is recorded wherever it came.
        first: dict[str, Any] | None = None
        for r in replies:
            if r.ok is None:
                self.ignored.append(f"{host}: an error reply (executers sign every reply)")
                continue
            try:
                rep = verify_reply(
                    pub, r.ok.payload.to_bytes(), host=host, system=self.cfg.system, nonce=nonce
                )
            except AuthError as e:
                self.ignored.append(f"{host}: {e}")
                continue
            if first is None:
                first = rep
        if first is not None:
            if not first["ok"]:
                raise ExecuterError(f"executer {host}: {first['reason']}")
            answer: dict[str, Any] = first["answer"]
            return answer
        fakes = f" ({len(replies)} unauthenticated replies ignored)" if replies else ""
        raise ExecuterError(
            f"executer {host}: no authentic answer{fakes} (none is reachable, or it did not reply within "
            f"{t:g} s; is `dca executer` running there?)"
        )

    def request(
        self, host: str, op: str, body: dict[str, Any], *, timeout: float | None = None
    ) -> dict[str, Any]:
        payload = sign_request(self.key, op, body, to=host, system=self.cfg.system)
        return self.send_raw(host, payload, timeout=timeout)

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
            # Names only: the executer finds the spec and the module in the directories its
            # own host configuration allows.
            body = {
                "run": c.run_id, "node": c.plan.node, "instances": list(c.plan.instances),
                "spec": c.spec, "controllers": c.controllers, "root": c.root, "epoch": c.epoch,
            }  # fmt: skip
            self.runs.add(c.run_id)
            out = self.client.request(c.plan.host, "start", body)
            self.started.append((c.plan.host, c.plan.node, int(out.get("pid", 0))))

    def failures(self) -> list[str]:
        if self.client is None:
            return []
        return [
            f"node {e.get('node')} on {e.get('host')} exited with {e.get('code')}" for e in self.client.exits
        ]

    def finish(self, timeout: float) -> None:
        if self.client is None:
            return
        grace = min(timeout, 10.0)
        for host in sorted({h for h, _, _ in self.started}):
            for run in self.runs:
                with contextlib.suppress(ExecuterError):
                    self.client.request(host, "stop_run", {"run": run, "grace": grace}, timeout=grace + 3)

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
