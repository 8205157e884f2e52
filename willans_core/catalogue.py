"""The EPA catalogue: every battery-electric vehicle the EPA tested, loaded and validated.

The catalogue ``assets/vehicles/epa_catalogue.csv`` holds the battery-electric rows of the
MY2011-2024 EPA Test Car Lists, one per tested configuration, with a stable id such as
``epa-2019-tsl-xd219-126944-0`` (``epa-<file year>-<manufacturer code>-<Test Vehicle ID>-<config>``).
It is built by :mod:`willans_core.catalogue_build` (``python -m willans_core catalogue build``); ``assets/vehicles/CATALOGUE.md`` gives the source and
every exclusion rule with its count.

The Test Car List gives road load, ETW and City/Highway fuel economy but no charging efficiency:
catalogue vehicles use :data:`~willans_core.vehicles.DEFAULT_CHARGE_EFFICIENCY` (0.88, inside the
85-92 % band of docs/METHOD.md §4) unless the caller gives another. Their preset is
:data:`CATALOGUE_PRESET` (the middle of the plausible ranges, RF 0.94, 5 mph cutoff, no regen power
limit: the list gives no motor power). The eight thesis vehicles keep their own values and presets.

This module only loads. Search and filters over any vehicle list are in :mod:`willans_core.search`,
the fleet fits in :mod:`willans_core.fleet`. Importing it registers the catalogue as a source of
:func:`willans_core.vehicles.load_vehicle`.
"""

from __future__ import annotations

import difflib
import math
from functools import lru_cache
from pathlib import Path

from .assets import read_rows
from .errors import AssetError, ParameterError, UnknownIdError
from .fitting import PREFERRED_REGEN_FRACTION
from .powertrain import PLAUSIBLE_RANGES, PowertrainParams
from .units import KG_PER_LB
from .vehicles import (
    CATALOGUE_ID_PREFIX,
    DEFAULT_CHARGE_EFFICIENCY,
    VEHICLES_DIR,
    Vehicle,
    VehicleSource,
    register_vehicle_source,
)

CATALOGUE_FILE = VEHICLES_DIR / "epa_catalogue.csv"


def _middle(name: str) -> float:
    low, high = PLAUSIBLE_RANGES[name]
    return round(0.5 * (low + high), 12)


#: Preset of every catalogue vehicle: the middle of the plausible ranges (ME 0.92, offset 500 W,
#: accessory 575 W) with the thesis's RF 0.94 and 5 mph cutoff; no regen power limit (unknown).
CATALOGUE_PRESET = PowertrainParams(
    marginal_efficiency=_middle("marginal_efficiency"),
    offset_w=_middle("offset_w"),
    accessory_w=_middle("accessory_w"),
    regen_fraction=PREFERRED_REGEN_FRACTION,
)

#: Columns the loader needs (the file has more, for traceability; see CATALOGUE.md).
REQUIRED_COLUMNS = (
    "vehicle_id",
    "make",
    "model",
    "model_year",
    "model_years",
    "aliases",
    "drive",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "city_mpge",
    "highway_mpge",
    "flags",
    "thesis_vehicle_id",
    "epa_name",
    "test_vehicle_id",
    "config",
    "source_file_year",
    "csv_rows",
)
_NUMBER_COLUMNS = (
    "model_year",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "city_mpge",
    "highway_mpge",
)
#: Drive labels used by the catalogue (EPA drive codes A, 4/P, F, R).
DRIVES = ("AWD", "4WD", "FWD", "RWD")


# ---- loading ---------------------------------------------------------------------------------------------------------


def load_catalogue(path: str | Path | None = None) -> tuple[dict, ...]:
    """The catalogue's rows, validated, as dicts (numbers as float, ``model_year`` as int).

    Parameters
    ----------
    path : str or Path, optional
        A catalogue CSV in the same layout; defaults to the shipped ``epa_catalogue.csv``.

    Raises
    ------
    AssetError
        If the file is missing, unreadable or corrupt (the message names the file and the row).
    """
    return _load(Path(path) if path is not None else CATALOGUE_FILE)


