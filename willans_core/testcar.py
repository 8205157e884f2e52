"""Read an EPA Test Car List release, as EPA publishes it, into the catalogue build's configuration rows.

EPA publishes one *Data on Cars Used for Testing Fuel Economy* file per model year, an ``.xlsx``
workbook (``24-testcar-2024-05-17_0.xlsx``) or, in some years, a ``.csv`` with the same columns. This
module reads either, keeps the electricity tests and groups them into one row per tested
configuration, in the layout of the project's extract ``epa_test_car_ev_configs.csv`` (its
``PROVENANCE.md`` §4; ``assets/vehicles/CATALOGUE.md`` "Source"). That extract is itself accepted
as a release (detected by its header), so older years can come from it and newer ones from EPA's
files.

Conversion of a cell to text follows NREL's ``xlsx_to_csv`` (openpyxl ``cell.value`` through
``csv.writer``): a number is written as its shortest round-trip text (``32.65``, not Excel's
display ``32.650``), a whole number without a decimal point (``4750``), an empty cell as ``""``.
The workbook is read with python-calamine (imported only when an ``.xlsx`` is read).

Rules (the extract's, ``PROVENANCE.md`` §4 and ``PROVENANCE_2024.md`` §2):

* electricity rows: ``Test Fuel Type Description`` is ``Electricity``;
* ``likely_bev``: the same manufacturer code and Test Vehicle ID has no non-electric test in the
  file, and the model name does not suggest a plug-in hybrid or range extender
  (:data:`PHEV_NAME`);
* a configuration is one (manufacturer code, Test Vehicle ID, configuration number, target and
  set A/B/C, ETW); its CD UDDS and CD HWY values are the ``;``-joined ``RND_ADJ_FE`` of its
  ``Charge Depleting UDDS`` and ``Charge Depleting Highway`` tests in file order;
* ``csv_rows`` are the file's row numbers with the header as row 1.
"""

from __future__ import annotations

import csv
import hashlib
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .errors import ParameterError

#: EPA column -> the extract's column name (only those the build uses or carries).
EPA_COLUMNS = {
    "Model Year": "model_year",
    "Vehicle Manufacturer Name": "mfr_name",
    "Veh Mfr Code": "mfr_code",
    "Represented Test Veh Make": "make",
    "Represented Test Veh Model": "model",
    "Test Vehicle ID": "test_vehicle_id",
    "Test Veh Configuration #": "config",
    "Actual Tested Testgroup": "test_group",
    "Vehicle Type": "vehicle_type",
    "Rated Horsepower": "rated_hp",
    "Drive System Code": "drive_code",
    "Drive System Description": "drive_desc",
    "Equivalent Test Weight (lbs.)": "etw_lb",
    "Test Number": "test_number",
    "Test Procedure Description": "test_proc",
    "Test Fuel Type Description": "fuel",
    "RND_ADJ_FE": "rnd_adj_fe",
    "FE_UNIT": "fe_unit",
    "Target Coef A (lbf)": "target_a_lbf",
    "Target Coef B (lbf/mph)": "target_b_lbf_per_mph",
    "Target Coef C (lbf/mph**2)": "target_c_lbf_per_mph2",
    "Set Coef A (lbf)": "set_a_lbf",
    "Set Coef B (lbf/mph)": "set_b_lbf_per_mph",
    "Set Coef C (lbf/mph**2)": "set_c_lbf_per_mph2",
}
#: The configuration columns every release yields (the extract's, less its own bookkeeping columns).
CONFIG_COLUMNS = (
    "source_file_year",
    "model_year",
    "mfr_name",
    "mfr_code",
    "make",
    "model",
    "test_vehicle_id",
    "config",
    "test_group",
    "vehicle_type",
    "rated_hp",
    "drive_code",
    "drive_desc",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "set_a_lbf",
    "set_b_lbf_per_mph",
    "set_c_lbf_per_mph2",
    "cd_udds_unadj_mpge",
    "cd_hwy_unadj_mpge",
    "udds_test_numbers",
    "hwy_test_numbers",
    "n_tests_listed",
    "csv_rows",
    "likely_bev",
)
#: A model name that suggests a plug-in hybrid or range extender (the extract's ``name_suggests_phev_or_rex``).
PHEV_NAME = re.compile(r"phev|hybrid|plug-in|\brex\b|volt", re.IGNORECASE)
CD_UDDS = "Charge Depleting UDDS"
CD_HWY = "Charge Depleting Highway"
#: The configuration key (``PROVENANCE_2024.md`` §2): one tested configuration in one file.
_CONFIG_KEY = (
    "mfr_code",
    "test_vehicle_id",
    "config",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "set_a_lbf",
    "set_b_lbf_per_mph",
    "set_c_lbf_per_mph2",
    "etw_lb",
)


