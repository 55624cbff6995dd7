"""The deployment file (``deploy.toml``): logical hosts -> Zenoh endpoints, lease, keys, placement.

Example (every field but ``[hosts.*].listen`` has a default)::

    system = "door"                 # the Zenoh key prefix is dca/<system>
    lease_ms = 1000                 # set on the monitored side: a frozen host is lost after this
    key_file = "deploy.key"         # HMAC-SHA256 key of the executers (hex), relative to this file
    runner_host = "c3.nada.kth.se"  # where `dca run --deploy` runs the root supervisor
    placement = "instance"          # "instance": one OS process per instance; "host": one per host

    [auth]                          # optional Zenoh user/password (usrpwd authentication)
    user = "dca"
    password_file = "zenoh.pw"

    [hosts."c1.nada.kth.se"]
    listen = ["tcp/10.213.0.1:7447"]        # the executer's Zenoh router on that host
    connect = ["tcp/10.213.0.3:7447"]       # optional: default, runner_host's listen endpoints
                                            # (a star around the runner; runner_host connects to none)
    local = "tcp/127.0.0.1:17447"           # optional: where processes on that host reach the router

    [alias]                         # optional: more spec host names for one deployment host
    localhost = "c3.nada.kth.se"

Every host of the spec's instances must name a deployment host (directly or through
``alias``); ``localhost`` (the default of ``main``) means ``runner_host``.
Zenoh runs with multicast and gossip scouting off: a session talks only to the
endpoints listed here, so nothing is ever sent to an address the file does not name.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

#: names we accept for systems, hosts and node ids (they become Zenoh key chunks and argv items)
NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]{0,127}$")
#: instance paths (dotted identifiers)
PATH_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic)/[A-Za-z0-9_.\-\[\]:]+:[0-9]{1,5}$")


class DeployError(ValueError):
    """The deployment file is wrong; the message names the place and the fix."""


@dataclass(frozen=True)
class HostSpec:
    """One logical host: its router's endpoints."""

    name: str
    listen: tuple[str, ...]
    connect: tuple[str, ...] = ()
    local: str = ""  #: the endpoint processes on this host connect to (default: the first listen one)

    @property
    def local_endpoint(self) -> str:
        return self.local or self.listen[0]


@dataclass(frozen=True)
class DeployConfig:
    """A parsed ``deploy.toml`` (see the module docs)."""

    system: str
    hosts: Mapping[str, HostSpec]
    lease_ms: int = 1000
    runner_host: str = ""
    placement: str = "instance"
    key: bytes = b""
    user: str = ""
    password: str = ""
    alias: Mapping[str, str] = field(default_factory=dict)
    path: str = ""

    @property
    def prefix(self) -> str:
        return f"dca/{self.system}"

    def host_of(self, spec_host: str) -> str:
        """The deployment host that runs instances placed on ``spec_host`` by the spec."""
        if spec_host in self.hosts:
            return spec_host
        if spec_host in self.alias:
            return self.alias[spec_host]
        if spec_host in ("localhost", "", "local"):
            return self.runner_host
        raise DeployError(
            f"{self.path or 'deploy.toml'}: the spec places instances on host {spec_host!r}, "
            f"which is not among [hosts] ({', '.join(sorted(self.hosts))}); "
            f'add [hosts."{spec_host}"] or map it in [alias]'
        )

    def router_config(self, host: str) -> zenoh.Config:
        """The Zenoh config of the router an executer runs for ``host``."""
        h = self.hosts[host]
        connect = list(h.connect)
        if not connect and host != self.runner_host:
            # A star around the runner's host, not a full mesh: with a mesh of routers,
            # Zenoh 1.10 sometimes takes ~10 s instead of the lease to drop the tokens of a
            # partitioned host (measured in tests/dist/test_dist_netns.py's set-up).
            connect = list(self.hosts[self.runner_host].listen)
        listen = list(h.listen)
        if h.local and h.local not in listen:
            listen.append(h.local)
        return self._config("router", listen, connect)

    def client_config(self, host: str) -> zenoh.Config:
        """The Zenoh config of a process (node, runner) on ``host``: a client of that host's router."""
        return self._config("client", [], [self.hosts[host].local_endpoint])

    def _config(self, mode: str, listen: list[str], connect: list[str]) -> zenoh.Config:
        c = zenoh_config(
            mode, listen, connect, lease_ms=self.lease_ms, user=self.user, password=self.password
        )
        if self.user and mode == "router":
            # A router checks the others against a dictionary file: write one only we can read.
            c.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(_dictionary_file(
                self.user, self.password)))  # fmt: skip
        return c


