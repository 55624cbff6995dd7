"""The collection guard: a folder of ``tests/`` that holds test files but is never collected
fails the run (pytest's default ``norecursedirs`` once hid ``tests/dist`` for good).

Every directory under a directory the run was asked to collect (``pytest tests``, or
``testpaths``) that holds a file matching ``python_files`` must have had such a file
visited by collection. When one has not — hidden by ``norecursedirs``, ``--ignore`` or
anything else — the run gets one extra test, ``collection-guard``, that fails and names the
folders. It is added in ``pytest_collection_modifyitems``, which runs wherever collection
runs: in the single process, or in every xdist worker (each collects the whole session, so
all of them add the same item); the xdist controller collects nothing and adds nothing.
"""

from __future__ import annotations

import fnmatch
import os
from pathlib import Path

import pytest

_VISITED = pytest.StashKey[set[Path]]()


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_VISITED] = set()


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> None:
    if _is_test_file(parent.config, file_path.name):
        parent.config.stash[_VISITED].add(file_path.parent.resolve())


def _is_test_file(config: pytest.Config, name: str) -> bool:
    return any(fnmatch.fnmatch(name, pat) for pat in config.getini("python_files"))


def _asked_dirs(config: pytest.Config) -> list[Path]:
    """The directories named by the run's arguments (a file or a ``::`` node id names none)."""
    out = []
    for arg in config.args:
        p = Path(config.invocation_params.dir, arg.split("::", 1)[0]).resolve()
        if p.is_dir():
            out.append(p)
    return out


def uncollected_dirs(config: pytest.Config, visited: set[Path]) -> list[Path]:
    """Directories below the asked ones holding test files of which none was visited."""
    missing: set[Path] = set()
    for top in _asked_dirs(config):
        for here, dirs, files in os.walk(top):
            dirs[:] = [d for d in dirs if not d.startswith(".") and d != "__pycache__"]
            d = Path(here)
            if d not in visited and any(_is_test_file(config, f) for f in files):
                missing.add(d)
    return sorted(missing)


class CollectionGuard(pytest.Item):
    """The failing test that names the folders collection missed."""

    def __init__(self, *, missing: list[Path], **kw: object) -> None:
        super().__init__(**kw)  # type: ignore[arg-type]
        self.missing = missing
        # Plugins that wrap every test call (pytest-lsp's hook wrapper) read `funcargs`
        # and skip their `yield` on items without it, which breaks the call.
        self.funcargs: dict[str, object] = {}

    def runtest(self) -> None:
        root = self.config.rootpath
        names = ", ".join(
            str(p.relative_to(root)) if p.is_relative_to(root) else str(p) for p in self.missing
        )
        raise AssertionError(
            f"these folders hold test files but were not collected: {names} "
            "(check norecursedirs in [tool.pytest.ini_options] and --ignore options)"
        )

    def reportinfo(self) -> tuple[Path, int, str]:
        return self.missing[0], 0, "collection-guard"


def pytest_collection_modifyitems(
    session: pytest.Session, config: pytest.Config, items: list[pytest.Item]
) -> None:
    missing = uncollected_dirs(config, config.stash[_VISITED])
    if missing:
        items.append(CollectionGuard.from_parent(session, name="collection-guard", missing=missing))