@dataclass(frozen=True)
class Release:
    """One input file read: its configuration rows, the model years they stand for, and where they came from."""

    path: Path
    kind: str  # "xlsx", "csv" (EPA's columns) or "configs" (the project's extract)
    years: tuple[int, ...]
    configs: tuple[dict, ...]
    sha256: str
    electricity_rows: int


def cell_text(value: object) -> str:
    """One cell as NREL's conversion writes it: shortest round-trip number, whole numbers without ``.0``."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).upper()
    if isinstance(value, float):
        return str(int(value)) if value.is_integer() else repr(value)
    if isinstance(value, int):
        return str(value)
    return str(value)


def _sheet_rows(path: Path) -> list[list[str]]:
    """Every row of the workbook's single sheet as cell text (the header first)."""
    try:
        from python_calamine import CalamineWorkbook
    except ImportError:  # pragma: no cover - a dependency of the package
        raise ParameterError(
            "reading an .xlsx release needs python-calamine (pip install python-calamine); "
            "or give the release as a .csv with EPA's columns"
        ) from None
    try:
        book = CalamineWorkbook.from_path(str(path))
        names = book.sheet_names
        if not names:
            raise ParameterError(f"release {path}: the workbook has no sheet")
        table = book.get_sheet_by_name(names[0]).to_python()
    except ParameterError:
        raise
    except Exception as exc:  # calamine raises its own error types for a file that is not a workbook
        raise ParameterError(f"release {path} cannot be read as an .xlsx workbook: {exc}") from None
    return [[cell_text(v) for v in row] for row in table]


