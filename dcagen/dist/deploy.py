"""The deployment file (``deploy.toml``): logical hosts -> Zenoh endpoints, identities, lease, placement.

Example (every field but ``[hosts.*].listen`` has a default)::

    system = "door"                 # the Zenoh key prefix is dca/<system>
    lease_ms = 1000                 # set on the monitored side: a frozen host is lost after this
    runner_host = "c3.nada.kth.se"  # where `dca run --deploy` runs the root supervisor
    placement = "instance"          # "instance": one OS process per instance; "host": one per host

    [tls]                           # every link mutual TLS (see dcagen/dist/tls.py); keys by `dca keys`
    dir = "keys"                    # ca.crt, <host>.crt, <host>.key (relative to this file; ~ expanded)
    # ca = "keys/ca.crt"            # optional: the project CA's certificate elsewhere

    [hosts."c1.nada.kth.se"]
    listen = ["tls/10.213.0.1:7447"]        # the executer's Zenoh router on that host
    connect = ["tls/10.213.0.3:7447"]       # optional: default, runner_host's listen endpoints
                                            # (a star around the runner; runner_host connects to none)
    local = "tls/127.0.0.1:17447"           # optional: where processes on that host reach the router
    # cert = "..."; key = "..."             # optional: this host's files elsewhere than [tls] dir
    # serve = ["world/**"]                  # optional: application keys under dca/<system>/ it serves
    # send = ["world/cmd/{host}"]          # optional: application keys it puts on or queries
                                            # ({host}: this host's own name)

    [auth]                          # optional Zenoh user/password (usrpwd), on top of TLS
    user = "dca"
    password_file = "zenoh.pw"

    [alias]                         # optional: more spec host names for one deployment host
    localhost = "c3.nada.kth.se"

    [config]                        # optional: each host's configuration repository (docs/config.md)
    db = "config/{host}.sqlite"     # the replica the nodes on a host read ({host}: its name)
    key_file = "config/{host}.key"  # optional: the key file of its secrets
    # [hosts."X"] config_db = "..."; config_key = "..."   override both for host X

    [time]                          # optional: lock-step simulated time (dcagen/dist/lockstep.py)
    source = "lockstep"             # default "wall": every process on its wall clock
    master = "c3.nada.kth.se"       # the host whose simulation ticks (default: runner_host)
    tick_ms = 20                    # simulated ms per tick
    member_timeout_s = 30           # a member that does not acknowledge a tick this long: failure

Every host of the spec's instances must name a deployment host (directly or through
``alias``); ``localhost`` (the default of ``main``) means ``runner_host``.
Zenoh runs with multicast and gossip scouting off: a session talks only to the
endpoints listed here, so nothing is ever sent to an address the file does not name.

**Secure by default.** A file without ``[tls]``, or with a ``tcp/`` endpoint, is refused
unless it is loaded with ``insecure=True`` (``--insecure`` on the command line); see
:data:`dcagen.dist.tls.INSECURE_COST` for what that gives up. Key files are read only when a
session is configured (so ``dca keys issue --deploy`` can read a file whose keys do not exist
yet), through :mod:`dcagen.dist.keys`, which refuses a private key others can read.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from dcagen.config.keyfiles import KeyFileError, read_secret
from dcagen.dist.acl import Placement, router_acl
from dcagen.dist.lockstep import TimeConfig, time_config
from dcagen.dist.tls import INSECURE_COST, TlsFiles, apply_tls
from dcagen.runtime import Deployment

#: names we accept for systems, hosts and node ids (they become Zenoh key chunks and argv items)
NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]{0,127}$")
#: instance paths (dotted identifiers)
PATH_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic)/[A-Za-z0-9_.\-\[\]:]+:[0-9]{1,5}$")
#: an application key expression a host may serve or send to (relative to dca/<system>/)
APP_KEY_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*(/([A-Za-z0-9_\-]+|\*|\*\*|\{host\}))*$")
#: first chunks an application key may not take: the toolkit's own sections and run ids
RESERVED_RE = re.compile(r"^(exec|executer|time|r[0-9a-f]+)$")


class DeployError(ValueError):
    """The deployment file is wrong; the message names the place and the fix."""


@dataclass(frozen=True)
class HostSpec:
    """One logical host: its router's endpoints."""

    name: str
    listen: tuple[str, ...]
    connect: tuple[str, ...] = ()
    local: str = ""  #: the endpoint processes on this host connect to (default: the first listen one)
    cert: str = ""  #: this host's certificate (default: ``<tls dir>/<name>.crt``)
    key: str = ""  #: this host's private key (default: ``<tls dir>/<name>.key``)
    serve: tuple[str, ...] = ()  #: application keys under ``dca/<system>/`` it serves
    send: tuple[str, ...] = ()  #: application keys it puts on or queries
    config_db: str = ""  #: its configuration repository (``""``: as an embedded run finds one)
    config_key: str = ""  #: the key file of that repository's secrets (``""``: the default)

    @property
    def local_endpoint(self) -> str:
        return self.local or self.listen[0]

    @property
    def endpoints(self) -> tuple[str, ...]:
        return (*self.listen, *self.connect, *((self.local,) if self.local else ()))


