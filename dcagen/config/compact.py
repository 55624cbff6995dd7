"""Compaction of the replica log: what every replica has acknowledged folds into a snapshot.

The log (:mod:`dcagen.config.replica`) is a Yjs array with one element per transaction.
Each element carries the Yjs id of its own item, ``(client, clock)``, so that a replica can
tell which elements a peer has from the peer's *state vector* (client -> the next clock it
lacks): element ``(c, k)`` is in a replica whose state vector is ``sv`` iff ``k < sv[c]``.

Replicas acknowledge by sending their state vector (:func:`decode_state`). Once every
replica known to the team has acknowledged a state vector, the elements below all of them
(:func:`covered`) are in every replica's ``history`` table already; the team's *leader*
(the least name it knows) then deletes them from the array and appends one snapshot element
that holds, per key, their winning record (:func:`fold`, the rule of
:attr:`~dcagen.config.store.Record.order`). Yjs garbage-collects deleted content, so the
document keeps a few bytes per folded run of items instead of every record ever written;
a late joiner gets the snapshot and the tail. The losing records of a folded range stay in
the history of every replica that acknowledged them (all of the team at the time), not in
the log. Deletes are idempotent and a snapshot's records are already known everywhere, so two
replicas that compact at once (two leaders during a change of the team) do no harm.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from dcagen.config.signing import Invalid, Proof, Signer, b64, element_message, unb64
from dcagen.config.store import Record
from dcagen.config.values import ValueType

__all__ = [
    "Element",
    "covered",
    "decode_state",
    "fold",
    "fold_signed",
    "from_json",
    "runs",
    "to_json",
    "unaccounted",
]


def _varuint(data: bytes, at: int) -> tuple[int, int]:
    """lib0's variable-length unsigned int at ``data[at:]``: ``(value, next offset)``."""
    value, shift = 0, 0
    while True:
        if at >= len(data):
            raise ValueError("truncated state vector")
        b = data[at]
        at += 1
        value |= (b & 0x7F) << shift
        if b < 0x80:
            return value, at
        shift += 7
        if shift > 63:
            raise ValueError("malformed state vector")


def decode_state(data: bytes) -> dict[int, int]:
    """A Yjs state vector (``Doc.get_state()``): client id -> the first clock it lacks.
    Raises ``ValueError`` on bytes that are not one."""
    n, at = _varuint(data, 0)
    out: dict[int, int] = {}
    for _ in range(n):
        client, at = _varuint(data, at)
        clock, at = _varuint(data, at)
        out[client] = clock
    if at != len(data):
        raise ValueError("trailing bytes after the state vector")
    return out


@dataclass(frozen=True)
class Element:
    """One element of the log: a transaction's records, or a snapshot of folded ones.
    ``ident`` is its own Yjs item id (``None`` for an element written before ids were).
    Signed (:mod:`dcagen.config.signing`): ``proofs`` (one per record), its maker ``by``, the
    maker's ``seal`` over :meth:`body`, and the signers' certificates (DER, by name)."""

    records: tuple[Record, ...]
    ident: tuple[int, int] | None = None
    snapshot: bool = False
    proofs: tuple[Proof, ...] = ()
    by: str = ""
    seal: bytes = b""
    certs: tuple[tuple[str, bytes], ...] = ()

    def body(self) -> dict[str, object]:
        """What the seal covers (see :func:`dcagen.config.signing.element_message`)."""
        rows = [[*_row(r), p.signer, b64(p.sig)] for r, p in zip(self.records, self.proofs, strict=True)]
        out: dict[str, object] = {"id": list(self.ident or ()), "r": rows, "by": self.by}
        if self.snapshot:
            out["snap"] = 1
        return out


def _row(r: Record) -> list[object]:
    return [r.key, r.type.value, r.text, r.at, r.who, r.host, r.clock, r.txn]


