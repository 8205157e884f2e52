"""Location of the shipped data files.

One path constant locates every asset; nothing is read at import time. The data live in the repository's
top-level ``assets/`` folder; an installed ``willans_core`` (``pip install .``) carries a copy of that folder
as ``willans_core/assets_data/`` (pyproject.toml maps one onto the other).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from .errors import AssetError

_PACKAGE_DIR = Path(__file__).resolve().parent

#: Where an installed package keeps the data (the wheel's copy of ``assets/``).
INSTALLED_ASSETS_DIR = _PACKAGE_DIR / "assets_data"

#: Where a source checkout keeps them: the repository's ``assets/`` folder.
SOURCE_ASSETS_DIR = _PACKAGE_DIR.parent / "assets"


def _assets_dir() -> Path:
    """The installed copy when there is one, else the source tree's ``assets/``."""
    if INSTALLED_ASSETS_DIR.is_dir():
        return INSTALLED_ASSETS_DIR
    return SOURCE_ASSETS_DIR


#: The folder holding the drive cycles and vehicle data, with provenance (``README.md`` inside it).
ASSETS_DIR = _assets_dir()


def read_rows(path: Path, what: str, *, required: Sequence[str] = (), allow_empty: bool = False) -> list[dict]:
    """The rows of a shipped CSV file as dicts of text.

    Any failure to read it, a missing ``required`` column or (unless ``allow_empty``) no rows raises
    :class:`~willans_core.errors.AssetError` naming ``what`` (``"vehicle catalogue"``) and the file.
    """
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            header = reader.fieldnames or []
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise AssetError(f"{what} {path} cannot be read: {exc}") from exc
    missing = [c for c in required if c not in header]
    if missing:
        raise AssetError(f"{what} {path} is corrupt: missing columns {', '.join(missing)}")
    if not rows and not allow_empty:
        raise AssetError(f"{what} {path} has no rows")
    return rows
