"""Signed executer requests and replies: Ed25519, bound to their target, fresh, used once.

Who holds which key (the files of the deployment's ``[executers] keys_dir``, see
:func:`write_deploy_keys`):

* ``requests.key`` — the *requester's* private key. Only the runner (``dca run
  --deploy``) reads it; executers hold only ``requests.pub``, so no executer and no
  node, on any host, can sign a request.
* ``executer-<host>.key`` — that host's executer signs its replies and exit notices
  with it; the runner verifies them with ``executer-<host>.pub``.

Private key files must not be readable by group or others (:func:`load_private_key`
refuses them with the ``chmod`` to run).

A request is the JSON object ``{"v", "op", "body", "to", "system", "ts", "nonce",
"sig"}``: ``to`` is the target host, ``body`` carries every argument of the operation
(the run id among them), and ``sig`` is the hex Ed25519 signature of the canonical JSON
(sorted keys, no spaces, ASCII, no NaN) of all the other fields. A :class:`Verifier`
accepts a request only if

* it is at most :data:`MAX_BYTES` of JSON, an object with exactly those fields, each of
  its type (``ts`` a finite number; ``nonce`` and ``sig`` hex; no NaN, no duplicate
  keys) — otherwise *malformed* or *unauthenticated*,
* the signature verifies with the requester's public key — otherwise *forged*,
* ``to`` and ``system`` are this executer's — otherwise *misdirected* (a request signed
  for one host is refused by every other),
* ``ts`` is within ``window`` seconds of this host's clock — otherwise *stale*,
* its nonce was never accepted before — otherwise *replayed*. Accepted nonces are kept
  in a :class:`NonceStore` file in the executer's state directory (written before the
  request is acted on) until they are too old to be fresh, so a replay is refused
  after a restart too.

Every refusal raises :class:`AuthError` (and nothing else) whose message is the reason
that is logged. A reply ``{"v", "from", "system", "re", "ok", "answer", "reason",
"sig"}`` names the request it answers (``re`` = the request's nonce) and is signed by
the executer; :func:`verify_reply` checks it against the host's public key.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import secrets
import threading
import time
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from dcagen.config.keyfiles import KeyFileError, read_checked

VERSION = 2
MAX_BYTES = 64 * 1024
REQUEST_FIELDS = frozenset({"v", "op", "body", "to", "system", "ts", "nonce", "sig"})
REPLY_FIELDS = frozenset({"v", "from", "system", "re", "ok", "answer", "reason", "sig"})
NOTICE_FIELDS = frozenset({"v", "from", "system", "notice", "ts", "sig"})
NONCE_RE = re.compile(r"^[0-9a-f]{16,64}$")
SIG_RE = re.compile(r"^[0-9a-f]{128}$")
OP_RE = re.compile(r"^[a-z_]{1,32}$")
HOST_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]{0,127}$")


class AuthError(ValueError):
    """A request or reply was refused; the message says why."""


# ====================================================================== keys
def load_private_key(path: Path) -> Ed25519PrivateKey:
    """The Ed25519 private key in ``path`` (PEM), refused if group or others may read it
    (:func:`dcagen.config.keyfiles.read_checked`)."""
    data = read_checked(path, secret=True)
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as e:
        raise KeyFileError(f"{path}: not a PEM private key ({e})") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise KeyFileError(f"{path}: not an Ed25519 key (make the executer keys with `dca keys issue --deploy FILE`)")
    return key


def load_public_key(path: Path) -> Ed25519PublicKey:
    """The Ed25519 public key in ``path`` (PEM), refused if others may replace it."""
    data = read_checked(path, secret=False, what="public key")
    try:
        key = serialization.load_pem_public_key(data)
    except ValueError as e:
        raise KeyFileError(f"{path}: not a PEM public key ({e})") from None
    if not isinstance(key, Ed25519PublicKey):
        raise KeyFileError(f"{path}: not an Ed25519 public key")
    return key


def write_keypair(private: Path) -> Path:
    """Write a new Ed25519 key: ``private`` (mode 0600) and ``private`` with suffix ``.pub``
    (returned). An existing private key is never overwritten."""
    key = Ed25519PrivateKey.generate()
    pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    private.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(private, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as fh:
        fh.write(pem)
    pub = private.with_suffix(".pub")
    pub.write_bytes(
        key.public_key().public_bytes(
            serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo
        )
    )
    return pub


def write_deploy_keys(keys_dir: Path, hosts: Iterable[str]) -> None:
    """The requester's key and one executer key per host in ``keys_dir`` (made 0700)."""
    keys_dir.mkdir(parents=True, exist_ok=True)
    keys_dir.chmod(0o700)
    write_keypair(keys_dir / "requests.key")
    for h in hosts:
        write_keypair(keys_dir / f"executer-{h}.key")