def zenoh_config(
    mode: str,
    listen: list[str],
    connect: list[str],
    *,
    lease_ms: int = 1000,
    user: str = "",
    password: str = "",
) -> zenoh.Config:
    """A Zenoh config that talks only to ``listen``/``connect`` (no multicast, no gossip).

    ``lease_ms`` is this session's lease: peers that stop hearing from it for that long
    drop it (so it is set on the monitored side)."""
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(listen))
    c.insert_json5("connect/endpoints", json.dumps(connect))
    c.insert_json5("transport/link/tx/lease", str(int(lease_ms)))
    c.insert_json5("transport/link/tx/keep_alive", "4")
    # Keep trying the routers that are not up yet, for a short while at start-up.
    c.insert_json5("connect/timeout_ms", "-1" if mode == "router" else "0")
    if user:
        c.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return c


def _dictionary_file(user: str, password: str) -> str:
    d = tempfile.mkdtemp(prefix="dca-zauth-")
    path = os.path.join(d, "usrpwd")
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(f"{user}:{password}\n")
    return path


def _str_list(v: Any, where: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise DeployError(f'{where} must be a list of strings like ["tcp/127.0.0.1:7447"]')
    for e in v:
        if not ENDPOINT_RE.match(e):
            raise DeployError(f"{where}: {e!r} is no Zenoh endpoint (write it as tcp/ADDRESS:PORT)")
    return tuple(v)


def parse_deploy(text: str, *, path: str = "deploy.toml", base: Path | None = None) -> DeployConfig:
    """Parse a deployment file's text (``base`` resolves ``key_file``/``password_file``)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DeployError(f"{path}: not valid TOML: {e}") from None
    system = doc.get("system", "dca")
    if not isinstance(system, str) or not NAME_RE.match(system) or "." in system:
        raise DeployError(f"{path}: system = {system!r}: use letters, digits, '_' or '-'")
    hosts_doc = doc.get("hosts")
    if not isinstance(hosts_doc, dict) or not hosts_doc:
        raise DeployError(f'{path}: no [hosts."NAME"] table; add one per host with listen = [...]')
    hosts: dict[str, HostSpec] = {}
    for name, h in hosts_doc.items():
        where = f'{path}: [hosts."{name}"]'
        if not NAME_RE.match(name):
            raise DeployError(f"{where}: the host name may hold letters, digits, '.', '_' and '-' only")
        if not isinstance(h, dict) or "listen" not in h:
            raise DeployError(f'{where}: needs listen = ["tcp/ADDRESS:PORT"]')
        listen = _str_list(h["listen"], f"{where}.listen")
        if not listen:
            raise DeployError(f"{where}.listen is empty; give the router's endpoint")
        connect = _str_list(h.get("connect", []), f"{where}.connect")
        local = h.get("local", "")
        if local:
            _str_list([local], f"{where}.local")
        hosts[name] = HostSpec(name, listen, connect, local)
    lease = doc.get("lease_ms", 1000)
    if not isinstance(lease, int) or not 50 <= lease <= 60_000:
        raise DeployError(f"{path}: lease_ms = {lease!r}: give milliseconds between 50 and 60000")
    runner = doc.get("runner_host", next(iter(hosts)))
    if runner not in hosts:
        raise DeployError(f"{path}: runner_host = {runner!r} is not among [hosts]")
    placement = doc.get("placement", "instance")
    if placement not in ("instance", "host"):
        raise DeployError(f'{path}: placement = {placement!r}: use "instance" or "host"')
    base = base if base is not None else Path(path).resolve().parent
    key = b""
    if "key" in doc:
        key = _hex_key(str(doc["key"]), f"{path}: key")
    elif "key_file" in doc:
        kf = base / str(doc["key_file"])
        try:
            key = _hex_key(kf.read_text().strip(), str(kf))
        except OSError as e:
            raise DeployError(f"{path}: key_file {kf}: {e.strerror}") from None
    auth = doc.get("auth", {})
    user = str(auth.get("user", "")) if isinstance(auth, dict) else ""
    password = ""
    if isinstance(auth, dict):
        if "password" in auth:
            password = str(auth["password"])
        elif "password_file" in auth:
            pf = base / str(auth["password_file"])
            try:
                password = pf.read_text().strip()
            except OSError as e:
                raise DeployError(f"{path}: password_file {pf}: {e.strerror}") from None
    alias = doc.get("alias", {})
    if not isinstance(alias, dict) or not all(isinstance(v, str) and v in hosts for v in alias.values()):
        raise DeployError(f"{path}: [alias] maps spec host names to names among [hosts]")
    return DeployConfig(
        system=system,
        hosts=hosts,
        lease_ms=lease,
        runner_host=runner,
        placement=placement,
        key=key,
        user=user,
        password=password,
        alias=dict(alias),
        path=path,
    )


def _hex_key(text: str, where: str) -> bytes:
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise DeployError(
            f"{where}: the key must be hex (e.g. `python -c 'import secrets; print(secrets.token_hex(32))'`)"
        ) from None
    if len(key) < 16:
        raise DeployError(f"{where}: the key has {len(key)} bytes; use at least 16 (32 recommended)")
    return key


def load_deploy(path: str | Path) -> DeployConfig:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise DeployError(f"{p}: cannot read the deployment file: {e.strerror}") from None
    return parse_deploy(text, path=str(p), base=p.resolve().parent)
