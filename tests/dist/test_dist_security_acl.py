"""The routers' access control, link by link: three routers in the deployment's star (hub
hostA, the runner; leaves hostB, hostC), and clients holding one host's certificate connected
to one host's router. Each case puts, declares a token, or asks, and checks who hears it.
Outsiders (no certificate, another CA's certificate, plaintext) cannot even connect."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from dcagen.dist import keys
from dcagen.dist.deploy import DeployConfig, load_deploy, zenoh_config
from dcagen.dist.node import open_checked
from dcagen.dist.tls import TlsFiles, apply_tls
from tests.dist.dist_helpers import loopback_deploy

pytestmark = pytest.mark.timeout(120)

P = "dca/t/r0123abcd"
SETTLE = 0.4  # declarations and samples cross two routers on a loaded machine


class Star:
    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.cfg: DeployConfig = load_deploy(loopback_deploy(tmp))
        self.routers = {h: self.cfg.open_router(h) for h in ("hostA", "hostB", "hostC")}
        self.clients: list[zenoh.Session] = []

    def endpoint(self, host: str) -> str:
        return self.cfg.hosts[host].local_endpoint

    def client(self, cert: str, at: str) -> zenoh.Session:
        """A client with ``cert``'s certificate at ``at``'s router."""
        c = zenoh_config("client", [], [self.endpoint(at)])
        apply_tls(c, self.cfg.tls_files(cert), listen=False)
        s = open_checked(c, f"{cert}@{at}")
        self.clients.append(s)
        return s

    def close(self) -> None:
        for s in [*self.clients, *self.routers.values()]:
            s.close()


@pytest.fixture(scope="module")
def star(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Star]:
    s = Star(tmp_path_factory.mktemp("star"))
    yield s
    s.close()


class Ear:
    """Subscribes to every key of the test run from one client and remembers what it heard."""

    def __init__(self, session: zenoh.Session) -> None:
        self.heard: list[str] = []
        self.tokens: list[str] = []
        self._lock = threading.Lock()
        self._subs = [
            session.declare_subscriber(f"{P}/**", self._on),
            session.liveliness().declare_subscriber(f"{P}/**", self._on_token),
        ]

    def _on(self, s: zenoh.Sample) -> None:
        with self._lock:
            self.heard.append(str(s.key_expr))

    def _on_token(self, s: zenoh.Sample) -> None:
        with self._lock:
            self.tokens.append(str(s.key_expr))


@pytest.fixture(scope="module")
def ears(star: Star) -> dict[str, Ear]:
    """A listener with each host's own certificate at its own router (the legitimate nodes)."""
    out = {h: Ear(star.client(h, h)) for h in ("hostA", "hostB", "hostC")}
    time.sleep(SETTLE)
    return out


def _put(s: zenoh.Session, key: str) -> None:
    s.put(key, b"{}")
    time.sleep(SETTLE)


@pytest.mark.parametrize(
    ("cert", "at", "key", "heard_by"),
    [
        # legitimate: a host's own keys reach everyone
        ("hostC", "hostC", f"{P}/ev/hostC/main/g", {"hostA", "hostB", "hostC"}),
        ("hostB", "hostB", f"{P}/out/hostB/main/w/src/Out", {"hostA", "hostB", "hostC"}),
        ("hostA", "hostA", f"{P}/ctl/shutdown", {"hostA", "hostB", "hostC"}),
        # an insider with hostC's certificate forging hostB's keys, wherever it connects
        ("hostC", "hostB", f"{P}/ev/hostB/main/slow", set()),
        ("hostC", "hostA", f"{P}/ev/hostB/main/slow", set()),
        ("hostC", "hostC", f"{P}/ev/hostB/main/slow", set()),
        ("hostC", "hostB", f"{P}/ev/hostA/main", set()),
        ("hostC", "hostB", f"{P}/out/hostB/main/w/src/Out", set()),
        ("hostC", "hostB", f"{P}/trace/hostA/runner", set()),
        ("hostC", "hostB", f"{P}/ctl/shutdown", set()),
        ("hostC", "hostA", f"{P}/ctl/shutdown", set()),
        ("hostB", "hostB", f"{P}/ctl/shutdown", set()),
        # hostC's own keys, sent through another host's router, reach only that router's clients
        ("hostC", "hostB", f"{P}/ev/hostC/main/g", {"hostB"}),
    ],
)
def test_put(star: Star, ears: dict[str, Ear], cert: str, at: str, key: str, heard_by: set[str]) -> None:
    s = star.client(cert, at)
    for e in ears.values():
        e.heard.clear()
    _put(s, key)
    assert {h for h, e in ears.items() if key in e.heard} == heard_by


