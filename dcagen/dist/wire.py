"""The wire format of the runtime's messages: one JSON object per message.

``{"t": "Start", "f": {...the dataclass fields...}, "lc": 17}`` where ``lc`` is the
sender's Lamport clock (it orders the trace of a run that spans processes, see
:mod:`dcagen.dist.zenoh_transport`). Only the message types of
:mod:`dcagen.runtime.messages` decode; anything else is a :class:`WireError`.

A clock value is an integer count of microseconds (a hybrid logical clock that follows real
time): :func:`check_lc` refuses one that is not, is negative, or is more than
:data:`MAX_AHEAD_US` ahead of this host's real time. Without that bound one message with
``lc = 9e18`` would push every node's clock to the end of time and put the sender's labels
wherever it liked in the merged trace.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from typing import Any

from dcagen.runtime.messages import Ended, Init, Message, Ready, Report, Start, Started, Stop, Stopped

#: how far a clock value may be ahead of this host's real time (hosts' clocks must agree this well)
MAX_AHEAD_US = 60_000_000

_TYPES: dict[str, type[Any]] = {
    c.__name__: c for c in (Init, Ready, Start, Started, Ended, Stop, Stopped, Report)
}


class WireError(ValueError):
    """A message that does not decode (malformed JSON, an unknown type, wrong fields)."""


def check_lc(v: object) -> int:
    """``v`` as a clock value, or :class:`WireError` (see the module docs)."""
    whole = isinstance(v, int) or (isinstance(v, float) and math.isfinite(v) and v.is_integer())
    if isinstance(v, bool) or not whole:
        raise WireError(f"the clock value {v!r} is not an integer")
    assert isinstance(v, int | float)
    lc = int(v)
    if lc < 0:
        raise WireError(f"the clock value {lc} is negative")
    ahead = lc - int(time.time() * 1e6)
    if ahead > MAX_AHEAD_US:
        raise WireError(
            f"the clock value {lc} is {ahead / 1e6:.0f} s ahead of this host's clock "
            f"(at most {MAX_AHEAD_US / 1e6:.0f} s: are the hosts' clocks synchronised?)"
        )
    return lc


def encode(msg: Message, lc: int, **extra: Any) -> bytes:
    obj: dict[str, Any] = {"t": type(msg).__name__, "f": dataclasses.asdict(msg), "lc": lc}
    obj.update(extra)
    return json.dumps(obj, separators=(",", ":")).encode()


def decode(data: bytes) -> tuple[Message, int, dict[str, Any]]:
    """``(message, lamport clock, the whole object)``."""
    try:
        obj = json.loads(data)
        cls = _TYPES[obj["t"]]
        fields = obj["f"]
        if not isinstance(fields, dict):
            raise TypeError("fields are not an object")
        msg = cls(**fields)
    except (ValueError, KeyError, TypeError) as e:
        raise WireError(f"undecodable message ({type(e).__name__}: {e})") from None
    lc = check_lc(obj.get("lc", 0))
    for f in dataclasses.fields(msg):
        want = {"str": str, "int": int, "float": float}.get(str(f.type), object)
        v = getattr(msg, f.name)
        if not isinstance(v, want) or (want is int and isinstance(v, bool)):
            raise WireError(f"{obj['t']}.{f.name} must be {f.type}")
    return msg, lc, obj


def key_chunk(path: str) -> str:
    """An instance path as Zenoh key chunks: ``main.task.a`` -> ``main/task/a``; ``""`` (the
    runtime, the root's parent) -> ``_runtime``."""
    return path.replace(".", "/") if path else "_runtime"


def path_of_chunk(chunk: str) -> str:
    return "" if chunk == "_runtime" else chunk.replace("/", ".")