@dataclass(frozen=True)
class DeployConfig:
    """A parsed ``deploy.toml`` (see the module docs)."""

    system: str
    hosts: Mapping[str, HostSpec]
    lease_ms: int = 1000
    runner_host: str = ""
    placement: str = "instance"
    user: str = ""
    password: str = ""
    alias: Mapping[str, str] = field(default_factory=dict)
    path: str = ""
    tls_dir: str = ""  #: the ``[tls] dir`` (absolute); ``""``: no TLS (only with ``insecure``)
    tls_ca: str = ""  #: the project CA's certificate (absolute)
    insecure: bool = False  #: loaded with ``--insecure``: plaintext links allowed
    time_master: str = ""  #: ``[time] master``: the host that ticks lock-step time (default: runner)
    time: TimeConfig = field(default_factory=TimeConfig)  #: ``[time]``: wall clock or lock-step

    @property
    def secured(self) -> bool:
        """Whether every link is mutual TLS with access control (a ``[tls]`` table)."""
        return bool(self.tls_ca)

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

    def placement_of(self, dep: Deployment, host: str) -> Placement:
        """Where every instance of ``dep`` runs under this deployment, seen from ``host``."""
        spec_hosts = {i.host for i in dep.instances}
        return Placement.of(dep, {h: self.host_of(h) for h in spec_hosts}, self.runner_host, host)

    def tls_files(self, host: str) -> TlsFiles:
        """The CA, certificate and key files of ``host``'s sessions (not read here)."""
        h = self.hosts[host]
        d = Path(self.tls_dir)
        return TlsFiles(
            Path(self.tls_ca),
            Path(h.cert) if h.cert else d / f"{host}.crt",
            Path(h.key) if h.key else d / f"{host}.key",
        )

    def router_config(self, host: str) -> zenoh.Config:
        """The Zenoh config of the router an executer runs for ``host``: TLS with client
        certificates and the access control of :func:`dcagen.dist.acl.router_acl` (unless
        insecure). Use :meth:`open_router` to open it: with ``[auth]`` a router also needs a
        password file, which that writes and removes around the open."""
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
        c = self._config("router", listen, connect, host)
        if self.secured:
            acl = router_acl(
                self.system, list(self.hosts), self.runner_host, host,
                serve={n: h.serve for n, h in self.hosts.items()},
                send={n: h.send for n, h in self.hosts.items()},
                time_master=self.time_master,
            )  # fmt: skip
            c.insert_json5("access_control", json.dumps(acl))
        return c

    def open_router(self, host: str) -> zenoh.Session:
        """Open ``host``'s router (see :meth:`router_config`). With ``[auth]`` the router
        checks passwords against a dictionary file, which Zenoh reads while opening: it is
        written in a private directory (0700, the file 0600) and removed as soon as the
        router is open, so no password is left on disk."""
        c = self.router_config(host)
        if not self.user:
            return zenoh.open(c)
        d = tempfile.mkdtemp(prefix="dca-zauth-")
        try:
            path = os.path.join(d, "usrpwd")
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as fh:
                fh.write(f"{self.user}:{self.password}\n")
            c.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(path))
            return zenoh.open(c)
        finally:
            shutil.rmtree(d, ignore_errors=True)

    def client_config(self, host: str) -> zenoh.Config:
        """The Zenoh config of a process (node, runner) on ``host``: a client of that host's
        router, presenting ``host``'s certificate."""
        return self._config("client", [], [self.hosts[host].local_endpoint], host)

    def _config(self, mode: str, listen: list[str], connect: list[str], host: str) -> zenoh.Config:
        c = zenoh_config(
            mode, listen, connect, lease_ms=self.lease_ms, user=self.user, password=self.password
        )
        if self.secured:
            try:
                apply_tls(c, self.tls_files(host), listen=mode == "router")
            except KeyFileError as e:
                raise DeployError(f"{self.path}: host {host}: {e}") from None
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


