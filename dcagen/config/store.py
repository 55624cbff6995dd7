"""The configuration repository on one machine: an SQLite file (stdlib ``sqlite3``).

Tables (schema version :data:`SCHEMA_VERSION`, applied by :data:`MIGRATIONS` and recorded
in ``schema_migrations``): ``entries`` (the current value of each key), ``history`` (every
change: who, when, from which replica, under which clock), ``meta`` (this replica's
clock), ``replica_updates`` (the replication engine's own log, :mod:`dcagen.config.replica`).

Contract:

* Every write is one SQLite transaction (:meth:`ConfigStore.transaction`): all of its
  keys change, with one history row each, or none does.
* Every change is a :class:`Record` stamped with a hybrid logical clock (milliseconds of
  wall time << 16 | a counter) and its replica's name. The current value of a key is the
  record with the greatest ``(clock, host)``; a record that loses is still kept in
  ``history`` (no write is lost). A local write's clock is above every clock this replica
  has seen, so a write always wins where it is made.
* A file that exists is first diagnosed read-only (an SQLite header, ``PRAGMA
  quick_check``, the ``schema_migrations`` table, a version this code knows); a file that
  fails is reported as a :class:`ConfigError` and never written to or replaced.
"""

from __future__ import annotations

import difflib
import socket
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from dcagen.config.secrets import SecretBox
from dcagen.config.values import ConfigError, ValueType, check_key, check_value, decode, encode, infer_type

__all__ = ["SCHEMA_VERSION", "ConfigStore", "Entry", "Record"]

_HEADER = b"SQLite format 3\x00"

#: version -> statements; a database records each version it has applied.
MIGRATIONS: dict[int, tuple[str, ...]] = {
    1: (
        "CREATE TABLE entries (key TEXT PRIMARY KEY, type TEXT NOT NULL, value TEXT NOT NULL,"
        " at TEXT NOT NULL, who TEXT NOT NULL, host TEXT NOT NULL, clock INTEGER NOT NULL)",
        "CREATE TABLE history (id INTEGER PRIMARY KEY AUTOINCREMENT, key TEXT NOT NULL,"
        " type TEXT NOT NULL, value TEXT NOT NULL, at TEXT NOT NULL, who TEXT NOT NULL,"
        " host TEXT NOT NULL, clock INTEGER NOT NULL, txn TEXT NOT NULL)",
        "CREATE INDEX history_key ON history (key)",
        "CREATE TABLE meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)",
    ),
    2: (
        "CREATE TABLE replica_updates (id INTEGER PRIMARY KEY AUTOINCREMENT, blob BLOB NOT NULL)",
        "CREATE UNIQUE INDEX history_record ON history (key, host, clock)",
    ),
}
SCHEMA_VERSION = max(MIGRATIONS)
_SELECT = "SELECT key, type, value, at, who, host, clock FROM entries"


@dataclass(frozen=True)
class Record:
    """One change of one key, as stored in ``history`` and carried between replicas."""

    key: str
    type: ValueType
    text: str  #: the value as JSON text (a secret: its ciphertext as a JSON string)
    at: str  #: ISO 8601 UTC time of the write
    who: str  #: who wrote it (user@machine, or the name a program gave)
    host: str  #: the replica it was written on
    clock: int  #: its hybrid logical clock
    txn: str = ""  #: the transaction it belongs to

    @property
    def order(self) -> tuple[int, str]:
        """The rule for concurrent writes: the greater ``(clock, host)`` wins."""
        return (self.clock, self.host)

    def value(self) -> Any:
        return decode(self.text)

    def shown(self) -> str:
        """The value as ``dca config`` prints it (a secret never in clear)."""
        return "<secret>" if self.type is ValueType.SECRET else self.text


#: The current value of a key is its winning record.
Entry = Record


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def default_who() -> str:
    import getpass

    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = "unknown"
    return f"{user}@{socket.gethostname()}"


