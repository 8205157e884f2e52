"""Build ``assets/vehicles/epa_catalogue.csv`` and ``epa_excluded.csv`` from EPA's Test Car List releases.

The same command as ``python -m willans_core catalogue build`` (the build is
``willans_core.catalogue_build``; its docstring and ``assets/vehicles/CATALOGUE.md`` give the inputs and
rules). Run from the repository root::

    python tools/build_catalogue.py --out assets/vehicles                           # the shipped catalogue
    python tools/build_catalogue.py --release 25-testcar-2025-xx-xx.xlsx --out DIR  # add a new EPA release

Build time only: the product reads only the two CSV files. Exit status 0, or 2 with one line on stderr
for a missing or unreadable input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from willans_core.catalogue_build import add_arguments, run_args  # noqa: E402
from willans_core.errors import ParameterError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        print(run_args(args)[1])
    except ParameterError as exc:
        print(f"build_catalogue: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