@lru_cache(maxsize=4)
def _load(path: Path) -> tuple[dict, ...]:
    raw = read_rows(path, "vehicle catalogue", required=REQUIRED_COLUMNS)
    rows, seen = [], set()
    for line, row in enumerate(raw, start=2):
        vid = (row.get("vehicle_id") or "").strip()
        if not vid or vid in seen:
            raise AssetError(f"vehicle catalogue {path} is corrupt: line {line} has an empty or repeated id {vid!r}")
        seen.add(vid)
        out = dict(row)
        for key in _NUMBER_COLUMNS:
            try:
                value = float(row[key])
            except (TypeError, ValueError):
                raise AssetError(
                    f"vehicle catalogue {path} is corrupt: line {line} ({vid}) column {key!r} is {row[key]!r}"
                ) from None
            if not math.isfinite(value):
                raise AssetError(f"vehicle catalogue {path} is corrupt: line {line} ({vid}) column {key!r} is {value}")
            out[key] = value
        out["model_year"] = int(out["model_year"])
        try:
            out["model_years"] = tuple(int(y) for y in (row["model_years"] or "").split(";") if y)
        except ValueError:
            raise AssetError(
                f"vehicle catalogue {path} is corrupt: line {line} ({vid}) column 'model_years' is {row['model_years']!r}"
            ) from None
        if out["model_year"] not in out["model_years"]:
            raise AssetError(
                f"vehicle catalogue {path} is corrupt: line {line} ({vid}) model_years "
                f"{row['model_years']!r} lacks its model_year {out['model_year']}"
            )
        out["aliases"] = tuple(a for a in (row["aliases"] or "").split(";") if a)
        for alias in out["aliases"]:
            if alias in seen:
                raise AssetError(
                    f"vehicle catalogue {path} is corrupt: line {line} ({vid}) has a repeated alias id {alias!r}"
                )
            seen.add(alias)
        out["flags"] = tuple(f for f in (row["flags"] or "").split(";") if f)
        out["line"] = line
        rows.append(out)
    return tuple(rows)


def catalogue_vehicles(charge_efficiency: float = DEFAULT_CHARGE_EFFICIENCY) -> tuple[Vehicle, ...]:
    """Every catalogue vehicle as a :class:`~willans_core.vehicles.Vehicle`, in file order.

    Parameters
    ----------
    charge_efficiency : float
        ``η_chrg`` (a fraction) for all of them, Eq. (3.22); the Test Car List has none, so the
        default is :data:`~willans_core.vehicles.DEFAULT_CHARGE_EFFICIENCY` (0.88).
    """
    return _vehicles(float(charge_efficiency), CATALOGUE_FILE)


@lru_cache(maxsize=8)
def _vehicles(charge_efficiency: float, path: Path) -> tuple[Vehicle, ...]:
    low, high = 0.5, 1.0  # the Vehicle's own check, made here so the message names the caller's value
    if not (math.isfinite(charge_efficiency) and low <= charge_efficiency <= high):
        raise ParameterError(f"charge_efficiency = {charge_efficiency!r} is out of range; allowed {low:g} to {high:g}")
    out = []
    for row in _load(path):
        try:
            out.append(_vehicle(row, charge_efficiency))
        except ParameterError as exc:
            raise AssetError(
                f"vehicle catalogue {path} is corrupt: line {row['line']} ({row['vehicle_id']}): {exc}"
            ) from None
    return tuple(out)


