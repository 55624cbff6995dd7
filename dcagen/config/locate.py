"""Where a command finds the repository and its key file.

The database is ``--config-db`` / ``--db`` when given, else ``$DCA_CONFIG_DB``, else
``dca-config.sqlite`` in the current directory; the key file is ``--config-key`` /
``--key-file``, else ``$DCA_CONFIG_KEY``, else ``~/.config/dca/config.key``.
"""

from __future__ import annotations

import os
from pathlib import Path

from dcagen.config.secrets import SecretBox, default_key_path
from dcagen.config.store import ConfigStore

__all__ = ["default_db_path", "open_for_run", "open_named"]


def default_db_path() -> Path:
    return Path(os.environ.get("DCA_CONFIG_DB") or "dca-config.sqlite")


def _box(key_file: str | None) -> SecretBox:
    return SecretBox(Path(key_file).expanduser() if key_file else default_key_path())


def open_named(db: str | None, key_file: str | None, *, create: bool = False) -> ConfigStore:
    """The repository a ``dca config`` command names (created by ``set``/``import``)."""
    return ConfigStore.open(Path(db) if db else default_db_path(), create=create, secrets=_box(key_file))


def open_for_run(db: str | None, key_file: str | None) -> ConfigStore | None:
    """The repository a run reads its parameters from: the one named (it must exist), else
    the default one if it exists, else ``None`` (every parameter takes its default)."""
    if db:
        return ConfigStore.open(Path(db), secrets=_box(key_file))
    path = default_db_path()
    return ConfigStore.open(path, secrets=_box(key_file)) if path.exists() else None
