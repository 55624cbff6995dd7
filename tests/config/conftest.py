"""Every configuration test gets its own database and key file (never the user's)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def _private_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DCA_CONFIG_DB", str(tmp_path / "dca-config.sqlite"))
    monkeypatch.setenv("DCA_CONFIG_KEY", str(tmp_path / "config.key"))