def _vehicle(row: dict, charge_efficiency: float) -> Vehicle:
    return Vehicle(
        vehicle_id=row["vehicle_id"],
        name=f"{row['model_year']} {row['make']} {row['model']}",
        make=row["make"],
        model=row["model"],
        model_year=row["model_year"],
        model_years=row["model_years"],
        drive=row["drive"],
        test_mass_kg=row["etw_lb"] * KG_PER_LB,
        a_lbf=row["target_a_lbf"],
        b_lbf_per_mph=row["target_b_lbf_per_mph"],
        c_lbf_per_mph2=row["target_c_lbf_per_mph2"],
        charge_efficiency=charge_efficiency,
        epa_mpge=(("udds", row["city_mpge"]), ("hwfet", row["highway_mpge"])),
        preset=CATALOGUE_PRESET,
        source=(
            f"EPA Test Car List MY{row['source_file_year']} {row['test_vehicle_id']} cfg {row['config']} "
            f"(csv rows {row['csv_rows']}); assets/vehicles/epa_catalogue.csv"
            + (
                f"; also listed for MY{', '.join(str(y) for y in row['model_years'] if y != row['model_year'])}"
                if len(row["model_years"]) > 1
                else ""
            )
        ),
    )


def catalogue_ids() -> list[str]:
    """Ids of the catalogue vehicles, in file order."""
    return [row["vehicle_id"] for row in load_catalogue()]


def catalogue_row(vehicle_id: str) -> dict:
    """The catalogue's row for an id (a copy): traceability columns, flags, thesis link."""
    index = _index()
    if vehicle_id not in index:
        raise _unknown(vehicle_id)
    return dict(load_catalogue()[index[vehicle_id]])


def catalogue_vehicle(vehicle_id: str, charge_efficiency: float = DEFAULT_CHARGE_EFFICIENCY) -> Vehicle:
    """One catalogue vehicle by id or alias id (the id of a carry-over listing of its test).

    Raises
    ------
    UnknownIdError
        If the id is not in the catalogue (the message suggests close ids and how to search).
    """
    index = _index()
    if vehicle_id not in index:
        raise _unknown(vehicle_id)
    return catalogue_vehicles(charge_efficiency)[index[vehicle_id]]


@lru_cache(maxsize=1)
def _index() -> dict[str, int]:
    """Id or alias id (a carry-over listing's own id) -> row position."""
    index = {}
    for i, row in enumerate(load_catalogue()):
        index[row["vehicle_id"]] = i
        for alias in row["aliases"]:
            index[alias] = i
    return index


def canonical_id(vehicle_id: str) -> str:
    """The row id for an id or an alias id (``epa-2012-nsx-klc221-0`` -> ``epa-2011-nsx-klc221-0``).

    Raises
    ------
    UnknownIdError
        If it is neither.
    """
    index = _index()
    if vehicle_id not in index:
        raise _unknown(vehicle_id)
    return load_catalogue()[index[vehicle_id]]["vehicle_id"]


def catalogue_aliases() -> dict[str, str]:
    """Alias id (a carry-over listing of a row's test) -> the row's id."""
    return {alias: row["vehicle_id"] for row in load_catalogue() for alias in row["aliases"]}


def _unknown(vehicle_id) -> UnknownIdError:
    close = difflib.get_close_matches(str(vehicle_id), list(_index()), n=3, cutoff=0.8)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    return UnknownIdError(
        f"unknown catalogue vehicle {vehicle_id!r}{hint}; find ids with "
        "`python -m willans_core vehicles --search TEXT` (or willans_core.search_vehicles)"
    )


def thesis_vehicle_ids_in_catalogue() -> dict[str, str]:
    """Thesis vehicle id -> id of the catalogue row with the same EPA test (all eight are in it)."""
    return {row["thesis_vehicle_id"]: row["vehicle_id"] for row in load_catalogue() if row["thesis_vehicle_id"]}


def catalogue_facets() -> dict[str, list]:
    """Values for the Fleet page's filters: ``years`` (every listed year, ascending), ``makes`` and ``drives`` (sorted)."""
    rows = load_catalogue()
    return {
        "years": sorted({y for r in rows for y in r["model_years"]}),
        "makes": sorted({r["make"] for r in rows}, key=str.casefold),
        "drives": [d for d in DRIVES if any(r["drive"] == d for r in rows)],
    }


