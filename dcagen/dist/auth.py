"""Signed executer requests: HMAC-SHA256 with a per-deployment key, timestamp and nonce.

A request is the JSON object ``{"op", "body", "ts", "nonce", "sig"}``; ``sig`` is the
hex HMAC-SHA256 of the canonical JSON (sorted keys, no spaces) of the other four
fields. A :class:`Verifier` accepts a request only if

* it is well-formed JSON with exactly those fields,
* the signature matches (constant-time comparison),
* ``ts`` is within ``window`` seconds of the verifier's clock, and
* its ``nonce`` has not been seen within the window (a replay is refused; nonces
  older than the window are forgotten, and so are requests that old).

Every refusal raises :class:`AuthError` whose message is the reason that is logged.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any

FIELDS = frozenset({"op", "body", "ts", "nonce", "sig"})


class AuthError(ValueError):
    """A request was refused; the message says why."""


def _canonical(op: str, body: Any, ts: float, nonce: str) -> bytes:
    return json.dumps(
        {"op": op, "body": body, "ts": ts, "nonce": nonce}, sort_keys=True, separators=(",", ":")
    ).encode()


def sign_request(
    key: bytes, op: str, body: Any, *, ts: float | None = None, nonce: str | None = None
) -> bytes:
    """The signed request (bytes of JSON) for ``op`` with ``body``."""
    if not key:
        raise AuthError("no signing key: set key or key_file in the deployment file")
    ts = time.time() if ts is None else ts
    nonce = secrets.token_hex(16) if nonce is None else nonce
    sig = hmac.new(key, _canonical(op, body, ts, nonce), hashlib.sha256).hexdigest()
    return json.dumps({"op": op, "body": body, "ts": ts, "nonce": nonce, "sig": sig}).encode()


class Verifier:
    """Checks signed requests (see the module docs); thread-safe."""

    def __init__(self, key: bytes, *, window: float = 30.0, clock: Callable[[], float] = time.time) -> None:
        self.key = key
        self.window = window
        self.clock = clock
        self._seen: dict[str, float] = {}
        self._lock = threading.Lock()

    def verify(self, data: bytes) -> tuple[str, Any]:
        """``(op, body)`` of an authentic, fresh request; :class:`AuthError` otherwise."""
        if not self.key:
            raise AuthError("unauthenticated: this executer has no key, so it accepts no request")
        try:
            obj = json.loads(data)
        except ValueError:
            raise AuthError("malformed: the request is not JSON") from None
        if not isinstance(obj, dict) or set(obj) != FIELDS:
            raise AuthError("unauthenticated: the request is not signed (needs op, body, ts, nonce, sig)")
        op, body, ts, nonce, sig = obj["op"], obj["body"], obj["ts"], obj["nonce"], obj["sig"]
        if not (isinstance(op, str) and isinstance(nonce, str) and isinstance(sig, str)):
            raise AuthError("malformed: op, nonce and sig must be strings")
        if not isinstance(ts, int | float) or isinstance(ts, bool):
            raise AuthError("malformed: ts must be a number")
        want = hmac.new(self.key, _canonical(op, body, ts, nonce), hashlib.sha256).hexdigest()
        if not hmac.compare_digest(want, sig):
            raise AuthError("forged: the signature does not match (wrong key, or the request was altered)")
        now = self.clock()
        with self._lock:  # forget nonces older than any request that could still be fresh
            for n, t in list(self._seen.items()):
                if now - t > 2 * self.window:
                    del self._seen[n]
        if abs(now - ts) > self.window:
            raise AuthError(
                f"stale: the request is {now - ts:+.1f} s off this host's clock (window ±{self.window:g} s)"
            )
        with self._lock:
            if nonce in self._seen:
                raise AuthError("replayed: this nonce was used before")
            self._seen[nonce] = now
        return op, body
