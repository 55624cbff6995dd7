"""The runtime's public surface: ``__all__`` is exactly what it exports, and it stands alone."""

from __future__ import annotations

import subprocess
import sys

import dcagen.runtime as rt


def test_all_names_exist_and_are_sorted() -> None:
    assert rt.__all__ == sorted(rt.__all__)
    for name in rt.__all__:
        assert hasattr(rt, name), name
    public = {n for n in vars(rt) if not n.startswith("_") and n[0].isupper()}
    assert public <= set(rt.__all__) | {"Term"}


def test_importing_the_runtime_loads_no_compiler_module() -> None:
    code = (
        "import sys, dcagen.runtime\n"
        "compiler = ('semantics', 'dcaverify', 'lark', 'networkx')\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in compiler]\n"
        "print(bad)\n"
        "raise SystemExit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
