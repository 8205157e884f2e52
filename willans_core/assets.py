"""Location of the shipped data files.

One path constant locates every asset; nothing is read at import time.
"""

from __future__ import annotations

from pathlib import Path

#: The repository's ``assets/`` folder (drive cycles and vehicle data, with provenance).
ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"
