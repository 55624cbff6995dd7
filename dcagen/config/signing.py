"""Signed replica logs: each record, and each element of the log, signed by its writer.

With signing on (a deployment: its hosts' certificates and keys made by ``dca keys``,
:mod:`dcagen.dist.keys`), a replica signs with its host's private key (ECDSA P-256,
SHA-256, the ``cryptography`` library):

* every **record** it writes (:func:`record_message`: its key, type, value, time, writer,
  replica, clock and transaction), so that the record can be checked by itself wherever it is
  relayed — in a catch-up answer of any peer, or in a compaction snapshot;
* every **element** it adds to the log (:func:`element_message`: the element's Yjs id, its
  rows with their signatures, whether it is a snapshot, its maker), so that a relay can
  neither split a transaction nor pass one host's element off as another's.

An element carries the certificates of everyone who signed in it (``c``), so it is checked
with nothing but the project CA: :class:`Verifier` accepts a signature only from a
certificate the CA issued (valid now, :func:`dcagen.config.keyfiles.verify_issued`), whose common
name is the signer's name (and a host of the team, when the team is known).

The rule of attribution (:meth:`Verifier.check`): a record's signer is the replica it names
(``Record.host``) — or, for a team, a host of the team may sign records that name no host of
the team (a database's writes from before it became a replica carry the machine's name). An
ordinary element holds only its maker's records; a *snapshot* (compaction) holds records of
anyone, each with its own writer's signature, sealed by the replica that folded them: its
content is the signed records themselves, so any host of the team may compact.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec

from dcagen.config.keyfiles import common_name, read_private, read_public, verify_issued
from dcagen.config.store import ConfigStore, Record

__all__ = [
    "Invalid", "Proof", "Signer", "Signing", "Verifier",
    "element_message", "recalled", "record_message", "remember",
]  # fmt: skip

_RECORD = b"dca-config-record-v1\n"
_ELEMENT = b"dca-config-element-v1\n"
_ECDSA = ec.ECDSA(hashes.SHA256())


class Invalid(Exception):
    """A signature that is missing, wrong, or from someone who may not say that."""


@dataclass(frozen=True)
class Proof:
    """A record's signature and who made it (a certified host name)."""

    signer: str
    sig: bytes


def record_message(r: Record) -> bytes:
    """The bytes a record's signature covers (every field of the record)."""
    row = [r.key, r.type.value, r.text, r.at, r.who, r.host, r.clock, r.txn]
    return _RECORD + json.dumps(row, separators=(",", ":")).encode()


def element_message(body: Mapping[str, object]) -> bytes:
    """The bytes an element's seal covers: its body (id, rows with their signatures, snapshot
    flag, maker) as canonical JSON — everything but the certificates and the seal itself."""
    return _ELEMENT + json.dumps(body, separators=(",", ":"), sort_keys=True).encode()


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def unb64(text: object) -> bytes:
    if not isinstance(text, str):
        raise Invalid("a signature or certificate that is not base64 text")
    try:
        return base64.b64decode(text, validate=True)
    except ValueError:
        raise Invalid("a signature or certificate that is not base64") from None


class Signer:
    """A replica's signing identity: its host's name, private key and certificate."""

    def __init__(self, name: str, key: ec.EllipticCurvePrivateKey, cert: x509.Certificate) -> None:
        if common_name(cert) != name:
            raise ValueError(f"the certificate is {common_name(cert)!r}'s, not {name!r}'s")
        self.name = name
        self._key = key
        self.cert_der = cert.public_bytes(serialization.Encoding.DER)

    @classmethod
    def from_files(cls, name: str, cert: str | Path, key: str | Path) -> Signer:
        """From a host's ``<host>.crt`` and ``<host>.key`` (read with the permission checks of
        :mod:`dcagen.config.keyfiles`, which raises ``KeyFileError`` naming the file and the fix)."""
        k = serialization.load_pem_private_key(read_private(key), password=None)
        if not isinstance(k, ec.EllipticCurvePrivateKey):
            raise ValueError(f"{key}: not an EC key made by `dca keys`")
        return cls(name, k, x509.load_pem_x509_certificate(read_public(cert)))

    def sign(self, message: bytes) -> bytes:
        return self._key.sign(message, _ECDSA)

    def proof(self, r: Record) -> Proof:
        return Proof(self.name, self.sign(record_message(r)))


