"""The repository on one machine: schema, typed values, keys, transactions, history, bad files."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from dcagen.config import SCHEMA_VERSION, ConfigError, ConfigStore, ValueType
from dcagen.config.store import MIGRATIONS


@pytest.fixture
def store(tmp_path: Path) -> ConfigStore:
    return ConfigStore.open(tmp_path / "c.sqlite", create=True, host="robot1")


def test_a_new_database_records_every_migration(store: ConfigStore) -> None:
    rows = store._con.execute("SELECT version FROM schema_migrations ORDER BY version").fetchall()
    assert [v for (v,) in rows] == sorted(MIGRATIONS)
    assert store.schema_version == SCHEMA_VERSION == 2


def test_a_version_1_database_is_migrated_and_keeps_its_values(tmp_path: Path) -> None:
    path = tmp_path / "old.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE schema_migrations (version INTEGER PRIMARY KEY, applied_at TEXT NOT NULL)")
    for statement in MIGRATIONS[1]:
        con.execute(statement)
    con.execute("INSERT INTO schema_migrations VALUES (1, 'then')")
    con.execute("INSERT INTO entries VALUES ('door.force_limit', 'float', '55.0', 'then', 'me', 'r1', 1)")
    con.commit()
    con.close()
    with ConfigStore.open(path) as s:
        assert s.schema_version == 2
        assert s.get("door.force_limit").value() == 55.0
        assert s.replicated is False


@pytest.mark.parametrize(
    ("value", "vtype"),
    [(3, ValueType.INT), (0.5, ValueType.FLOAT), (True, ValueType.BOOL), ("x", ValueType.STR),
     ([1, "a"], ValueType.LIST), ({"a": [1]}, ValueType.DICT)],
)  # fmt: skip
def test_typed_values_round_trip(store: ConfigStore, value: object, vtype: ValueType, tmp_path: Path) -> None:
    store.set("robot1.camera.setting", value)
    store.close()
    with ConfigStore.open(tmp_path / "c.sqlite") as again:
        e = again.get("robot1.camera.setting")
        assert (e.type, e.value()) == (vtype, value)


def test_a_value_of_the_wrong_type_is_refused_and_nothing_changes(store: ConfigStore) -> None:
    store.set("door.force_limit", 60.0)
    for bad in ("sixty", True, [60]):
        with pytest.raises(ConfigError, match=r"wrong type for door.force_limit: it is a float"):
            store.set("door.force_limit", bad)
    store.set("door.force_limit", 61)  # an int is a float here
    assert store.get("door.force_limit").value() == 61.0
    assert [r.value() for r in store.history("door")] == [60.0, 61.0]


def test_changing_a_keys_type_needs_retype(store: ConfigStore) -> None:
    store.set("door.mode", 1)
    with pytest.raises(ConfigError, match=r"door.mode is an int; .* \(--retype\)"):
        store.set("door.mode", "fast", vtype=ValueType.STR)
    with store.transaction() as txn:
        txn.set("door.mode", "fast", vtype=ValueType.STR, retype=True)
    assert store.get("door.mode").type is ValueType.STR


@pytest.mark.parametrize("key", ["", "door.", ".door", "door..limit", "1door", "door force", "door/limit", 3])
def test_malformed_keys_are_refused(store: ConfigStore, key: object) -> None:
    with pytest.raises(ConfigError, match=r"is not a valid key"):
        store.set(key, 1)  # type: ignore[arg-type]


def test_an_unknown_key_names_the_near_ones(store: ConfigStore) -> None:
    store.set("door.force_limit", 60.0)
    with pytest.raises(ConfigError, match=r"unknown key door.force_limt; did you mean door.force_limit\?"):
        store.get("door.force_limt")


def test_a_key_is_a_value_or_a_table_never_both(store: ConfigStore) -> None:
    store.set("robot1.camera.exposure", 0.01)
    with pytest.raises(ConfigError, match=r"keys below it exist"):
        store.set("robot1.camera", 1)
    with pytest.raises(ConfigError, match=r"robot1.camera.exposure holds a value"):
        store.set("robot1.camera.exposure.max", 1)


def test_a_transaction_is_all_or_nothing(store: ConfigStore) -> None:
    store.set("door.force_limit", 60.0)
    with pytest.raises(ConfigError):
        with store.transaction("tester") as txn:
            txn.set("door.speed", 0.1)
            txn.set("door.force_limit", "oops")
    assert store.lookup("door.speed") is None
    assert [e.key for e in store.entries()] == ["door.force_limit"]
    assert len(store.history()) == 1


def test_every_change_says_who_when_and_where(store: ConfigStore) -> None:
    with store.transaction("alice") as txn:
        txn.set("door.force_limit", 60.0)
        txn.set("door.speed", 0.1)
    store.set("door.force_limit", 65.0, who="bob")
    hist = store.history("door.force_limit")
    assert [(r.who, r.host, r.value()) for r in hist] == [("alice", "robot1", 60.0), ("bob", "robot1", 65.0)]
    assert all(r.at.endswith("Z") and r.txn for r in hist)
    assert hist[0].clock < hist[1].clock
    both = store.history("door")
    assert both[0].txn == both[1].txn != hist[1].txn  # one transaction, one id


def _same_bytes_after(path: Path, action: object) -> None:
    before = path.read_bytes()
    with pytest.raises(ConfigError) as err:
        action()  # type: ignore[operator]
    assert path.read_bytes() == before, "the file was changed"
    assert "nothing was changed" in str(err.value)


def test_a_file_that_is_not_sqlite_is_reported_and_kept(tmp_path: Path) -> None:
    bad = tmp_path / "c.sqlite"
    bad.write_text("door.force_limit = 60\n")
    _same_bytes_after(bad, lambda: ConfigStore.open(bad, create=True))


def test_a_damaged_database_is_reported_and_kept(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    with ConfigStore.open(path, create=True) as s:
        with s.transaction() as txn:
            for i in range(400):
                txn.set(f"k.v{i}", "x" * 200)
    data = bytearray(path.read_bytes())
    data[4096 * 3 : 4096 * 3 + 2000] = b"\xff" * 2000  # a page in the middle
    path.write_bytes(bytes(data))
    _same_bytes_after(path, lambda: ConfigStore.open(path, create=True))


def test_a_truncated_database_is_reported_and_kept(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    with ConfigStore.open(path, create=True) as s:
        with s.transaction() as txn:
            for i in range(400):
                txn.set(f"k.v{i}", "x" * 200)
    path.write_bytes(path.read_bytes()[: 4096 * 5])
    _same_bytes_after(path, lambda: ConfigStore.open(path))


def test_another_sqlite_database_is_not_taken_over(tmp_path: Path) -> None:
    path = tmp_path / "app.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE users (name TEXT)")
    con.commit()
    con.close()
    _same_bytes_after(path, lambda: ConfigStore.open(path, create=True))


def test_a_database_from_a_newer_dca_is_not_touched(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    ConfigStore.open(path, create=True).close()
    con = sqlite3.connect(path)
    con.execute("INSERT INTO schema_migrations VALUES (99, 'later')")
    con.commit()
    con.close()
    _same_bytes_after(path, lambda: ConfigStore.open(path))


def test_a_missing_database_is_created_only_when_asked(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"no configuration database there"):
        ConfigStore.open(tmp_path / "none.sqlite")
    assert not (tmp_path / "none.sqlite").exists()


def test_an_empty_file_becomes_a_new_database(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite"
    path.touch()
    with ConfigStore.open(path) as s:
        assert s.schema_version == SCHEMA_VERSION and s.entries() == []
