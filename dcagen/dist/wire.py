"""The wire format of the runtime's messages: one JSON object per message.

``{"t": "Start", "f": {...the dataclass fields...}, "lc": 17}`` where ``lc`` is the
sender's Lamport clock (it orders the trace of a run that spans processes, see
:mod:`dcagen.dist.zenoh_transport`). Only the message types of
:mod:`dcagen.runtime.messages` decode; anything else is a :class:`WireError`.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from dcagen.runtime.messages import Ended, Init, Message, Ready, Report, Start, Started, Stop, Stopped

_TYPES: dict[str, type[Any]] = {
    c.__name__: c for c in (Init, Ready, Start, Started, Ended, Stop, Stopped, Report)
}


class WireError(ValueError):
    """A message that does not decode (malformed JSON, an unknown type, wrong fields)."""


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
        lc = int(obj.get("lc", 0))
    except (ValueError, KeyError, TypeError) as e:
        raise WireError(f"undecodable message ({type(e).__name__}: {e})") from None
    for f in dataclasses.fields(msg):
        want = {"str": str, "int": int, "float": float}.get(str(f.type), object)
        if not isinstance(getattr(msg, f.name), want):
            raise WireError(f"{obj['t']}.{f.name} must be {f.type}")
    return msg, lc, obj


def key_chunk(path: str) -> str:
    """An instance path as Zenoh key chunks: ``main.task.a`` -> ``main/task/a``; ``""`` (the
    runtime, the root's parent) -> ``_runtime``."""
    return path.replace(".", "/") if path else "_runtime"


def path_of_chunk(chunk: str) -> str:
    return "" if chunk == "_runtime" else chunk.replace("/", ".")
