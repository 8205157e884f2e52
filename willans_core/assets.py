"""Location of the shipped data files.

One path constant locates every asset; nothing is read at import time. The data live in the repository's
top-level ``assets/`` folder; an installed ``willans_core`` (``pip install .``) carries a copy of that folder
as ``willans_core/assets_data/`` (pyproject.toml maps one onto the other).
"""

from __future__ import annotations

from pathlib import Path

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