def test_tokens_only_under_the_own_host(star: Star, ears: dict[str, Ear]) -> None:
    s = star.client("hostC", "hostB")
    for e in ears.values():
        e.tokens.clear()
    forged = s.liveliness().declare_token(f"{P}/alive/hostB/main/slow")
    own = s.liveliness().declare_token(f"{P}/alive/hostC/main/g")
    time.sleep(SETTLE)
    assert all(f"{P}/alive/hostB/main/slow" not in e.tokens for e in ears.values())
    assert f"{P}/alive/hostC/main/g" in ears["hostB"].tokens
    forged.undeclare()
    own.undeclare()


def _ask(s: zenoh.Session, key: str, payload: bytes = b"{}") -> list[str]:
    out = []
    for r in s.get(key, payload=payload, timeout=2.0):
        if r.ok is not None:
            out.append(r.ok.payload.to_string())
    return out


def test_requests_only_as_the_own_host_and_replies_only_from_the_owner(star: Star) -> None:
    owner = star.client("hostB", "hostB")
    q = owner.declare_queryable(f"{P}/ep/*/hostB/main/slow", lambda q: q.reply(q.key_expr, b"real"))
    # A fake answerer with hostC's certificate at the runner's router: its queryable for
    # hostB's endpoint is refused, and so would be its replies.
    fake = star.client("hostC", "hostA")
    fq = fake.declare_queryable(f"{P}/ep/*/hostB/**", lambda q: q.reply(q.key_expr, b"fake"))
    time.sleep(SETTLE)
    runner = star.client("hostA", "hostA")
    assert _ask(runner, f"{P}/ep/hostA/hostB/main/slow") == ["real"]
    insider = star.client("hostC", "hostB")
    # as the runner: the router drops the query
    assert _ask(insider, f"{P}/ep/hostA/hostB/main/slow") == []
    # as itself it gets through (the node then refuses it: hostC is not main.slow's parent's host)
    assert _ask(insider, f"{P}/ep/hostC/hostB/main/slow") == ["real"]
    q.undeclare()
    fq.undeclare()


def test_executer_requests_only_from_the_runner_host(star: Star) -> None:
    ex = star.client("hostB", "hostB")
    q = ex.declare_queryable("dca/t/exec/hostB", lambda q: q.reply(q.key_expr, b"ok"))
    time.sleep(SETTLE)
    assert _ask(star.client("hostA", "hostA"), "dca/t/exec/hostB") == ["ok"]
    assert _ask(star.client("hostC", "hostB"), "dca/t/exec/hostB") == []
    assert _ask(star.client("hostC", "hostC"), "dca/t/exec/hostB") == []
    q.undeclare()


def _refused(c: zenoh.Config) -> bool:
    try:
        s = zenoh.open(c)
    except zenoh.ZError:
        return True
    time.sleep(0.3)
    ok = not list(s.info.routers_zid())
    s.close()
    return ok


def test_outsiders_cannot_connect(star: Star, tmp_path: Path) -> None:
    ep = star.endpoint("hostB")
    # plaintext to a TLS endpoint
    assert _refused(zenoh_config("client", [], ["tcp/" + ep.split("/", 1)[1]]))
    # TLS, but no certificate of its own
    c = zenoh_config("client", [], [ep])
    c.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(star.tmp / "tls" / "ca.crt")))
    assert _refused(c)
    # a certificate with the right name from another CA
    other = tmp_path / "other"
    keys.init_ca(other)
    keys.issue(other, "hostA", addresses=["127.0.0.1"])
    c = zenoh_config("client", [], [ep])
    apply_tls(
        c, TlsFiles(star.tmp / "tls" / "ca.crt", other / "hostA.crt", other / "hostA.key"), listen=False
    )
    assert _refused(c)