def _str_list(v: Any, where: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise DeployError(f'{where} must be a list of strings like ["tls/127.0.0.1:7447"]')
    for e in v:
        if not ENDPOINT_RE.match(e):
            raise DeployError(f"{where}: {e!r} is no Zenoh endpoint (write it as tls/ADDRESS:PORT)")
    return tuple(v)


def _app_keys(v: Any, where: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise DeployError(f'{where} must be a list of key expressions like ["world/**"]')
    for k in v:
        if not APP_KEY_RE.match(k) or RESERVED_RE.match(k.split("/")[0]):
            raise DeployError(
                f"{where}: {k!r}: give a key expression under dca/<system>/ that starts with a name "
                'of your own (not exec, executer or a run id), e.g. "world/**"'
            )
    return tuple(v)


def _path_in(base: Path, v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise DeployError(f"{where} must be a file or directory name")
    return str((base / Path(v).expanduser()).resolve())


def parse_deploy(
    text: str, *, path: str = "deploy.toml", base: Path | None = None, insecure: bool = False
) -> DeployConfig:
    """Parse a deployment file's text (``base`` resolves the relative file names). Without
    ``insecure``, a file with no ``[tls]`` table or a plaintext endpoint is refused."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise DeployError(f"{path}: not valid TOML: {e}") from None
    base = base if base is not None else Path(path).resolve().parent
    if "key" in doc or "key_file" in doc:
        raise DeployError(
            f"{path}: key/key_file (the shared HMAC key of the executers) is no longer used: "
            "remove it; executers sign with the keys of [executers] (see docs/distributed.md)"
        )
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
            raise DeployError(f'{where}: needs listen = ["tls/ADDRESS:PORT"]')
        listen = _str_list(h["listen"], f"{where}.listen")
        if not listen:
            raise DeployError(f"{where}.listen is empty; give the router's endpoint")
        connect = _str_list(h.get("connect", []), f"{where}.connect")
        local = h.get("local", "")
        if local:
            _str_list([local], f"{where}.local")
        cert = _path_in(base, h["cert"], f"{where}.cert") if "cert" in h else ""
        key = _path_in(base, h["key"], f"{where}.key") if "key" in h else ""
        serve = _app_keys(h.get("serve", []), f"{where}.serve")
        send = _app_keys(h.get("send", []), f"{where}.send")
        db, db_key = _config_files(doc.get("config", {}), h, name, path, base)
        hosts[name] = HostSpec(name, listen, connect, local, cert, key, serve, send, db, db_key)
    lease = doc.get("lease_ms", 1000)
    if not isinstance(lease, int) or not 50 <= lease <= 60_000:
        raise DeployError(f"{path}: lease_ms = {lease!r}: give milliseconds between 50 and 60000")
    runner = doc.get("runner_host", next(iter(hosts)))
    if runner not in hosts:
        raise DeployError(f"{path}: runner_host = {runner!r} is not among [hosts]")
    placement = doc.get("placement", "instance")
    if placement not in ("instance", "host"):
        raise DeployError(f'{path}: placement = {placement!r}: use "instance" or "host"')
    time_doc = doc.get("time", {})
    master = time_doc.get("master", "") if isinstance(time_doc, dict) else ""
    if master and master not in hosts:
        raise DeployError(f"{path}: [time] master = {master!r} is not among [hosts]")
    try:
        timing = time_config(time_doc, path)
    except ValueError as e:
        raise DeployError(str(e)) from None
    tls_dir, tls_ca = _tls_table(doc.get("tls"), path, base)
    _check_plaintext(hosts, path, secured=bool(tls_ca), insecure=insecure)
    auth = doc.get("auth", {})
    user = str(auth.get("user", "")) if isinstance(auth, dict) else ""
    password = ""
    if isinstance(auth, dict):
        if "password" in auth:
            password = str(auth["password"])
        elif "password_file" in auth:
            pf = base / str(auth["password_file"])
            try:
                password = read_secret(pf).decode("utf-8", "replace").strip()
            except KeyFileError as e:
                raise DeployError(f"{path}: [auth] password_file: {e}") from None
    alias = doc.get("alias", {})
    if not isinstance(alias, dict) or not all(isinstance(v, str) and v in hosts for v in alias.values()):
        raise DeployError(f"{path}: [alias] maps spec host names to names among [hosts]")
    return DeployConfig(
        system=system,
        hosts=hosts,
        lease_ms=lease,
        runner_host=runner,
        placement=placement,
        user=user,
        password=password,
        alias=dict(alias),
        path=path,
        tls_dir=tls_dir,
        tls_ca=tls_ca,
        insecure=insecure,
        time_master=str(master),
        time=timing,
    )


def _config_files(t: Any, h: Mapping[str, Any], host: str, path: str, base: Path) -> tuple[str, str]:
    """``(db, key_file)`` of ``host``'s configuration repository (absolute; ``""`` for none
    named): its ``[hosts]`` table's ``config_db``/``config_key``, else the ``[config]`` table's
    ``db``/``key_file`` with ``{host}`` replaced by its name."""
    if not isinstance(t, dict):
        raise DeployError(f'{path}: [config] is a table: db = "config/{{host}}.sqlite"')
    unknown = sorted(set(t) - {"db", "key_file"})
    if unknown:
        raise DeployError(f"{path}: [config] has no field {unknown[0]!r} (db, key_file)")
    out = []
    for own, shared in (("config_db", "db"), ("config_key", "key_file")):
        if own in h:
            out.append(_path_in(base, h[own], f'{path}: [hosts."{host}"].{own}'))
        elif shared in t:
            v = t[shared]
            out.append(_path_in(base, v.replace("{host}", host) if isinstance(v, str) else v,
                                f"{path}: [config] {shared}"))  # fmt: skip
        else:
            out.append("")
    return out[0], out[1]


def _tls_table(t: Any, path: str, base: Path) -> tuple[str, str]:
    """``(dir, ca)`` of the ``[tls]`` table, absolute (``("", "")`` without one)."""
    if t is None:
        return "", ""
    if not isinstance(t, dict) or not ("dir" in t or "ca" in t):
        raise DeployError(f'{path}: [tls] needs dir = "KEYS_DIR" (made by `dca keys init KEYS_DIR`)')
    unknown = sorted(set(t) - {"dir", "ca"})
    if unknown:
        raise DeployError(f"{path}: [tls] has no field {unknown[0]!r} (dir, ca)")
    d = _path_in(base, t["dir"], f"{path}: [tls] dir") if "dir" in t else str(base)
    ca = _path_in(base, t["ca"], f"{path}: [tls] ca") if "ca" in t else str(Path(d) / "ca.crt")
    return d, ca


def _check_plaintext(hosts: Mapping[str, HostSpec], path: str, *, secured: bool, insecure: bool) -> None:
    for h in hosts.values():
        for e in h.endpoints:
            proto = e.split("/", 1)[0]
            if secured and proto != "tls":
                raise DeployError(
                    f'{path}: [hosts."{h.name}"]: {e!r} is not TLS, but the deployment has [tls]: '
                    f"write it as tls/{e.split('/', 1)[1]}"
                )
            if not secured and proto == "tls":
                raise DeployError(
                    f'{path}: [hosts."{h.name}"]: {e!r} is a TLS endpoint but there is no [tls] table: '
                    'add [tls] dir = "KEYS_DIR" (see `dca keys --help`)'
                )
    if not secured and not insecure:
        raise DeployError(
            f"{path}: no [tls] table, so every link would be plaintext ({INSECURE_COST}). "
            f"Make keys with `dca keys init KEYS_DIR` and `dca keys issue --deploy {path}`, add "
            '[tls] dir = "KEYS_DIR" and write the endpoints as tls/ADDRESS:PORT; or give '
            "--insecure to run in the clear anyway"
        )


def load_deploy(path: str | Path, *, insecure: bool = False) -> DeployConfig:
    """Read and parse a deployment file (see :func:`parse_deploy`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise DeployError(f"{p}: cannot read the deployment file: {e.strerror}") from None
    return parse_deploy(text, path=str(p), base=p.resolve().parent, insecure=insecure)