#: Tests the catalogue leaves out (written by the build beside the catalogue), one row per test.
EXCLUDED_FILE = VEHICLES_DIR / "epa_excluded.csv"
#: Exclusion rule -> plain words, completing "not in the catalogue, because ..." (CATALOGUE.md "Exclusion rules").
EXCLUSION_RULES = {
    "not_bev": "it is a plug-in hybrid or range extender (rule 1)",
    "engine_in_test_group": "its EPA test group has an engine: a plug-in hybrid (rule 2)",
    "road_load_missing": "its road load is missing (rule 4)",
    "fe_missing": "EPA lists no CD UDDS and CD HWY pair for it (rule 5)",
    "fe_placeholder": "its fuel economy is a fill value (900 or more), not a result (rule 6)",
    "fe_label_values": "EPA printed its label (adjusted) MPGe where the unadjusted result belongs (rule 7)",
    "fe_mixed_units": "its City and Highway fuel economy are in different units (rule 8)",
    "fe_unverified": "its fuel economy looks like kWh/100 mi and fueleconomy.gov has no label of the model to check it (rule 9)",
    "fe_unit_unexplained": "its fuel economy is in a unit no known conversion explains (rule 10)",
    "fe_below_road_load": "its fuel economy leaves less energy than its road load dissipates: wrong data (rule 11)",
    "fe_implausibly_high": "its fuel economy is above 250 MPGe, a unit or entry error (rule 12)",
    "out_of_model_range": "it is outside the model's input ranges (rule 13)",
}


def excluded_tests(path: str | Path | None = None) -> tuple[dict, ...]:
    """The tests the catalogue excludes, with why.

    Each: ``vehicle_id``, ``make``, ``model``, ``model_years`` (ints), ``aliases``, ``rule``
    (a key of :data:`EXCLUSION_RULES`), ``reason`` (its words), ``detail`` (the values that broke
    the rule, may be empty), ``epa_name``.

    Raises
    ------
    AssetError
        If the file is missing, unreadable or names an unknown rule.
    """
    return _excluded(Path(path) if path is not None else EXCLUDED_FILE)


@lru_cache(maxsize=2)
def _excluded(path: Path) -> tuple[dict, ...]:
    raw = read_rows(path, "excluded-tests list", allow_empty=True)
    out = []
    for line, row in enumerate(raw, start=2):
        rule = row.get("rule") or ""
        if rule not in EXCLUSION_RULES:
            raise AssetError(f"excluded-tests list {path} is corrupt: line {line} has an unknown rule {rule!r}")
        try:
            years = tuple(int(y) for y in (row.get("model_years") or "").split(";") if y)
        except ValueError:
            raise AssetError(f"excluded-tests list {path} is corrupt: line {line} model_years") from None
        out.append(
            {
                **row,
                "model_years": years,
                "aliases": tuple(a for a in (row.get("aliases") or "").split(";") if a),
                "reason": EXCLUSION_RULES[rule],
                "detail": row.get("detail") or "",
            }
        )
    return tuple(out)


register_vehicle_source(
    VehicleSource(
        name="catalogue",
        owns=lambda vehicle_id: vehicle_id.startswith(CATALOGUE_ID_PREFIX),
        load=catalogue_vehicle,
        ids=catalogue_ids,
    )
)

__all__ = [
    "CATALOGUE_FILE",
    "CATALOGUE_PRESET",
    "DRIVES",
    "EXCLUDED_FILE",
    "EXCLUSION_RULES",
    "REQUIRED_COLUMNS",
    "canonical_id",
    "catalogue_aliases",
    "catalogue_facets",
    "catalogue_ids",
    "catalogue_row",
    "catalogue_vehicle",
    "catalogue_vehicles",
    "excluded_tests",
    "load_catalogue",
    "thesis_vehicle_ids_in_catalogue",
]
