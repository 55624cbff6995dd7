"""Loading a spec for a command: the front end's result, the one way every command reads a spec.

:func:`load_spec` is what ``dca check``, ``dca gen`` and ``dca run`` all read a spec with,
so they reject the same specs with the same diagnostics (elaboration validates
everything, ``formula "…"`` properties included, so nothing is added after it).
"""

from __future__ import annotations

from semantics.frontend import FrontendResult, load_file

__all__ = ["load_spec"]


def load_spec(path: str) -> FrontendResult:
    """The front end's result for ``path``."""
    return load_file(path)
