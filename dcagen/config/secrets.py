"""Secrets at rest: Fernet (AES-128-CBC + HMAC-SHA256, from ``cryptography``) under a key
kept in a file of its own, outside the database.

The key file holds one Fernet key (URL-safe base64, 44 characters). It must be a regular
file that only its owner can read or write (mode ``0600`` or stricter): a key file that
the group or others can read is refused, naming the file and ``chmod 600``. Its path is
``--key-file``, else ``$DCA_CONFIG_KEY``, else ``~/.config/dca/config.key``
(:func:`default_key_path`). A robot without the key file still stores and replicates
secrets (as ciphertext) but cannot read them: that is how a secret is kept to the hosts
that need it. :class:`Secret` is what a controller gets: its ``repr``/``str`` never show
the value; :meth:`Secret.reveal` does.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import TYPE_CHECKING

from dcagen.config.values import ConfigError

if TYPE_CHECKING:
    from cryptography.fernet import Fernet

__all__ = ["Secret", "SecretBox", "create_key_file", "default_key_path", "load_key_file"]

REDACTED = "***"


class Secret:
    """A secret value handed to a controller: ``str()``/``repr()``/JSON show ``***``."""

    __slots__ = ("_value",)

    def __init__(self, value: str) -> None:
        self._value = value

    def reveal(self) -> str:
        """The plain value (pass it to the device that needs it, never to a log)."""
        return self._value

    def __repr__(self) -> str:
        return f"Secret({REDACTED})"

    __str__ = __repr__

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Secret) and other._value == self._value

    def __hash__(self) -> int:
        return hash(("Secret", self._value))


def default_key_path() -> Path:
    env = os.environ.get("DCA_CONFIG_KEY")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "dca" / "config.key"


def _check_private(path: Path) -> None:
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ConfigError(
            f"{path}: no key file (make one with `dca config key-init --key-file {path}`)"
        ) from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{path}: the key file is not a regular file")
    if st.st_mode & 0o077:
        raise ConfigError(
            f"{path}: the key file is readable or writable by others (mode {stat.S_IMODE(st.st_mode):o}); "
            f"run `chmod 600 {path}`"
        )


def load_key_file(path: Path) -> bytes:
    """The Fernet key in ``path``, after checking its permissions."""
    _check_private(path)
    key = path.read_bytes().strip()
    if len(key) != 44:
        raise ConfigError(f"{path}: not a key file (expected one 44-character Fernet key)")
    return key


def create_key_file(path: Path) -> Path:
    """Write a new key to ``path`` (mode 0600, never over an existing file)."""
    from cryptography.fernet import Fernet

    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise ConfigError(
            f"{path}: a key file is there already (it is kept; remove it yourself to replace it)"
        ) from None
    with os.fdopen(fd, "wb") as f:
        f.write(Fernet.generate_key() + b"\n")
    return path


class SecretBox:
    """Encrypts and decrypts secrets with the key of one key file (read on first use)."""

    def __init__(self, key_file: Path | None = None) -> None:
        self.key_file = key_file if key_file is not None else default_key_path()
        self._fernet: Fernet | None = None

    def _f(self) -> Fernet:
        # cryptography is imported on first use: a robot with no secrets runs without it.
        if self._fernet is None:
            try:
                from cryptography.fernet import Fernet
            except ImportError:
                raise ConfigError("secrets need the cryptography package: pip install 'dca[dist]'") from None
            self._fernet = Fernet(load_key_file(self.key_file))
        return self._fernet

    def encrypt(self, plain: str) -> str:
        token: bytes = self._f().encrypt(plain.encode("utf-8"))
        return token.decode("ascii")

    def decrypt(self, key: str, token: str) -> str:
        from cryptography.fernet import InvalidToken

        fernet = self._f()  # its own errors (no key file, loose permissions) pass through
        try:
            plain: bytes = fernet.decrypt(token.encode("ascii"))
        except (InvalidToken, ValueError):
            raise ConfigError(
                f"{key}: the secret cannot be decrypted with {self.key_file} (a different key encrypted it)"
            ) from None
        return plain.decode("utf-8")