def _csv_rows(path: Path) -> list[list[str]]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            return [row for row in csv.reader(handle)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ParameterError(f"release {path} cannot be read: {exc}") from None


def check_release_path(path: str | Path) -> Path:
    """The path of a release if it exists and has a suffix the reader knows.

    Raises
    ------
    ParameterError
        If not (the message says what is allowed).
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"release {path} not found")
    if path.suffix.lower() not in (".xlsx", ".csv"):
        raise ParameterError(f"release {path}: give EPA's .xlsx or .csv Test Car List (or the configs extract .csv)")
    return path


def read_release(path: str | Path) -> Release:
    """Read one release: an EPA Test Car List (``.xlsx`` or ``.csv``) or the project's configs extract (``.csv``).

    A file read before (same path, size and modification time) is not parsed again in this process.

    Raises
    ------
    ParameterError
        If the file is missing or unreadable, lacks EPA's columns, or holds no electricity test.
    """
    path = check_release_path(path)
    stat = path.stat()
    return _read_release(path.resolve(), stat.st_size, stat.st_mtime_ns)


@lru_cache(maxsize=8)
def _read_release(path: Path, _size: int, _mtime_ns: int) -> Release:
    data = path.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    if path.suffix.lower() == ".xlsx":
        table, kind = _sheet_rows(path), "xlsx"
    elif path.suffix.lower() == ".csv":
        table, kind = _csv_rows(path), "csv"
    else:
        raise ParameterError(f"release {path}: give EPA's .xlsx or .csv Test Car List (or the configs extract .csv)")
    if not table:
        raise ParameterError(f"release {path} is empty")
    header = [h.strip() for h in table[0]]
    if kind == "csv" and set(CONFIG_COLUMNS) <= set(header):
        configs = tuple(dict(zip(header, row, strict=False)) for row in table[1:] if any(row))
        for row in configs:
            for key in CONFIG_COLUMNS:
                row.setdefault(key, "")
        years = tuple(sorted({int(row["source_file_year"]) for row in configs}))
        if not configs:
            raise ParameterError(f"release {path} has no configuration rows")
        return Release(path, "configs", years, configs, digest, sum(int(r["n_tests_listed"] or 0) for r in configs))
    missing = [name for name in EPA_COLUMNS if name not in header]
    if missing:
        raise ParameterError(
            f"release {path} is not an EPA Test Car List: missing columns {', '.join(missing)} "
            "(or, for the configs extract, its columns " + ", ".join(CONFIG_COLUMNS[:3]) + ", ...)"
        )
    index = {EPA_COLUMNS[name]: header.index(name) for name in EPA_COLUMNS}
    rows = []
    for number, cells in enumerate(table[1:], start=2):
        if not any(c.strip() for c in cells):
            continue
        cells = cells + [""] * (len(header) - len(cells))
        rows.append({key: cells[i].strip() for key, i in index.items()} | {"csv_row": str(number)})
    configs, year = _configs(rows, path)
    return Release(path, kind, (year,), configs, digest, sum(1 for r in rows if r["fuel"] == "Electricity"))


def _configs(rows: list[dict], path: Path) -> tuple[tuple[dict, ...], int]:
    """Group a release's electricity rows into configurations; also return the file's model year."""
    years = Counter(rows_year for r in rows if (rows_year := r["model_year"]))
    if not years:
        raise ParameterError(f"release {path} has no Model Year")
    year_text = years.most_common(1)[0][0]
    try:
        year = int(year_text)
    except ValueError:
        raise ParameterError(f"release {path}: Model Year {year_text!r} is not a year") from None
    non_electric = {(r["mfr_code"], r["test_vehicle_id"]) for r in rows if r["fuel"] != "Electricity"}
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        if row["fuel"] == "Electricity":
            groups.setdefault(tuple(row[k] for k in _CONFIG_KEY), []).append(row)
    if not groups:
        raise ParameterError(f"release {path} holds no electricity test (Test Fuel Type Description 'Electricity')")
    out = []
    for members in groups.values():
        first = members[0]
        udds = [r for r in members if r["test_proc"] == CD_UDDS]
        hwy = [r for r in members if r["test_proc"] == CD_HWY]
        bev = (first["mfr_code"], first["test_vehicle_id"]) not in non_electric and not PHEV_NAME.search(first["model"])
        config = {key: first.get(key, "") for key in CONFIG_COLUMNS}
        config.update(
            source_file_year=str(year),
            cd_udds_unadj_mpge=";".join(r["rnd_adj_fe"] for r in udds),
            cd_hwy_unadj_mpge=";".join(r["rnd_adj_fe"] for r in hwy),
            udds_test_numbers=";".join(r["test_number"] for r in udds),
            hwy_test_numbers=";".join(r["test_number"] for r in hwy),
            n_tests_listed=str(len(members)),
            csv_rows=";".join(r["csv_row"] for r in members),
            likely_bev=str(bev),
            test_procedures=";".join(sorted({r["test_proc"] for r in members})),
        )
        out.append(config)
    return tuple(out), year


def merge_releases(base: Sequence[Release], releases: Iterable[Release]) -> tuple[list[dict], dict[int, Release]]:
    """Configuration rows of every model year, each year from the last input that holds it.

    ``base`` come first, then ``releases`` in order; a later input's year replaces every row of
    that year from an earlier one (a newer EPA release of a model year supersedes the older).
    Returns the rows (by year, then in file order) and the input each year came from.
    """
    by_year: dict[int, Release] = {}
    for release in [*base, *releases]:
        for year in release.years:
            by_year[year] = release
    rows = []
    for year in sorted(by_year):
        rows += [dict(r) for r in by_year[year].configs if int(r["source_file_year"]) == year]
    return rows, by_year


__all__ = ["CONFIG_COLUMNS", "EPA_COLUMNS", "Release", "cell_text", "merge_releases", "read_release"]
