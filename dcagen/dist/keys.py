"""Identities of a distributed run: a project CA and one X.509 certificate per logical host.

Layout of a key directory (the user chooses it; the default is ``~/.config/dca/keys``, never
``/tmp``)::

    ca.crt         the project CA's certificate (public: every host needs it)
    ca.key         the CA's private key (0600; needed only to issue, keep it off the hosts)
    <host>.crt     the host's certificate: CN = the deployment's host name, SANs = its addresses
    <host>.key     the host's private key (0600; only that host needs it)

Every Zenoh link of a run is TLS with client certificates (:mod:`dcagen.dist.tls`), and the
routers' access control (:mod:`dcagen.dist.acl`) is keyed by the certificate's common name.

Keys are ECDSA P-256 (what rustls, Zenoh's TLS, accepts everywhere). A private key file is
written with ``O_EXCL`` and mode 0600 from the start, so it is never readable by others, not
even for a moment; :func:`read_private` and :func:`read_public` refuse files whose mode lets
others read a key or replace a certificate, with the file and the ``chmod`` that fixes it.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import re
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from dcagen.config.keyfiles import KeyFileError, common_name, read_private, read_public, verify_issued

#: where ``dca keys`` puts keys when no directory is given
DEFAULT_DIR = "~/.config/dca/keys"
#: host names a certificate may carry (the deployment file's host names)
HOST_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]{0,127}$")
CA_NAME = "ca"


def default_dir() -> Path:
    return Path(os.environ.get("DCA_KEYS_DIR", DEFAULT_DIR)).expanduser()


# ---------------------------------------------------------------------- writing
def _write_new(path: Path, data: bytes, mode: int, *, force: bool) -> None:
    if force:
        path.unlink(missing_ok=True)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    except FileExistsError:
        raise KeyFileError(f"{path}: already exists (give --force to replace it)") from None
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.chmod(path, mode)  # the umask may have taken bits away; never added any


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


def _usage(**on: bool) -> x509.KeyUsage:
    """A key usage extension with the uses in ``on`` and no others."""
    names = ("digital_signature", "content_commitment", "key_encipherment", "data_encipherment",
             "key_agreement", "key_cert_sign", "crl_sign", "encipher_only", "decipher_only")  # fmt: skip
    return x509.KeyUsage(**{n: on.get(n, False) for n in names})


def key_dir(path: str | Path) -> Path:
    """``path`` made (0700) if missing; an existing directory others may write to is refused."""
    d = Path(path).expanduser()
    d.mkdir(parents=True, exist_ok=True, mode=0o700)
    mode = stat.S_IMODE(d.stat().st_mode)
    if mode & 0o022:
        raise KeyFileError(f"{d}: others may write to this key directory (mode {mode:04o}): `chmod 700 {d}`")
    return d


def init_ca(
    directory: str | Path, *, name: str = "dca project CA", days: int = 3650, force: bool = False
) -> Path:
    """Make the project CA in ``directory``: ``ca.key`` (0600) and ``ca.crt``; returns the cert's path."""
    d = key_dir(directory)
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)])
    now = _now()
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(_usage(key_cert_sign=True, crl_sign=True), critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    _write_new(d / f"{CA_NAME}.key", _key_pem(key), 0o600, force=force)
    crt = d / f"{CA_NAME}.crt"
    _write_new(crt, cert.public_bytes(serialization.Encoding.PEM), 0o644, force=force)
    return crt


def _san(names: Sequence[str]) -> list[x509.GeneralName]:
    out: list[x509.GeneralName] = []
    seen: set[str] = set()
    for n in names:
        if not n or n in seen:
            continue
        seen.add(n)
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(n.strip("[]"))))
        except ValueError:
            out.append(x509.DNSName(n))
    return out


def issue(
    directory: str | Path,
    host: str,
    *,
    addresses: Sequence[str] = (),
    days: int = 825,
    force: bool = False,
) -> Path:
    """A certificate for ``host`` (CN = ``host``), signed by the CA in ``directory``:
    ``<host>.key`` (0600) and ``<host>.crt``. ``addresses`` (IPs or DNS names the host's
    routers listen on) become its subject alternative names, which TLS checks on connect;
    the host name itself is always one too. Returns the certificate's path."""
    if not HOST_RE.match(host) or host == CA_NAME:
        raise KeyFileError(f"{host!r} is no host name (letters, digits, '.', '_', '-'; not {CA_NAME!r})")
    d = key_dir(directory)
    ca_key = serialization.load_pem_private_key(read_private(d / f"{CA_NAME}.key"), password=None)
    ca_cert = x509.load_pem_x509_certificate(read_public(d / f"{CA_NAME}.crt"))
    if not isinstance(ca_key, ec.EllipticCurvePrivateKey):
        raise KeyFileError(f"{d / 'ca.key'}: not an EC key made by `dca keys init`")
    key = ec.generate_private_key(ec.SECP256R1())
    now = _now()
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, host)]))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(min(now + dt.timedelta(days=days), ca_cert.not_valid_after_utc))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(_usage(digital_signature=True, key_agreement=True), critical=True)
        # Each host's routers both accept links (server) and open them (client): both uses.
        .add_extension(
            x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
            critical=False,
        )
        .add_extension(x509.SubjectAlternativeName(_san([host, *addresses])), critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False
        )
        .sign(ca_key, hashes.SHA256())
    )
    _write_new(d / f"{host}.key", _key_pem(key), 0o600, force=force)
    crt = d / f"{host}.crt"
    _write_new(crt, cert.public_bytes(serialization.Encoding.PEM), 0o644, force=force)
    return crt


# ---------------------------------------------------------------------- listing
@dataclass(frozen=True)
class CertInfo:
    """One certificate of a key directory, for ``dca keys list``."""

    file: str
    common_name: str
    is_ca: bool
    names: tuple[str, ...]
    not_after: dt.datetime
    key_file: str  #: its private key's file, "" when it is not in the directory
    problem: str  #: why it cannot be used ("" when it can)


def list_dir(directory: str | Path) -> list[CertInfo]:
    """Every certificate in ``directory`` with its names, expiry, key file and problems."""
    d = Path(directory).expanduser()
    if not d.is_dir():
        raise KeyFileError(f"{d}: no such key directory (make one with `dca keys init {d}`)")
    ca: x509.Certificate | None = None
    ca_problem = ""
    try:
        ca = x509.load_pem_x509_certificate(read_public(d / f"{CA_NAME}.crt"))
    except KeyFileError as e:
        ca_problem = str(e)
    out: list[CertInfo] = []
    for f in sorted(d.glob("*.crt")):
        problem = ""
        try:
            cert = x509.load_pem_x509_certificate(read_public(f))
        except KeyFileError as e:
            out.append(CertInfo(str(f), "", False, (), _now(), "", str(e)))
            continue
        is_ca = f.stem == CA_NAME
        if not is_ca:
            problem = ca_problem or (verify_issued(cert, ca) if ca is not None else "")
            if not problem and common_name(cert) != f.stem:
                problem = f"its common name {common_name(cert)!r} is not the file's name {f.stem!r}"
        keyf = f.with_suffix(".key")
        if keyf.exists() and not problem:
            try:
                read_private(keyf)
            except KeyFileError as e:
                problem = str(e)
        try:
            san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
            names = tuple(str(getattr(n, "value", n)) for n in san)
        except x509.ExtensionNotFound:
            names = ()
        out.append(
            CertInfo(str(f), common_name(cert), is_ca, names, cert.not_valid_after_utc,
                     str(keyf) if keyf.exists() else "", problem)
        )  # fmt: skip
    return out
