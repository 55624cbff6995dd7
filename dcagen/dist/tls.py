"""Zenoh TLS with client certificates: what every session of a distributed run is configured with.

Every link of a run is ``tls/`` with mutual authentication: the listening side presents its
host's certificate and requires one from the connecting side (``enable_mtls``), the
connecting side presents its own and checks the listener's against the project CA and the
endpoint's address (``verify_name_on_connect``). Both sides check that the other's chain ends
at the project CA (:mod:`dcagen.dist.keys`); Zenoh then knows the other side's *common name*,
which the routers' access control (:mod:`dcagen.dist.acl`) is keyed by.

The PEM files are read here, through :func:`dcagen.config.keyfiles.read_private` (which refuses a
key others can read) and handed to Zenoh inline (``*_base64``): Zenoh never opens a file, and
no copy of a key is written anywhere. Only ``tls`` links are allowed in a secured session
(``transport/link/protocols``), so a ``tcp/`` endpoint cannot open a plaintext side door.

Zenoh 1.x config keys used (``transport/link/tls/...``): ``root_ca_certificate_base64``,
``listen_private_key_base64``, ``listen_certificate_base64``, ``enable_mtls``,
``connect_private_key_base64``, ``connect_certificate_base64``, ``verify_name_on_connect``,
``close_link_on_expiration``. (``enable_mtls`` must be set on the connecting side too, or it
sends no certificate.)
"""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path

import zenoh

from dcagen.config.keyfiles import read_private, read_public

#: what ``--insecure`` gives up, said wherever it is accepted
INSECURE_COST = (
    "plaintext tcp/ links: no encryption, no authentication of hosts, no access control — "
    "anyone who can reach a router can read every message and forge events, data, replies, "
    "trace records and shutdowns"
)


@dataclass(frozen=True)
class TlsFiles:
    """The three files one host's sessions need: the project CA, its certificate, its key."""

    ca: Path
    cert: Path
    key: Path


def _b64(data: bytes) -> str:
    return json.dumps(base64.b64encode(data).decode("ascii"))


def apply_tls(config: zenoh.Config, files: TlsFiles, *, listen: bool) -> None:
    """Make ``config`` mutually authenticated TLS with ``files`` (``listen``: it also accepts links).

    Raises :class:`dcagen.config.keyfiles.KeyFileError` for a missing file, a key others can read or
    a certificate others can write."""
    ca = read_public(files.ca)
    cert = read_public(files.cert)
    key = read_private(files.key)
    t = "transport/link/tls/"
    config.insert_json5(t + "root_ca_certificate_base64", _b64(ca))
    config.insert_json5(t + "connect_certificate_base64", _b64(cert))
    config.insert_json5(t + "connect_private_key_base64", _b64(key))
    if listen:
        config.insert_json5(t + "listen_certificate_base64", _b64(cert))
        config.insert_json5(t + "listen_private_key_base64", _b64(key))
    config.insert_json5(t + "enable_mtls", "true")
    config.insert_json5(t + "verify_name_on_connect", "true")
    config.insert_json5(t + "close_link_on_expiration", "true")
    config.insert_json5("transport/link/protocols", json.dumps(["tls"]))