def diagnose(path: Path) -> None:
    """Raise a :class:`ConfigError` unless ``path`` is a configuration database this code
    can use; it only reads (``mode=ro``)."""
    keep = "nothing was changed: keep the file, restore a backup, or point --db elsewhere"
    try:
        with path.open("rb") as f:
            head = f.read(16)
    except OSError as e:
        raise ConfigError(f"{path}: cannot read it ({e.strerror})") from None
    if not head:
        return  # an empty file is an empty SQLite database: a new one
    if head != _HEADER:
        raise ConfigError(f"{path}: not a configuration database (no SQLite header); {keep}")
    try:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    except sqlite3.Error as e:
        raise ConfigError(f"{path}: cannot open it read-only ({e}); {keep}") from None
    try:
        rows = con.execute("PRAGMA quick_check").fetchall()
        if rows != [("ok",)]:
            first = "; ".join(str(r[0]) for r in rows[:3])
            raise ConfigError(f"{path}: the database is damaged ({first}); {keep}")
        have = con.execute("SELECT name FROM sqlite_master WHERE type='table'").fetchall()
        if ("schema_migrations",) not in have:
            if not have:
                return  # an empty SQLite file: a new database
            raise ConfigError(f"{path}: an SQLite database, but not a configuration database; {keep}")
        (version,) = con.execute("SELECT COALESCE(MAX(version), 0) FROM schema_migrations").fetchone()
    except sqlite3.DatabaseError as e:
        raise ConfigError(f"{path}: the database is damaged ({e}); {keep}") from None
    finally:
        con.close()
    if version > SCHEMA_VERSION:
        raise ConfigError(
            f"{path}: written by a newer dca (schema {version}, this one knows up to {SCHEMA_VERSION}); "
            f"{keep}"
        )