class Verifier:
    """Checks signatures against the project CA (see the module docs); ``team``: the names
    that may sign (a deployment's hosts), ``None`` for any the CA certified."""

    def __init__(self, ca: x509.Certificate, team: Collection[str] | None = None) -> None:
        self.ca = ca
        self.team = frozenset(team) if team is not None else None
        self._keys: dict[bytes, tuple[str, ec.EllipticCurvePublicKey]] = {}

    @classmethod
    def from_file(cls, ca: str | Path, team: Collection[str] | None = None) -> Verifier:
        return cls(x509.load_pem_x509_certificate(read_public(ca)), team)

    def _key(self, name: str, certs: Mapping[str, bytes]) -> ec.EllipticCurvePublicKey:
        der = certs.get(name)
        if der is None:
            raise Invalid(f"no certificate of {name!r} comes with its signature")
        have = self._keys.get(der)
        if have is None:
            try:
                cert = x509.load_der_x509_certificate(der)
            except ValueError:
                raise Invalid(f"the certificate of {name!r} is not one") from None
            problem = verify_issued(cert, self.ca)
            if problem:
                raise Invalid(f"the certificate of {name!r} is {problem}")
            key = cert.public_key()
            if not isinstance(key, ec.EllipticCurvePublicKey):
                raise Invalid(f"the certificate of {name!r} has no EC key")
            have = (common_name(cert), key)
            self._keys[der] = have
        cn, key = have
        if cn != name:
            raise Invalid(f"the certificate offered for {name} is {cn}'s")
        if self.team is not None and name not in self.team:
            raise Invalid(f"{name!r} is no host of the team")
        return key

    def _verify(self, key: ec.EllipticCurvePublicKey, sig: bytes, message: bytes, what: str) -> None:
        try:
            key.verify(sig, message, _ECDSA)
        except InvalidSignature:
            raise Invalid(what) from None

    def check(
        self,
        *,
        by: str,
        seal: bytes,
        body: Callable[[], Mapping[str, object]],
        records: Sequence[Record],
        proofs: Sequence[Proof],
        snapshot: bool,
        certs: Mapping[str, bytes],
        known: Callable[[Record], bool] = lambda r: False,
    ) -> None:
        """Raise :class:`Invalid` unless the element (its fields as :mod:`dcagen.config.compact`
        decodes them; ``body``: what its seal covers) is sealed by ``by`` and each record is
        signed by a replica that may say it. A record ``known`` (this replica holds it
        already, as it is) needs no second check."""
        if not by or not seal or len(proofs) != len(records):
            raise Invalid("an unsigned element")
        self._verify(
            self._key(by, certs), seal, element_message(body()), f"an element whose seal is not {by}'s"
        )
        for r, p in zip(records, proofs, strict=True):
            if not snapshot and p.signer != by:
                raise Invalid(f"a record of {r.key} signed by {p.signer} in an element of {by}")
            foreign = self.team is not None and r.host not in self.team
            if p.signer != r.host and not foreign:
                raise Invalid(f"a record of {r.key} written on {r.host}, signed by {p.signer}")
            if known(r):
                continue
            self._verify(
                self._key(p.signer, certs), p.sig, record_message(r),
                f"a record of {r.key} whose signature is not {p.signer}'s",
            )  # fmt: skip


@dataclass(frozen=True)
class Signing:
    """What a replica signs with and checks against (see the module docs)."""

    signer: Signer
    verifier: Verifier

    @classmethod
    def from_files(
        cls,
        name: str,
        *,
        ca: str | Path,
        cert: str | Path,
        key: str | Path,
        team: Collection[str] | None = None,
    ) -> Signing:
        return cls(Signer.from_files(name, cert, key), Verifier.from_file(ca, team))


#: where a replica's database records the files it signs with (``meta``)
_META = "signing"


def remember(
    store: ConfigStore, *, ca: str | Path, cert: str | Path, key: str | Path, team: Collection[str] | None
) -> Signing:
    """Sign ``store``'s replica with these files from now on — in every process that writes to
    it (``dca config set`` on a replicated database: :func:`recalled`). Raises
    ``KeyFileError`` (a ``ValueError`` naming the file and the fix) for a file it cannot use."""
    files = {
        "ca": str(Path(ca).resolve()),
        "cert": str(Path(cert).resolve()),
        "key": str(Path(key).resolve()),
    }
    out = Signing.from_files(store.host, **files, team=team)
    text = json.dumps({**files, "team": sorted(team) if team is not None else None})
    with store.raw_transaction():
        store._set_meta(_META, text)
    return out


def recalled(store: ConfigStore) -> Signing | None:
    """The signing :func:`remember` recorded for ``store`` (``None``: its replica is unsigned).
    Raises ``KeyFileError`` when the files cannot be read by this process."""
    text = store._meta_str(_META)
    if not text:
        return None
    d = json.loads(text)
    return Signing.from_files(store.host, ca=d["ca"], cert=d["cert"], key=d["key"], team=d["team"])
