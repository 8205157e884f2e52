"""Build ``assets/vehicles/epa_catalogue.csv`` and ``epa_excluded.csv`` from EPA's Test Car List releases.

The same command as ``python -m willans_core catalogue build`` (the build is
``willans_core.catalogue_build``; its docstring and ``assets/vehicles/CATALOGUE.md`` give the inputs and
rules). Run from the repository root::

    python tools/build_catalogue.py --out assets/vehicles                        # the shipped catalogue
    python tools/build_catalogue.py --release 25-testcar-2025-xx-xx.xlsx --out DIR  # add a new EPA release

Build time only: the product reads only the two CSV files.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from willans_core.catalogue_build import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
