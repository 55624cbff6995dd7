"""Type stub of the C extension built from ``semantics/native/`` (``setup.py``); its Python
side is :mod:`semantics.explore_native`."""

from collections.abc import Callable
from typing import Any

def explore(
    tables: tuple[Any, ...],
    n_ports: int,
    flags: Callable[[int, int, tuple[int, ...]], tuple[bool, bool, bool]],
    max_states: int,
    progress: Callable[[int], None] | None,
    objects: tuple[Any, ...],
) -> dict[str, Any]: ...
def instances(cls: type, name: str, templates: list[Any], pairs: Any) -> tuple[Any, ...]: ...
