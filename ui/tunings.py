"""Saved tunings: named parameter sets per vehicle in a local SQLite file, shared by every user of a server.

The path comes from ``WILLANS_TUNINGS_DB`` or defaults to
``$XDG_DATA_HOME/willans-ev-lab/tunings.sqlite`` (``~/.local/share/...``).
All SQL is parameterised, and every write is one transaction (a crash mid-save leaves the
file as it was). Saving under a name that exists is refused with ``NameTakenError`` unless
the caller says to overwrite; a delete only marks the row, so it can be undone for
``UNDO_DAYS`` days. A corrupt file is moved aside (kept, not deleted) and a fresh one
created; the caller gets a notice to show, which never names a server path (the log does).
A store that cannot be written (read-only or full disk) raises ``StoreError`` with a
message a user can act on.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sqlite3
import time
import unicodedata
from dataclasses import dataclass
from pathlib import Path

from willans_core import ParameterError, PowertrainParams, limits
from willans_core.errors import WillansError

MAX_NAME_LENGTH = 80
#: Live tunings one creator (a browser session) may hold; a flood from one visitor stops there, for that visitor
#: only (willans_core.limits). The whole store holds at most MAX_TUNINGS_TOTAL.
MAX_TUNINGS_PER_CREATOR = limits.MAX_TUNINGS_PER_SESSION
MAX_TUNINGS_TOTAL = limits.MAX_TUNINGS_TOTAL
#: A deleted tuning can be restored for this long; then it is purged.
UNDO_DAYS = 7
#: Seconds a writer waits for another writer to finish.
BUSY_TIMEOUT_S = 5.0

_LOG = logging.getLogger("willans_ev_lab")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS tunings (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    vehicle_id TEXT NOT NULL,
    name TEXT NOT NULL,
    params_json TEXT NOT NULL,
    created_at REAL NOT NULL,
    deleted_at REAL,
    deleted_name TEXT,
    creator TEXT,
    UNIQUE (vehicle_id, name)
)
"""
#: Listing a vehicle's newest tunings reads this index (no table scan): the same cost at 10 or 10,000 rows.
_INDEXES = (
    "CREATE INDEX IF NOT EXISTS tunings_live ON tunings (vehicle_id, deleted_at, created_at DESC, id DESC)",
    "CREATE INDEX IF NOT EXISTS tunings_creator ON tunings (creator, deleted_at)",
)

#: sqlite3 error codes (sqlite3.Error.sqlite_errorcode & 0xFF) and what a user is told.
_WRITE_FAILURES = {
    3: "the server may not write the saved-tunings store (permission denied)",  # SQLITE_PERM
    5: "another user is saving at this moment; try again in a few seconds",  # SQLITE_BUSY
    6: "another user is saving at this moment; try again in a few seconds",  # SQLITE_LOCKED
    8: "the saved-tunings store is read-only on this server",  # SQLITE_READONLY
    10: "the server could not write to its disk",  # SQLITE_IOERR
    13: "the server's disk is full",  # SQLITE_FULL
    14: "the server cannot open its saved-tunings store",  # SQLITE_CANTOPEN
}


class StoreError(WillansError, RuntimeError):
    """The tunings store cannot be read or written (read-only or full disk, busy, unreadable)."""


class NameTakenError(ParameterError):
    """A tuning of that name exists for the vehicle; save again with ``overwrite=True`` or another name."""


def default_path() -> Path:
    """Tunings database path: ``WILLANS_TUNINGS_DB`` or a per-user data folder."""
    env = os.environ.get("WILLANS_TUNINGS_DB")
    if env:
        return Path(env).expanduser()
    base = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return base / "willans-ev-lab" / "tunings.sqlite"