class ConfigStore:
    """One replica's repository in one SQLite file (see the module docs)."""

    def __init__(self, con: sqlite3.Connection, path: Path, host: str, secrets: SecretBox | None) -> None:
        self._con = con
        self.path = path
        self.host = host
        self.secrets = secrets if secrets is not None else SecretBox()
        #: Held by every transaction: a replica takes in updates on the network's threads.
        self.lock = threading.RLock()
        #: Called after each committed transaction with its records (the replica publishes them).
        self.on_commit: list[Callable[[Sequence[Record]], None]] = []
        #: Called inside each local transaction with its records, before it commits (the
        #: replica adds them to its log in the same SQLite transaction).
        self.on_write: list[Callable[[Sequence[Record]], None]] = []

    # ------------------------------------------------------------ opening
    @classmethod
    def open(
        cls,
        path: str | Path,
        *,
        create: bool = False,
        host: str | None = None,
        secrets: SecretBox | None = None,
    ) -> ConfigStore:
        """Open the database at ``path`` (``create``: make it when it is not there)."""
        p = Path(path)
        if p.exists():
            diagnose(p)
        elif not create:
            raise ConfigError(
                f"{p}: no configuration database there "
                "(create one with `dca config set` or `dca config import`)"
            )
        else:
            p.parent.mkdir(parents=True, exist_ok=True)
        con = sqlite3.connect(str(p), isolation_level=None, check_same_thread=False, timeout=10.0)
        # WAL: readers in other processes (a run, `dca config get`) never wait for a writer,
        # and a commit is one fsync of the log instead of the journal's several.
        con.execute("PRAGMA journal_mode = WAL")
        store = cls(con, p, host or "", secrets)
        store._migrate()
        if not host:
            # A replica's records carry its name; a database that never replicated, the machine's.
            store.host = store._meta_str("replica") or socket.gethostname()
        return store

    def claim_name(self, name: str) -> None:
        """Make this database the replica ``name`` (the name its records carry from now on);
        a database is one replica for good, so another name is refused."""
        check_key(name)
        with self.lock:
            have = self._meta_str("replica")
            if have and have != name:
                raise ConfigError(f"{self.path}: this database is the replica {have!r}, not {name!r}")
            if not have:
                with self.raw_transaction():
                    self._set_meta("replica", name)
            self.host = name

    def _migrate(self) -> None:
        con = self._con
        con.execute("BEGIN IMMEDIATE")
        try:
            con.execute(
                "CREATE TABLE IF NOT EXISTS schema_migrations"
                " (version INTEGER PRIMARY KEY, applied_at TEXT NOT NULL)"
            )
            done = {v for (v,) in con.execute("SELECT version FROM schema_migrations")}
            for version in sorted(MIGRATIONS):
                if version in done:
                    continue
                for statement in MIGRATIONS[version]:
                    con.execute(statement)
                con.execute("INSERT INTO schema_migrations VALUES (?, ?)", (version, _now()))
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise

    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> ConfigStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def replicated(self) -> bool:
        """Whether a replica log was ever attached (then every write must be logged in it)."""
        with self.lock:
            return self._con.execute("SELECT 1 FROM replica_updates LIMIT 1").fetchone() is not None

    @property
    def schema_version(self) -> int:
        (v,) = self._con.execute("SELECT MAX(version) FROM schema_migrations").fetchone()
        return int(v)

    # ------------------------------------------------------------ reading
    def lookup(self, key: str) -> Record | None:
        with self.lock:
            row = self._con.execute(f"{_SELECT} WHERE key = ?", (key,)).fetchone()
        return None if row is None else _record(row)

    def get(self, key: str) -> Record:
        """The entry of ``key``, or a :class:`ConfigError` that suggests near keys."""
        check_key(key)
        entry = self.lookup(key)
        if entry is None:
            raise ConfigError(self.unknown(key))
        return entry

    def unknown(self, key: str) -> str:
        near = difflib.get_close_matches(key, [e.key for e in self.entries()], n=3)
        hint = f"; did you mean {', '.join(near)}?" if near else ""
        return f"unknown key {key}{hint}"

    def entries(self, prefix: str = "") -> list[Record]:
        """Every entry whose key is ``prefix`` or below it (all entries for ``""``), by key."""
        sql = f"{_SELECT} ORDER BY key"
        params: tuple[str, ...] = ()
        if prefix:
            check_key(prefix)
            sql = f"{_SELECT} WHERE key = ? OR (key >= ? AND key < ?) ORDER BY key"
            params = (prefix, prefix + ".", prefix + "/")
        with self.lock:
            return [_record(r) for r in self._con.execute(sql, params)]

    def history(self, prefix: str = "", limit: int | None = None) -> list[Record]:
        """Every change of ``prefix`` and the keys below it, oldest first."""
        sql = "SELECT key, type, value, at, who, host, clock, txn FROM history"
        params: tuple[object, ...] = ()
        if prefix:
            check_key(prefix)
            sql += " WHERE key = ? OR (key >= ? AND key < ?)"
            params = (prefix, prefix + ".", prefix + "/")
        sql += " ORDER BY clock, host"
        with self.lock:
            rows = [_record(r) for r in self._con.execute(sql, params)]
        return rows[-limit:] if limit else rows

    def reveal(self, entry: Record) -> Any:
        """The value of ``entry``, a secret decrypted (the runtime's own access; see params.py)."""
        if entry.type is ValueType.SECRET:
            return self.secrets.decrypt(entry.key, entry.value())
        return entry.value()

    # ------------------------------------------------------------ writing
    @contextmanager
    def transaction(self, who: str | None = None) -> Iterator[Transaction]:
        """All-or-nothing: every ``txn.set`` of the block commits together, or none does."""
        txn = Transaction(self, who or default_who())
        con = self._con
        with self.lock:
            con.execute("BEGIN IMMEDIATE")
            try:
                yield txn
                if txn.records:
                    for hook in self.on_write:
                        hook(txn.records)
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise
            for hook in self.on_commit:
                hook(txn.records)

    def set(
        self, key: str, value: object, *, vtype: ValueType | None = None, who: str | None = None
    ) -> Record:
        """One key in a transaction of its own."""
        with self.transaction(who) as txn:
            return txn.set(key, value, vtype=vtype)

    def next_clock(self) -> int:
        last = self._meta_int("clock")
        clock = max(int(time.time() * 1000) << 16, last + 1)
        self._set_meta("clock", clock)
        return clock

    def observe_clock(self, clock: int) -> None:
        if clock > self._meta_int("clock"):
            self._set_meta("clock", clock)

    def _meta_str(self, name: str) -> str:
        with self.lock:
            row = self._con.execute("SELECT value FROM meta WHERE name = ?", (name,)).fetchone()
        return str(row[0]) if row else ""

    def _meta_int(self, name: str) -> int:
        row = self._con.execute("SELECT value FROM meta WHERE name = ?", (name,)).fetchone()
        return int(row[0]) if row else 0

    def _set_meta(self, name: str, value: object) -> None:
        self._con.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (name, str(value)))

    def merge(self, records: Sequence[Record]) -> list[Record]:
        """Take in records from another replica, inside the caller's transaction (see
        :meth:`raw_transaction`): each new one goes into ``history``, and becomes the
        current value where it wins. Returns the records that were new here."""
        new: list[Record] = []
        con = self._con
        for r in records:
            cur = con.execute(
                "INSERT OR IGNORE INTO history (key, type, value, at, who, host, clock, txn)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (r.key, r.type.value, r.text, r.at, r.who, r.host, r.clock, r.txn),
            )
            if cur.rowcount == 0:
                continue
            new.append(r)
            # The current value becomes r only where r wins (the rule of Record.order).
            con.execute(
                "INSERT INTO entries VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT (key) DO UPDATE SET"
                " type = excluded.type, value = excluded.value, at = excluded.at, who = excluded.who,"
                " host = excluded.host, clock = excluded.clock"
                " WHERE (excluded.clock, excluded.host) > (entries.clock, entries.host)",
                (r.key, r.type.value, r.text, r.at, r.who, r.host, r.clock),
            )
        if new:
            self.observe_clock(max(r.clock for r in new))
        return new

    @contextmanager
    def raw_transaction(self) -> Iterator[sqlite3.Connection]:
        """A write transaction for the replication engine (its log and :meth:`merge`)."""
        con = self._con
        with self.lock:
            con.execute("BEGIN IMMEDIATE")
            try:
                yield con
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise

    def _put_entry(self, r: Record) -> None:
        self._con.execute(
            "INSERT OR REPLACE INTO entries VALUES (?, ?, ?, ?, ?, ?, ?)",
            (r.key, r.type.value, r.text, r.at, r.who, r.host, r.clock),
        )

    def _check_nesting(self, key: str) -> None:
        parts = key.split(".")
        for i in range(1, len(parts)):
            above = ".".join(parts[:i])
            if self.lookup(above) is not None:
                raise ConfigError(f"{key}: {above} holds a value, so it cannot also have keys below it")
        below = self._con.execute(
            "SELECT key FROM entries WHERE key >= ? AND key < ? LIMIT 1", (key + ".", key + "/")
        ).fetchone()
        if below is not None:
            raise ConfigError(f"{key}: keys below it exist ({below[0]}), so it cannot hold a value")


