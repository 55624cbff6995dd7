"""Credential files and certificate identities, read with their permissions checked.

The configuration repository (its replicas sign records, :mod:`dcagen.config.signing`) and the
distributed runtime (TLS, executers: :mod:`dcagen.dist.keys`, :mod:`dcagen.dist.tls`) both read
the project's key files; this module is the one place that reads them, below both.

:func:`read_private` and :func:`read_secret` refuse a file whose mode lets others read it, or
that belongs to another user; :func:`read_public` refuses a certificate others could replace;
each error (:class:`KeyFileError`) names the file and the ``chmod`` that fixes it. The open
file is checked (``fstat`` after ``O_NOFOLLOW``), so a swapped path cannot slip through.
"""

from __future__ import annotations

import datetime as dt
import os
import stat
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import serialization
from cryptography.x509.oid import NameOID

__all__ = [
    "KeyFileError",
    "common_name",
    "read_checked",
    "read_private",
    "read_public",
    "read_secret",
    "verify_issued",
]


class KeyFileError(ValueError):
    """A key or certificate that cannot be used; the message names the file and the fix."""


# ---------------------------------------------------------------------- reading, with permission checks
def read_checked(path: Path, *, secret: bool, what: str = "private key") -> bytes:
    """The bytes of ``path``, refused if its mode is too loose (checked on the open file): a
    ``secret`` readable by group or others or owned by another user, or a public file others
    may write."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        raise KeyFileError(f"{path}: no such file (make it with `dca keys`)") from None
    except OSError as e:
        raise KeyFileError(f"{path}: cannot read it: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"{path}: not a regular file")
        mode = stat.S_IMODE(st.st_mode)
        if secret and mode & 0o077:
            raise KeyFileError(
                f"{path}: the {what} is accessible to others (mode {mode:04o}); "
                f"only its owner may read it: run `chmod 600 {path}`"
            )
        if not secret and mode & 0o022:
            raise KeyFileError(
                f"{path}: the {what} can be replaced by others (mode {mode:04o}); run `chmod 644 {path}`"
            )
        if secret and hasattr(os, "getuid") and st.st_uid != os.getuid():
            raise KeyFileError(f"{path}: the {what} belongs to another user (uid {st.st_uid})")
        chunks = []
        while True:
            b = os.read(fd, 65536)
            if not b:
                break
            chunks.append(b)
        return b"".join(chunks)
    finally:
        os.close(fd)


def read_secret(path: str | Path) -> bytes:
    """A secret file's bytes (a password), refused unless only its owner can read it."""
    return read_checked(Path(path), secret=True, what="secret")


def read_private(path: str | Path) -> bytes:
    """A private key's PEM, refused unless only its owner can read it (0600 or 0400)."""
    p = Path(path)
    data = read_checked(p, secret=True)
    try:
        serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as e:
        raise KeyFileError(f"{p}: not an unencrypted PEM private key ({e})") from None
    return data


def read_public(path: str | Path) -> bytes:
    """A certificate's PEM, refused if others can write it (they could swap in their own)."""
    p = Path(path)
    data = read_checked(p, secret=False, what="certificate")
    try:
        x509.load_pem_x509_certificate(data)
    except ValueError as e:
        raise KeyFileError(f"{p}: not a PEM certificate ({e})") from None
    return data


def common_name(cert: x509.Certificate) -> str:
    attrs = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(attrs[0].value) if attrs else ""


def verify_issued(cert: x509.Certificate, ca: x509.Certificate) -> str:
    """Why ``cert`` is not a valid certificate issued by ``ca`` now ("" when it is)."""
    try:
        cert.verify_directly_issued_by(ca)
    except Exception as e:  # InvalidSignature, ValueError, TypeError: all say 'not this CA's'
        return f"not issued by this CA ({type(e).__name__})"
    now = _now()
    if not cert.not_valid_before_utc <= now <= cert.not_valid_after_utc:
        a, b = cert.not_valid_before_utc, cert.not_valid_after_utc
        return f"not valid now (valid {a:%Y-%m-%d} to {b:%Y-%m-%d})"
    return ""


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)