def check_name(name: str) -> str:
    """The tuning name to store: trimmed, NFC-normalised, 1 to MAX_NAME_LENGTH characters, no control characters.

    Raises ParameterError saying what is wrong and what is allowed.
    """
    if not isinstance(name, str):
        raise ParameterError(f"a tuning name is text, got {type(name).__name__}")
    name = unicodedata.normalize("NFC", name).strip()
    if not name:
        raise ParameterError("give the tuning a name")
    if len(name) > MAX_NAME_LENGTH:
        raise ParameterError(f"the name has {len(name)} characters; at most {MAX_NAME_LENGTH} are allowed")
    bad = next((ch for ch in name if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp")), None)
    if bad is not None and bad not in ("\u200c", "\u200d"):
        raise ParameterError(
            f"the name holds the invisible or control character U+{ord(bad):04X}; use letters, digits, spaces "
            "and punctuation only"
        )
    return name


@dataclass(frozen=True, kw_only=True)
class Tuning:
    id: int
    vehicle_id: str
    name: str
    params: PowertrainParams
    created_at: float


class TuningStore:
    """A small SQLite store of named parameter sets."""

    def __init__(self, path: Path | str | None = None):
        self.path = Path(path) if path is not None else default_path()
        self.notice: str | None = None
        self.available = True  # can be read
        self.writable = True  # can be written
        self._open()

    def _connect(self) -> sqlite3.Connection:
        return sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_S, isolation_level=None)

    def _open(self) -> None:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._create()
        except sqlite3.DatabaseError as exc:
            if _code(exc) in _WRITE_FAILURES or isinstance(exc, sqlite3.OperationalError):
                self._unavailable(exc)
                return
            self._move_aside(exc)
        except OSError as exc:
            self._unavailable(exc)

    def _create(self) -> None:
        con = self._connect()
        try:
            ok = con.execute("PRAGMA quick_check").fetchone()
            if not ok or ok[0] != "ok":
                raise sqlite3.DatabaseError(f"integrity check says {ok!r}")
            con.execute(_SCHEMA)
            columns = {row[1] for row in con.execute("PRAGMA table_info(tunings)")}
            for column in ("deleted_at REAL", "deleted_name TEXT", "creator TEXT"):  # a file from an older version
                if column.split()[0] not in columns:
                    con.execute(f"ALTER TABLE tunings ADD COLUMN {column}")
            con.execute("SELECT id, vehicle_id, name, params_json, created_at, deleted_at FROM tunings LIMIT 1")
            try:
                for index in _INDEXES:  # a file from an older version gets them here (a read-only one lists without)
                    con.execute(index)
                con.execute("DELETE FROM tunings WHERE deleted_at < ?", (time.time() - UNDO_DAYS * 86400.0,))
            except sqlite3.OperationalError as exc:
                if _code(exc) not in (8, 13, 3):  # read-only, full, no permission: readable all the same
                    raise
                _LOG.warning("saved-tunings store %s cannot be written: %s", self.path, exc)
                self.writable = False
                self.notice = (
                    f"Saved tunings can be loaded but not saved or deleted on this server ({_reason(exc)}); "
                    "download the parameters as JSON to keep them."
                )
        finally:
            con.close()

    def _move_aside(self, exc: Exception) -> None:
        aside = self.path.with_name(f"{self.path.name}.corrupt-{time.strftime('%Y%m%d-%H%M%S')}")
        try:
            self.path.replace(aside)
            self._create()
        except (OSError, sqlite3.Error) as again:
            self._unavailable(again)
            return
        _LOG.warning("saved-tunings file %s could not be read (%s); moved to %s", self.path, exc, aside)
        self.notice = (
            "The saved-tunings file could not be read, so it was moved aside (kept as a copy next to it, for the "
            "operator) and a new, empty one was created."
        )

    def _unavailable(self, exc: Exception) -> None:
        _LOG.warning("saved-tunings store %s is not available: %s", self.path, exc)
        self.available = self.writable = False
        self.notice = (
            f"Saved tunings are not available on this server ({_reason(exc)}); download the parameters as JSON "
            "to keep them."
        )

    def _write(self, sql_steps) -> None:
        """Run ``sql_steps(con)`` in one IMMEDIATE transaction; a failure rolls back and raises StoreError."""
        if not self.writable:
            raise StoreError(self.notice or "saved tunings are not available on this server")
        try:
            con = self._connect()
        except sqlite3.Error as exc:
            raise StoreError(f"{_reason(exc)}; nothing was changed") from None
        try:
            con.execute("BEGIN IMMEDIATE")
            try:
                sql_steps(con)
            except BaseException:
                if con.in_transaction:  # SQLite rolls back by itself after some errors (a full disk)
                    con.execute("ROLLBACK")
                raise
            con.execute("COMMIT")
        except sqlite3.Error as exc:
            _LOG.warning("saved-tunings store %s: write failed: %s", self.path, exc)
            raise StoreError(f"{_reason(exc)}; nothing was changed") from None
        finally:
            con.close()

    def exists(self, vehicle_id: str, name: str) -> bool:
        """True when the vehicle has a (not deleted) tuning of that name."""
        name = check_name(name)
        if not self.available:
            return False
        with _reading(self) as con:
            row = con.execute(
                "SELECT 1 FROM tunings WHERE vehicle_id = ? AND name = ? AND deleted_at IS NULL", (vehicle_id, name)
            ).fetchone()
        return row is not None

    def free_name(self, vehicle_id: str, name: str) -> str:
        """``name``, or ``name (2)``, ``name (3)`` ... : the first that the vehicle's tunings do not use."""
        name = check_name(name)
        if not self.available:
            return name
        with _reading(self) as con:
            taken = {
                row[0]
                for row in con.execute(
                    "SELECT name FROM tunings WHERE vehicle_id = ? AND deleted_at IS NULL", (vehicle_id,)
                )
            }
        candidate, k = name, 2
        while candidate in taken:
            suffix = f" ({k})"
            candidate, k = name[: MAX_NAME_LENGTH - len(suffix)].rstrip() + suffix, k + 1
        return candidate

    def save(
        self,
        vehicle_id: str,
        name: str,
        params: PowertrainParams,
        *,
        overwrite: bool = False,
        creator: str | None = None,
    ) -> str:
        """Save a named parameter set for a vehicle; returns the stored name.

        ``creator`` (the browser session) may hold at most MAX_TUNINGS_PER_CREATOR live tunings; the store
        MAX_TUNINGS_TOTAL. Replacing a tuning does not count. Raises NameTakenError if the name exists and
        ``overwrite`` is false, ParameterError for a bad name or a limit reached, StoreError if the store
        cannot be written.
        """
        name = check_name(name)
        payload = _dump(params)

        def steps(con):
            # A deleted row gives up its name (it holds it in deleted_name), so only live rows conflict.
            live = (
                con.execute("SELECT 1 FROM tunings WHERE vehicle_id = ? AND name = ?", (vehicle_id, name)).fetchone()
                is not None
            )
            if live and not overwrite:
                raise NameTakenError(f"a tuning named {name!r} exists for this vehicle")
            if not live and creator is not None:
                mine = con.execute(
                    "SELECT COUNT(*) FROM tunings WHERE creator = ? AND deleted_at IS NULL", (creator,)
                ).fetchone()[0]
                if mine >= MAX_TUNINGS_PER_CREATOR:
                    raise ParameterError(
                        f"you have saved {mine} tunings in this session, the most one visitor may keep; "
                        "delete one of yours or replace one (save under its name) first"
                    )
            if not live:
                total = con.execute("SELECT COUNT(*) FROM tunings WHERE deleted_at IS NULL").fetchone()[0]
                if total >= MAX_TUNINGS_TOTAL:
                    raise ParameterError(
                        f"the server holds {total} saved tunings, its most; download the parameters as JSON instead"
                    )
            con.execute(
                "INSERT INTO tunings (vehicle_id, name, params_json, created_at, creator) VALUES (?, ?, ?, ?, ?) "
                "ON CONFLICT (vehicle_id, name) DO UPDATE SET params_json = excluded.params_json, "
                "created_at = excluded.created_at",
                (vehicle_id, name, payload, time.time(), creator),
            )

        self._write(steps)
        return name

    def list(self, vehicle_id: str, limit: int | None = None) -> list[Tuning]:
        """The vehicle's saved tunings, newest first (deleted and unreadable rows are skipped), at most ``limit``.

        With a limit the query reads that many rows of an index, whatever the store holds.
        """
        if not self.available:
            return []
        with _reading(self) as con:
            rows = con.execute(
                "SELECT id, vehicle_id, name, params_json, created_at FROM tunings "
                "WHERE vehicle_id = ? AND deleted_at IS NULL ORDER BY created_at DESC, id DESC LIMIT ?",
                (vehicle_id, -1 if limit is None else int(limit)),
            ).fetchall()
        out = []
        for row in rows:
            try:
                params = _load(row[3])
            except (ParameterError, ValueError, TypeError, KeyError):
                continue
            out.append(Tuning(id=row[0], vehicle_id=row[1], name=row[2], params=params, created_at=row[4]))
        return out

    def count(self, vehicle_id: str) -> int:
        """How many live tunings the vehicle has (an index count)."""
        if not self.available:
            return 0
        with _reading(self) as con:
            return con.execute(
                "SELECT COUNT(*) FROM tunings WHERE vehicle_id = ? AND deleted_at IS NULL", (vehicle_id,)
            ).fetchone()[0]

    def deleted(self, vehicle_id: str, limit: int = limits.MAX_DELETED_LISTED) -> list[tuple[int, str, float]]:
        """(id, name, deleted_at) of the vehicle's most recently deleted tunings that can still be restored.

        Restoring needs no session of the one who deleted: whoever saved a tuning (or anyone, as with a
        delete) can bring it back after a reload, for UNDO_DAYS days.
        """
        if not self.available:
            return []
        with _reading(self) as con:
            return [
                (int(r[0]), str(r[1]), float(r[2]))
                for r in con.execute(
                    "SELECT id, deleted_name, deleted_at FROM tunings WHERE vehicle_id = ? AND deleted_at > ? "
                    "ORDER BY deleted_at DESC, id DESC LIMIT ?",
                    (vehicle_id, time.time() - UNDO_DAYS * 86400.0, int(limit)),
                )
            ]

    def delete(self, tuning_id: int) -> None:
        """Mark a tuning deleted (``undo_delete`` restores it for UNDO_DAYS days); its name is free at once.

        The row keeps its name in ``deleted_name``; ``name`` becomes a NUL-prefixed placeholder, which no
        valid name can equal (``check_name`` refuses control characters).
        """
        self._write(
            lambda con: con.execute(
                "UPDATE tunings SET deleted_at = ?, deleted_name = name, name = char(0) || id "
                "WHERE id = ? AND deleted_at IS NULL",
                (time.time(), int(tuning_id)),
            )
        )

    def undo_delete(self, tuning_id: int) -> str | None:
        """Restore a deleted tuning; returns its name (with a suffix if the name was taken meanwhile), or None."""
        restored: list[str] = []

        def steps(con):
            row = con.execute(
                "SELECT vehicle_id, deleted_name FROM tunings WHERE id = ? AND deleted_at IS NOT NULL",
                (int(tuning_id),),
            ).fetchone()
            if row is None:
                return
            vehicle_id, name = row
            taken = {
                r[0]
                for r in con.execute(
                    "SELECT name FROM tunings WHERE vehicle_id = ? AND deleted_at IS NULL", (vehicle_id,)
                )
            }
            new_name, k = name, 2
            while new_name in taken:
                suffix = f" ({k})"
                new_name, k = name[: MAX_NAME_LENGTH - len(suffix)].rstrip() + suffix, k + 1
            con.execute(
                "UPDATE tunings SET deleted_at = NULL, deleted_name = NULL, name = ? WHERE id = ?",
                (new_name, int(tuning_id)),
            )
            restored.append(new_name)

        self._write(steps)
        return restored[0] if restored else None


class _reading:
    """A read-only use of the store; sqlite errors become StoreError."""

    def __init__(self, store: TuningStore):
        self.store = store

    def __enter__(self) -> sqlite3.Connection:
        try:
            self.con = self.store._connect()
        except sqlite3.Error as exc:
            raise StoreError(f"{_reason(exc)}; saved tunings cannot be read") from None
        return self.con

    def __exit__(self, exc_type, exc, tb):
        self.con.close()
        if isinstance(exc, sqlite3.Error):
            _LOG.warning("saved-tunings store %s: read failed: %s", self.store.path, exc)
            raise StoreError(f"{_reason(exc)}; saved tunings cannot be read") from None
        return False


def _code(exc: BaseException) -> int | None:
    code = getattr(exc, "sqlite_errorcode", None)
    return None if code is None else code & 0xFF


def _reason(exc: BaseException) -> str:
    """What went wrong, in words for a user (never a path)."""
    if isinstance(exc, PermissionError):
        return "the server may not write the saved-tunings store (permission denied)"
    if isinstance(exc, OSError):
        return "the server cannot create its saved-tunings store"
    return _WRITE_FAILURES.get(_code(exc), "the saved-tunings store cannot be used")


def _dump(params: PowertrainParams) -> str:
    data = params.as_dict()
    if math.isinf(data["max_regen_w"]):
        data["max_regen_w"] = None
    return json.dumps(data)


def _load(text: str) -> PowertrainParams:
    data = limits.loads_json(text, what="a stored tuning", max_chars=4000)
    if not isinstance(data, dict):
        raise ParameterError("a stored tuning is not an object of parameters")
    if data.get("max_regen_w") is None:
        data["max_regen_w"] = math.inf
    return PowertrainParams(**data)
