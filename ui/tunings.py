"""Saved tunings: named parameter sets per vehicle in a local SQLite file.

The path comes from ``WILLANS_TUNINGS_DB`` or defaults to
``$XDG_DATA_HOME/willans-ev-lab/tunings.sqlite`` (``~/.local/share/...``).
All SQL is parameterised. A corrupt file is moved aside (kept, not deleted)
and a fresh one created; the caller gets a notice to show.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path

from willans_core import ParameterError, PowertrainParams

MAX_NAME_LENGTH = 80
MAX_TUNINGS_PER_VEHICLE = 200

_SCHEMA = """
CREATE TABLE IF NOT EXISTS tunings (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    vehicle_id TEXT NOT NULL,
    name TEXT NOT NULL,
    params_json TEXT NOT NULL,
    created_at REAL NOT NULL,
    UNIQUE (vehicle_id, name)
)
"""


def default_path() -> Path:
    """Tunings database path: ``WILLANS_TUNINGS_DB`` or a per-user data folder."""
    env = os.environ.get("WILLANS_TUNINGS_DB")
    if env:
        return Path(env).expanduser()
    base = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return base / "willans-ev-lab" / "tunings.sqlite"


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
        self._open()

    def _connect(self) -> sqlite3.Connection:
        return sqlite3.connect(self.path, timeout=5.0)

    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            with self._connect() as con:
                con.execute(_SCHEMA)
                con.execute("SELECT id, vehicle_id, name, params_json, created_at FROM tunings LIMIT 1").fetchall()
                ok = con.execute("PRAGMA quick_check").fetchone()
                if not ok or ok[0] != "ok":
                    raise sqlite3.DatabaseError(f"integrity check says {ok!r}")
        except sqlite3.DatabaseError as exc:
            aside = self.path.with_name(f"{self.path.name}.corrupt-{time.strftime('%Y%m%d-%H%M%S')}")
            self.path.replace(aside)
            with self._connect() as con:
                con.execute(_SCHEMA)
            self.notice = (
                f"The saved-tunings file {self.path} could not be read ({exc}); it was moved to {aside} "
                "and a new, empty one was created."
            )

    def save(self, vehicle_id: str, name: str, params: PowertrainParams) -> None:
        """Save (or overwrite) a named parameter set for a vehicle."""
        name = name.strip()
        if not name:
            raise ParameterError("give the tuning a name")
        if len(name) > MAX_NAME_LENGTH:
            raise ParameterError(f"the name has {len(name)} characters; at most {MAX_NAME_LENGTH} are allowed")
        with self._connect() as con:
            count = con.execute("SELECT COUNT(*) FROM tunings WHERE vehicle_id = ?", (vehicle_id,)).fetchone()[0]
            exists = con.execute(
                "SELECT 1 FROM tunings WHERE vehicle_id = ? AND name = ?", (vehicle_id, name)
            ).fetchone()
            if count >= MAX_TUNINGS_PER_VEHICLE and not exists:
                raise ParameterError(f"at most {MAX_TUNINGS_PER_VEHICLE} saved tunings per vehicle; delete one first")
            con.execute(
                "INSERT INTO tunings (vehicle_id, name, params_json, created_at) VALUES (?, ?, ?, ?) "
                "ON CONFLICT (vehicle_id, name) DO UPDATE SET params_json = excluded.params_json, "
                "created_at = excluded.created_at",
                (vehicle_id, name, _dump(params), time.time()),
            )

    def list(self, vehicle_id: str) -> list[Tuning]:
        """The vehicle's saved tunings, newest first (unreadable rows are skipped)."""
        with self._connect() as con:
            rows = con.execute(
                "SELECT id, vehicle_id, name, params_json, created_at FROM tunings WHERE vehicle_id = ? "
                "ORDER BY created_at DESC",
                (vehicle_id,),
            ).fetchall()
        out = []
        for row in rows:
            try:
                params = _load(row[3])
            except (ParameterError, ValueError, TypeError, KeyError):
                continue
            out.append(Tuning(id=row[0], vehicle_id=row[1], name=row[2], params=params, created_at=row[4]))
        return out

    def delete(self, tuning_id: int) -> None:
        with self._connect() as con:
            con.execute("DELETE FROM tunings WHERE id = ?", (int(tuning_id),))


def _dump(params: PowertrainParams) -> str:
    data = params.as_dict()
    if math.isinf(data["max_regen_w"]):
        data["max_regen_w"] = None
    return json.dumps(data)


def _load(text: str) -> PowertrainParams:
    data = json.loads(text)
    if data.get("max_regen_w") is None:
        data["max_regen_w"] = math.inf
    return PowertrainParams(**data)