@dataclass(frozen=True)
class DeployKeys:
    """Where a deployment's executer keys are (``[executers] keys_dir``, relative to the file)."""

    keys_dir: Path

    @property
    def request_key(self) -> Path:
        return self.keys_dir / "requests.key"

    @property
    def request_pub(self) -> Path:
        return self.keys_dir / "requests.pub"

    def executer_key(self, host: str) -> Path:
        return self.keys_dir / f"executer-{host}.key"

    def executer_pub(self, host: str) -> Path:
        return self.keys_dir / f"executer-{host}.pub"


def deploy_keys(deploy_path: str) -> DeployKeys:
    """The ``[executers]`` table of the deployment file at ``deploy_path``."""
    p = Path(deploy_path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise KeyFileError(f"{p}: cannot read the deployment file ({e})") from None
    table = doc.get("executers")
    if not isinstance(table, dict) or not isinstance(table.get("keys_dir"), str):
        raise KeyFileError(
            f'{p}: no [executers] keys_dir = "DIR": the executers\' signing keys (see docs/distributed.md)'
        )
    return DeployKeys(p.resolve().parent / table["keys_dir"])


# ====================================================================== canonical JSON
def canonical(obj: dict[str, Any]) -> bytes:
    """The bytes that are signed: sorted keys, no spaces, ASCII only, no NaN/Infinity."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode()


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise ValueError("a key appears twice")
    return out


def parse_json(data: bytes) -> Any:
    """Strict JSON (no NaN/Infinity, no duplicate keys, bounded size); ValueError otherwise."""
    if len(data) > MAX_BYTES:
        raise ValueError(f"more than {MAX_BYTES} bytes")
    try:
        return json.loads(data, parse_constant=_no_constant, object_pairs_hook=_no_duplicates)
    except RecursionError:
        raise ValueError("nested too deeply") from None
    except UnicodeDecodeError:
        raise ValueError("not UTF-8") from None


def nonce_of(data: bytes) -> str:
    """The nonce a request claims (what its reply's ``re`` names), or ``""``."""
    with contextlib.suppress(Exception):
        obj = parse_json(data)
        n = obj.get("nonce") if isinstance(obj, dict) else None
        if isinstance(n, str) and NONCE_RE.match(n):
            return n
    return ""


def _sign(key: Ed25519PrivateKey, fields: dict[str, Any]) -> bytes:
    sig = key.sign(canonical(fields)).hex()
    return json.dumps({**fields, "sig": sig}, allow_nan=False).encode()


def _verify_sig(pub: Ed25519PublicKey, obj: dict[str, Any]) -> bool:
    sig = obj["sig"]
    if not isinstance(sig, str) or not SIG_RE.match(sig):
        return False
    try:
        pub.verify(bytes.fromhex(sig), canonical({k: v for k, v in obj.items() if k != "sig"}))
    except (InvalidSignature, ValueError):
        return False
    return True


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


# ====================================================================== requests
def sign_request(
    key: Ed25519PrivateKey, op: str, body: dict[str, Any], *, to: str, system: str,
    ts: float | None = None, nonce: str | None = None,
) -> bytes:  # fmt: skip
    """The signed request (bytes of JSON) for ``op`` with ``body`` to the executer of ``to``."""
    fields = {
        "v": VERSION, "op": op, "body": body, "to": to, "system": system,
        "ts": time.time() if ts is None else ts, "nonce": secrets.token_hex(16) if nonce is None else nonce,
    }  # fmt: skip
    return _sign(key, fields)


class NonceStore:
    """The nonces of accepted requests, each kept until ``horizon`` seconds after its
    timestamp; in a file (one JSON line per nonce, fsync'd) when ``path`` is given."""

    def __init__(self, path: Path | None, horizon: float, now: float) -> None:
        self.path = path
        self.horizon = horizon
        self._seen: dict[str, float] = {}
        self._lock = threading.Lock()
        if path is not None:
            if path.exists():
                for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
                    with contextlib.suppress(ValueError, TypeError, KeyError, AttributeError):
                        rec = json.loads(line)
                        if isinstance(rec["n"], str) and _finite(rec["t"]):
                            self._seen[rec["n"]] = float(rec["t"])
            self._prune(now)
            tmp = path.with_suffix(".tmp")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as fh:
                for n, t in self._seen.items():
                    fh.write(json.dumps({"n": n, "t": t}) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)

    def _prune(self, now: float) -> None:
        for n, t in list(self._seen.items()):
            if abs(now - t) > self.horizon:
                del self._seen[n]

    def add(self, nonce: str, ts: float, now: float) -> bool:
        """Record ``nonce``; False if it was recorded before (a replay)."""
        with self._lock:
            self._prune(now)
            if nonce in self._seen:
                return False
            if self.path is not None:  # written before the request is acted on
                with open(self.path, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps({"n": nonce, "t": ts}) + "\n")
                    fh.flush()
                    os.fsync(fh.fileno())
            self._seen[nonce] = ts
            return True


@dataclass(frozen=True)
class Request:
    """An accepted request."""

    op: str
    body: dict[str, Any]
    nonce: str


class Verifier:
    """Checks signed requests to ``host`` of ``system`` (see the module docs); thread-safe."""

    def __init__(
        self, pub: Ed25519PublicKey | None, host: str, system: str, *, window: float = 30.0,
        clock: Callable[[], float] = time.time, state_dir: Path | None = None,
    ) -> None:  # fmt: skip
        self.pub = pub
        self.host = host
        self.system = system
        self.window = window
        self.clock = clock
        path = None if state_dir is None else state_dir / "nonces.jsonl"
        self.nonces = NonceStore(path, 2 * window, clock())

    def verify(self, data: bytes) -> Request:
        """The accepted request; :class:`AuthError` (only) otherwise."""
        try:
            return self._verify(data)
        except AuthError:
            raise
        except Exception as e:  # a check above missed a case: still a refusal, never a crash
            raise AuthError(f"malformed: {type(e).__name__}: {e}") from None

    def _verify(self, data: bytes) -> Request:
        if self.pub is None:
            raise AuthError("unauthenticated: this executer has no requester key, so it accepts no request")
        try:
            obj = parse_json(data)
        except ValueError as e:
            raise AuthError(f"malformed: the request is not strict JSON ({e})") from None
        if not isinstance(obj, dict) or set(obj) != REQUEST_FIELDS:
            raise AuthError(
                "unauthenticated: the request is not a signed request "
                f"(needs exactly {', '.join(sorted(REQUEST_FIELDS))})"
            )
        if obj["v"] != VERSION or isinstance(obj["v"], bool):
            raise AuthError(f"malformed: protocol version {obj['v']!r}; this executer speaks {VERSION}")
        op, body, to, system, ts, nonce = (obj[k] for k in ("op", "body", "to", "system", "ts", "nonce"))
        if not isinstance(op, str) or not OP_RE.match(op):
            raise AuthError("malformed: op must be a short lower-case name")
        if not isinstance(body, dict):
            raise AuthError("malformed: body must be an object")
        if not (
            isinstance(to, str) and HOST_RE.match(to) and isinstance(system, str) and HOST_RE.match(system)
        ):
            raise AuthError("malformed: to and system must be names")
        if not _finite(ts):
            raise AuthError("malformed: ts must be a finite number")
        if not isinstance(nonce, str) or not NONCE_RE.match(nonce):
            raise AuthError("malformed: nonce must be 16 to 64 lower-case hex digits")
        if not isinstance(obj["sig"], str) or not SIG_RE.match(obj["sig"]):
            raise AuthError("malformed: sig must be 128 lower-case hex digits")
        if not _verify_sig(self.pub, obj):
            raise AuthError("forged: the signature does not verify (not the requester's key, or altered)")
        if to != self.host or system != self.system:
            raise AuthError(f"misdirected: signed for {to} of {system}, this is {self.host} of {self.system}")
        now = self.clock()
        if abs(now - ts) > self.window:
            raise AuthError(
                f"stale: the request is {now - ts:+.1f} s off this host's clock (window ±{self.window:g} s)"
            )
        if not self.nonces.add(nonce, float(ts), now):
            raise AuthError("replayed: this nonce was used before")
        return Request(op, body, nonce)


# ====================================================================== replies and notices
def sign_reply(
    key: Ed25519PrivateKey, host: str, system: str, re_nonce: str, *, answer: dict[str, Any] | None = None,
    reason: str = "",
) -> bytes:  # fmt: skip
    """The executer's signed reply to the request whose nonce is ``re_nonce``: ``answer``
    if it was done, else the refusal's ``reason``."""
    fields = {"v": VERSION, "from": host, "system": system, "re": re_nonce, "ok": answer is not None,
              "answer": answer, "reason": reason}  # fmt: skip
    return _sign(key, fields)


def verify_reply(pub: Ed25519PublicKey, data: bytes, *, host: str, system: str, nonce: str) -> dict[str, Any]:
    """The reply's fields if ``host``'s executer signed it for the request ``nonce``;
    :class:`AuthError` for anything else (a fake, a replayed or a misdirected reply)."""
    try:
        obj = parse_json(data)
    except ValueError as e:
        raise AuthError(f"malformed reply ({e})") from None
    if not isinstance(obj, dict) or set(obj) != REPLY_FIELDS:
        raise AuthError("unauthenticated reply: not a signed reply")
    if not _verify_sig(pub, obj):
        raise AuthError(f"forged reply: not signed by the executer of {host}")
    if obj["from"] != host or obj["system"] != system or obj["re"] != nonce:
        raise AuthError("misdirected reply: it answers another request or comes from another host")
    if not isinstance(obj["ok"], bool) or not isinstance(obj["reason"], str):
        raise AuthError("malformed reply: ok must be a boolean and reason a string")
    if obj["ok"] and not isinstance(obj["answer"], dict):
        raise AuthError("malformed reply: an accepted request's answer must be an object")
    return obj


def sign_notice(key: Ed25519PrivateKey, host: str, system: str, notice: dict[str, Any]) -> bytes:
    """A signed one-way message from ``host``'s executer (e.g. a node's exit)."""
    return _sign(key, {"v": VERSION, "from": host, "system": system, "notice": notice, "ts": time.time()})


def verify_notice(pub: Ed25519PublicKey, data: bytes, *, host: str, system: str) -> dict[str, Any]:
    """The notice of a message :func:`sign_notice` made for ``host``; :class:`AuthError` otherwise."""
    try:
        obj = parse_json(data)
    except ValueError as e:
        raise AuthError(f"malformed notice ({e})") from None
    if not isinstance(obj, dict) or set(obj) != NOTICE_FIELDS or not _verify_sig(pub, obj):
        raise AuthError(f"unauthenticated notice: not signed by the executer of {host}")
    if obj["from"] != host or obj["system"] != system or not isinstance(obj["notice"], dict):
        raise AuthError("misdirected notice")
    notice: dict[str, Any] = obj["notice"]
    return notice