def to_json(
    records: Sequence[Record],
    ident: tuple[int, int],
    snapshot: bool = False,
    *,
    signer: Signer | None = None,
    proofs: Sequence[Proof] | None = None,
    certs: Mapping[str, bytes] | None = None,
) -> str:
    """An element's text. With ``signer``: each record with its proof (``proofs``, those of a
    snapshot's records; by default ``signer`` signs each one), sealed by ``signer``, with the
    certificates of everyone who signed (``certs``: the others', by name)."""
    if signer is None:
        body: dict[str, object] = {"id": list(ident), "r": [_row(r) for r in records]}
        if snapshot:
            body["snap"] = 1
        return json.dumps(body, separators=(",", ":"))
    got = tuple(proofs) if proofs is not None else tuple(signer.proof(r) for r in records)
    e = Element(tuple(records), ident, snapshot, got, signer.name)
    body = e.body()
    have = {**(certs or {}), signer.name: signer.cert_der}
    body["s"] = b64(signer.sign(element_message(body)))
    body["c"] = {n: b64(have[n]) for n in sorted({p.signer for p in got} | {signer.name})}
    return json.dumps(body, separators=(",", ":"))


def from_json(text: str) -> Element:
    """An element from its text; ``ValueError`` for text that is not one."""
    try:
        body = json.loads(text)
        if isinstance(body, list):  # written before elements carried their id: never folded
            return Element(tuple(r for r, _ in _rows(body)))
        ident = body["id"]
        rows = list(_rows(body["r"]))
        records = tuple(r for r, _ in rows)
        proofs = tuple(p for _, p in rows if p is not None)
        if proofs and len(proofs) != len(records):
            raise ValueError("an element with signed and unsigned rows")
        certs = tuple((str(n), unb64(c)) for n, c in dict(body.get("c", {})).items())
        seal = unb64(body["s"]) if "s" in body else b""
        return Element(
            records, (int(ident[0]), int(ident[1])), bool(body.get("snap")), proofs,
            str(body.get("by", "")), seal, certs,
        )  # fmt: skip
    except (KeyError, IndexError, TypeError, ValueError, Invalid) as e:
        raise ValueError(f"not an element of the log ({type(e).__name__}: {e})") from None


def _rows(rows: Iterable[Sequence[object]]) -> Iterable[tuple[Record, Proof | None]]:
    for row in rows:
        k, t, v, a, w, h, c, x, *signed = row
        r = Record(str(k), ValueType(t), str(v), str(a), str(w), str(h), int(str(c)), str(x))
        if not signed:
            yield r, None
        elif len(signed) == 2:
            yield r, Proof(str(signed[0]), unb64(signed[1]))
        else:
            raise ValueError("a row of the log with a malformed signature")


def covered(element: Element, acks: Iterable[Mapping[int, int]]) -> bool:
    """Whether every state vector of ``acks`` holds ``element``."""
    if element.ident is None:
        return False
    client, clock = element.ident
    return all(clock < sv.get(client, 0) for sv in acks)


def fold(elements: Iterable[Element]) -> list[Record]:
    """Per key, the winning record of ``elements`` (greatest ``(clock, host)``), by key."""
    return [r for r, _ in fold_signed(elements)]


def fold_signed(elements: Iterable[Element]) -> list[tuple[Record, Proof | None]]:
    """:func:`fold`, each winner with its proof (``None`` in an unsigned element)."""
    best: dict[str, tuple[Record, Proof | None]] = {}
    for e in elements:
        proofs: Sequence[Proof | None] = e.proofs or (None,) * len(e.records)
        for r, p in zip(e.records, proofs, strict=True):
            have = best.get(r.key)
            if have is None or r.order > have[0].order:
                best[r.key] = (r, p)
    return [best[k] for k in sorted(best)]


def unaccounted(deleted: Iterable[Element], log: Iterable[Element]) -> Record | None:
    """The first record of ``deleted`` (elements taken out of the log) that no snapshot left in
    ``log`` supersedes (holds a record of its key at least as great, :attr:`Record.order`), or
    ``None``: the deletion is one compaction may make — no current value leaves the log."""
    best: dict[str, tuple[int, str]] = {}
    for s in log:
        for r in s.records if s.snapshot else ():
            best[r.key] = max(best.get(r.key, r.order), r.order)
    for e in deleted:
        for r in e.records:
            if best.get(r.key, (-1, "")) < r.order:
                return r
    return None


def runs(idx: Sequence[int]) -> list[tuple[int, int]]:
    """Sorted indices as ``[lo, hi)`` runs of consecutive ones."""
    out: list[tuple[int, int]] = []
    for i in idx:
        if out and out[-1][1] == i:
            out[-1] = (out[-1][0], i + 1)
        else:
            out.append((i, i + 1))
    return out
