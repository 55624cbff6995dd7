"""Import and export of the repository as TOML or JSON: keys as nested tables.

``door.force_limit = 60.0`` is exported as ``[door] force_limit = 60.0``. TOML and JSON
tell int, float, bool, text and arrays apart themselves; the two types they cannot are
tagged with a one-entry table whose name no key segment can have: ``{"$dict" = {...}}`` for
a dict value, ``{"$secret" = "TOKEN"}`` for a secret (its ciphertext: an export never
holds a secret in clear, and importing it needs the same key file). An import is one
transaction: a file with one bad entry changes nothing.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

from dcagen.config.store import ConfigStore, Record, Transaction
from dcagen.config.values import ConfigError, ValueType, check_key, infer_type

__all__ = ["Format", "dump", "format_of", "load_into"]

Format = Literal["toml", "json"]
_DICT, _SECRET = "$dict", "$secret"


def format_of(path: str, given: str | None) -> Format:
    name = given or Path(path).suffix.lstrip(".").lower()
    if name in ("toml", "json"):
        return "toml" if name == "toml" else "json"
    raise ConfigError(f"{path}: say --format toml or --format json (the name ends in neither)")


def tree_of(entries: list[Record]) -> dict[str, Any]:
    """The nested tables of ``entries`` (tagged where the type needs it)."""
    root: dict[str, Any] = {}
    for e in entries:
        *parents, leaf = e.key.split(".")
        node = root
        for p in parents:
            node = node.setdefault(p, {})
        value = e.value()
        if e.type is ValueType.DICT:
            value = {_DICT: value}
        elif e.type is ValueType.SECRET:
            value = {_SECRET: value}
        node[leaf] = value
    return root


def dump(store: ConfigStore, fmt: Format, prefix: str = "") -> str:
    tree = tree_of(store.entries(prefix))
    if fmt == "json":
        return json.dumps(tree, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    return _toml(tree)


def _flat(tree: dict[str, Any], where: str, path: str) -> Iterator[tuple[str, Any]]:
    for name, value in tree.items():
        key = f"{where}.{name}" if where else name
        if isinstance(value, dict) and not (len(value) == 1 and next(iter(value)) in (_DICT, _SECRET)):
            if not value:
                raise ConfigError(f"{path}: {key} is an empty table (no value to import)")
            yield from _flat(value, key, path)
        else:
            yield key, value


def load_into(
    store: ConfigStore, text: str, fmt: Format, path: str, who: str | None = None, *, retype: bool = False
) -> int:
    """Import ``text`` into ``store`` in one transaction; returns how many keys it set. A key
    that exists keeps its type (a different one is an error) unless ``retype``."""
    try:
        tree = tomllib.loads(text) if fmt == "toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, ValueError) as e:
        raise ConfigError(f"{path}: not valid {fmt.upper()}: {e}") from None
    if not isinstance(tree, dict):
        raise ConfigError(f"{path}: the top level must be a table of keys")
    n = 0
    with store.transaction(who) as txn:
        for key, value in _flat(tree, "", path):
            try:
                check_key(key)
                if isinstance(value, dict) and _DICT in value:
                    txn.set(key, value[_DICT], vtype=ValueType.DICT, retype=retype)
                elif isinstance(value, dict):
                    _import_secret(store, key, value[_SECRET], txn, retype)
                else:
                    current = store.lookup(key)
                    # An existing key keeps its type (60 in a file for a float key is 60.0).
                    keep = current is not None and not retype
                    vtype = current.type if current is not None and keep else infer_type(value)
                    txn.set(key, value, vtype=vtype, retype=retype)
            except ConfigError as e:
                raise ConfigError(f"{path}: {e} (nothing was imported)") from None
            n += 1
    return n


def _import_secret(store: ConfigStore, key: str, token: object, txn: Transaction, retype: bool) -> None:
    if not isinstance(token, str):
        raise ConfigError(f"{key}: a {_SECRET} entry holds the ciphertext as text")
    # Decrypting proves the token was made with this key file, then it is stored re-encrypted.
    txn.set(key, store.secrets.decrypt(key, token), vtype=ValueType.SECRET, retype=retype)


# ---------------------------------------------------------------- a small TOML writer
def _scalar(v: Any, key: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x, key) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_name(k)} = {_scalar(x, key)}" for k, x in v.items()) + " }"
    raise ConfigError(f"{key}: a null value cannot be written as TOML (use --format json)")


def _name(k: str) -> str:
    return k if k.replace("_", "a").replace("-", "a").isalnum() and k.isascii() else json.dumps(k)


def _toml(tree: dict[str, Any]) -> str:
    out: list[str] = []

    def table(node: dict[str, Any], where: list[str]) -> None:
        leaves = [(k, v) for k, v in node.items() if not _is_table(v)]
        subs = [(k, v) for k, v in node.items() if _is_table(v)]
        if leaves and where:
            out.append(f"\n[{'.'.join(_name(w) for w in where)}]")
        for k, v in sorted(leaves):
            out.append(f"{_name(k)} = {_scalar(v, '.'.join([*where, k]))}")
        for k, v in sorted(subs):
            table(v, [*where, k])

    table(tree, [])
    return "\n".join(out).lstrip("\n") + "\n"


def _is_table(v: Any) -> bool:
    return isinstance(v, dict) and not (len(v) == 1 and next(iter(v)) in (_DICT, _SECRET))