class Transaction:
    """The writes of one :meth:`ConfigStore.transaction` block."""

    def __init__(self, store: ConfigStore, who: str) -> None:
        self.store = store
        self.who = who
        self.id = uuid.uuid4().hex[:16]
        self.records: list[Record] = []

    def set(self, key: str, value: object, *, vtype: ValueType | None = None, retype: bool = False) -> Record:
        """Set ``key`` to ``value``: of ``vtype`` if given (a new type for an existing key only
        with ``retype``), else of the key's current type, else of the value's own type. A
        secret's ``value`` is its plain text; it is stored encrypted."""
        store = self.store
        check_key(key)
        current = store.lookup(key)
        if current is None:
            store._check_nesting(key)
            vtype = vtype if vtype is not None else infer_type(value)
        elif vtype is None:
            vtype = current.type
        elif vtype is not current.type and not retype:
            raise ConfigError(
                f"{key} is {current.type.a}; to store {vtype.a} there, change its type explicitly (--retype)"
            )
        checked = check_value(key, vtype, value)
        stored = store.secrets.encrypt(checked) if vtype is ValueType.SECRET else checked
        rec = Record(key, vtype, encode(stored), _now(), self.who, store.host, store.next_clock(), self.id)
        store._con.execute(
            "INSERT INTO history (key, type, value, at, who, host, clock, txn)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (rec.key, rec.type.value, rec.text, rec.at, rec.who, rec.host, rec.clock, rec.txn),
        )
        store._put_entry(rec)
        self.records.append(rec)
        return rec


def _record(row: tuple[Any, ...]) -> Record:
    txn = row[7] if len(row) > 7 else ""
    return Record(row[0], ValueType(row[1]), row[2], row[3], row[4], row[5], int(row[6]), txn)
