"""Every battery-electric vehicle the EPA tested: the catalogue, search and fleet fits.

The catalogue ``assets/vehicles/epa_catalogue.csv`` holds the battery-electric rows of the
MY2011-2023 EPA Test Car Lists, one per tested configuration, with a stable id such as
``epa-2019-tsl-xd219-126944-0`` (``epa-<file year>-<manufacturer code>-<Test Vehicle ID>-<config>``).
It is built by ``tools/build_catalogue.py``; ``assets/vehicles/CATALOGUE.md`` gives the source and
every exclusion rule with its count.

The Test Car List gives road load, ETW and City/Highway fuel economy but no charging efficiency:
catalogue vehicles use :data:`~willans_core.vehicles.DEFAULT_CHARGE_EFFICIENCY` (0.88, inside the
85-92 % band of MODEL.md §4) unless the caller gives another. Their preset is
:data:`CATALOGUE_PRESET` (the middle of the plausible ranges, RF 0.94, 5 mph cutoff, no regen power
limit: the list gives no motor power). The eight thesis vehicles keep their own values and presets.

:func:`fleet_results` simulates the whole catalogue (or any list of vehicles) on UDDS and HWFET at
once, draws each vehicle's EPA net Willans line and auto-fits the four parameters with a
vectorised form of :func:`willans_core.fitting.autofit` (City + Highway, no locks).
"""

from __future__ import annotations

import csv
import difflib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .cycles import load_cycle
from .epa import battery_kw_cycle_avg
from .errors import AssetError, ParameterError, UnknownIdError
from .fitting import _ME_STEP, _RF_STEP, EXACT_TOLERANCE_PCT, PREFERRED_REGEN_FRACTION
from .netline import CITY_HIGHWAY, line_through
from .powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, PowertrainParams
from .simulation import cycle_sums, simulate_arrays, vehicle_arrays
from .units import KG_PER_LB, WH_PER_GALLON_EQUIVALENT
from .vehicles import DEFAULT_CHARGE_EFFICIENCY, VEHICLES_DIR, Vehicle, all_vehicles

CATALOGUE_FILE = VEHICLES_DIR / "epa_catalogue.csv"


def _middle(name: str) -> float:
    low, high = PLAUSIBLE_RANGES[name]
    return 0.5 * (low + high)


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
    "drive",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "city_mpge",
    "highway_mpge",
    "flags",
    "thesis_vehicle_id",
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
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            header = reader.fieldnames or []
            raw = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise AssetError(f"vehicle catalogue {path} cannot be read: {exc}") from exc
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise AssetError(f"vehicle catalogue {path} is corrupt: missing columns {', '.join(missing)}")
    if not raw:
        raise AssetError(f"vehicle catalogue {path} has no rows")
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
    """One catalogue vehicle by id.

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
    return {row["vehicle_id"]: i for i, row in enumerate(load_catalogue())}


def _unknown(vehicle_id) -> UnknownIdError:
    close = difflib.get_close_matches(str(vehicle_id), list(_index()), n=3, cutoff=0.8)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return UnknownIdError(
        f"unknown catalogue vehicle {vehicle_id!r}{hint} Find ids with "
        "`python -m willans_core vehicles --search TEXT` (or willans_core.catalogue.search_vehicles)"
    )


def thesis_vehicle_ids_in_catalogue() -> dict[str, str]:
    """Thesis vehicle id -> id of the catalogue row with the same EPA test (all eight are in it)."""
    return {row["thesis_vehicle_id"]: row["vehicle_id"] for row in load_catalogue() if row["thesis_vehicle_id"]}


def catalogue_facets() -> dict[str, list]:
    """Values for the Fleet page's filters: ``years`` (ascending), ``makes`` and ``drives`` (sorted)."""
    rows = load_catalogue()
    return {
        "years": sorted({r["model_year"] for r in rows}),
        "makes": sorted({r["make"] for r in rows}, key=str.casefold),
        "drives": [d for d in DRIVES if any(r["drive"] == d for r in rows)],
    }


# ---- search ----------------------------------------------------------------------------------------------------------


def search_vehicles(text: str, limit: int | None = 20) -> list[Vehicle]:
    """Thesis and catalogue vehicles whose id, name, make, model, year or drive match ``text``.

    Case-insensitive; every word of ``text`` must occur (in any order), so ``"model 3 2019"``
    and ``"xd219"`` both work. The thesis vehicles come first, then the catalogue in its order
    (make, model, year). An empty ``text`` matches every vehicle.

    Parameters
    ----------
    text : str
        What the user typed.
    limit : int or None
        Largest number of vehicles returned (None for all).
    """
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ParameterError(f"limit must be a positive whole number or None, got {limit!r}")
    words = str(text or "").casefold().split()
    found = []
    for vehicle, haystack in _haystacks():
        if all(w in haystack for w in words):
            found.append(vehicle)
            if limit is not None and len(found) >= limit:
                break
    return found


def search_rows(text: str, limit: int | None = 20) -> list[dict]:
    """:func:`search_vehicles` as JSON-ready rows (the search box's options).

    Keys: ``id``, ``name``, ``label`` (name, drive, ETW and id: unique, for a select box),
    ``source`` (``"thesis"`` or ``"catalogue"``), ``make``, ``model``, ``model_year``, ``drive``,
    ``test_mass_kg``, ``city_mpge``, ``highway_mpge``.
    """
    return [vehicle_row(v) for v in search_vehicles(text, limit)]


def vehicle_row(vehicle: Vehicle) -> dict:
    """One vehicle as a search row (see :func:`search_rows`)."""
    source = "catalogue" if vehicle.vehicle_id in _index() else "thesis"
    mass_lb = vehicle.test_mass_kg / KG_PER_LB
    return {
        "id": vehicle.vehicle_id,
        "name": vehicle.name,
        "label": f"{vehicle.name} · {vehicle.drive or '?'} · {mass_lb:.0f} lb · {vehicle.vehicle_id}",
        "source": source,
        "make": vehicle.make,
        "model": vehicle.model,
        "model_year": vehicle.model_year,
        "drive": vehicle.drive,
        "test_mass_kg": round(vehicle.test_mass_kg, 1),
        "city_mpge": vehicle.mpge("udds"),
        "highway_mpge": vehicle.mpge("hwfet"),
    }


@lru_cache(maxsize=1)
def _haystacks() -> tuple[tuple[Vehicle, str], ...]:
    out = []
    for v in all_vehicles():
        out.append((v, f"{v.vehicle_id} {v.name} {v.make} {v.model} {v.model_year} {v.drive}".casefold()))
    for v, row in zip(catalogue_vehicles(), load_catalogue(), strict=True):
        text = f"{v.vehicle_id} {v.name} {v.drive} {row['test_vehicle_id']} {row.get('epa_make', '')} "
        out.append((v, (text + row.get("epa_model", "")).casefold()))
    return tuple(out)


# ---- filters ---------------------------------------------------------------------------------------------------------


def _as_list(value) -> list | None:
    if value is None:
        return None
    if isinstance(value, (str, int, np.integer)):
        return [value]
    if isinstance(value, Iterable):
        return list(value)
    return [value]


def filter_vehicles(vehicles: Sequence[Vehicle], *, year=None, make=None, drive=None) -> list[Vehicle]:
    """Keep the vehicles matching every filter given.

    Each filter is one value or several (any of them matches). ``year`` is a model year;
    ``make`` matches case-insensitively, as the whole make or part of it (``"mercedes"``);
    ``drive`` is one of AWD, 4WD, FWD, RWD (any case).

    Raises
    ------
    UnknownIdError
        If a value matches none of the vehicles (the message lists the values there are).
    """
    vehicles = list(vehicles)
    years = _as_list(year)
    if years is not None:
        have = sorted({v.model_year for v in vehicles})
        wanted = set()
        for y in years:
            try:
                y_int = int(y)
            except (TypeError, ValueError):
                raise ParameterError(f"year {y!r} is not a whole number; years here: {_span(have)}") from None
            if y_int != y and not isinstance(y, str):
                raise ParameterError(f"year {y!r} is not a whole number; years here: {_span(have)}")
            if y_int not in have:
                raise UnknownIdError(f"no vehicle of model year {y_int}; years here: {_span(have)}")
            wanted.add(y_int)
        vehicles = [v for v in vehicles if v.model_year in wanted]
    makes = _as_list(make)
    if makes is not None:
        have = sorted({v.make for v in vehicles}, key=str.casefold)
        keep = set()
        for m in makes:
            needle = str(m).strip().casefold()
            exact = {h for h in have if h.casefold() == needle}
            hits = exact or {h for h in have if needle and needle in h.casefold()}
            if not hits:
                raise UnknownIdError(f"no vehicle of make {m!r}; makes here: {', '.join(have)}")
            keep |= hits
        vehicles = [v for v in vehicles if v.make in keep]
    drives = _as_list(drive)
    if drives is not None:
        wanted = set()
        for d in drives:
            label = str(d).strip().upper()
            if label not in DRIVES:
                raise UnknownIdError(f"unknown drive {d!r}; allowed: {', '.join(DRIVES)}")
            wanted.add(label)
        vehicles = [v for v in vehicles if v.drive.upper() in wanted]
    return vehicles


def _span(years: list[int]) -> str:
    return f"{years[0]}-{years[-1]}" if years else "none"


# ---- fleet results ---------------------------------------------------------------------------------------------------

#: Keys of :meth:`FleetResults.rows` (and of :meth:`FleetResults.columns`), in order.
FLEET_COLUMNS = (
    "vehicle_id",
    "name",
    "make",
    "model",
    "model_year",
    "drive",
    "test_mass_kg",
    "charge_efficiency",
    "city_mpge",
    "highway_mpge",
    "city_dc_wh_per_mi",
    "highway_dc_wh_per_mi",
    "city_tractive_kw",
    "highway_tractive_kw",
    "city_battery_kw",
    "highway_battery_kw",
    "marginal_efficiency_net",
    "offset_net_kw",
    "fit_marginal_efficiency",
    "fit_offset_w",
    "fit_accessory_w",
    "fit_regen_fraction",
    "fit_residual_city_pct",
    "fit_residual_highway_pct",
    "fit_exact",
    "fit_plausible",
    "fit_status",
)


@dataclass(frozen=True, kw_only=True)
class FleetResults:
    """EPA net lines and auto-fits of many vehicles; arrays along axis 0 follow ``vehicles``.

    Per-cycle arrays have shape (S, 2): column 0 City (UDDS), column 1 Highway (HWFET).
    Powers are cycle averages [kW] (Eq. 3.24-3.25): ``tractive_kw`` the model's net tractive
    power, ``battery_kw`` EPA's (from MPGe and the charging efficiency). ``residual_pct`` is the
    fitted model's net battery energy minus EPA's, over EPA's, per cycle [%], from a simulation
    with the fitted parameters.
    """

    vehicles: tuple[Vehicle, ...]
    cycles: tuple[str, ...]
    tractive_kw: np.ndarray
    battery_kw: np.ndarray
    dc_wh_per_mi: np.ndarray
    marginal_efficiency_net: np.ndarray
    offset_net_kw: np.ndarray
    marginal_efficiency: np.ndarray
    offset_w: np.ndarray
    accessory_w: np.ndarray
    regen_fraction: np.ndarray
    residual_pct: np.ndarray
    exact: np.ndarray
    plausible: np.ndarray

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    def __len__(self) -> int:
        return len(self.vehicles)

    @property
    def vehicle_ids(self) -> list[str]:
        """Ids, in order."""
        return [v.vehicle_id for v in self.vehicles]

    @property
    def status(self) -> list[str]:
        """Per vehicle: ``"plausible exact fit"``, ``"exact fit outside plausible ranges"`` or ``"no exact fit"``."""
        return [
            "plausible exact fit" if e and p else "exact fit outside plausible ranges" if e else "no exact fit"
            for e, p in zip(self.exact.tolist(), self.plausible.tolist(), strict=True)
        ]

    def counts(self) -> dict:
        """``vehicles``, ``plausible_exact`` (exact and plausible) and ``without_plausible_exact``."""
        good = int(np.count_nonzero(self.exact & self.plausible))
        return {"vehicles": len(self), "plausible_exact": good, "without_plausible_exact": len(self) - good}

    def fit_params(self, vehicle: int | str) -> PowertrainParams:
        """The fitted parameters of one vehicle (by position or id), cutoff and regen limit from its preset."""
        i = vehicle if isinstance(vehicle, int) else self.vehicle_ids.index(vehicle)
        return replace(
            self.vehicles[i].preset,
            marginal_efficiency=float(self.marginal_efficiency[i]),
            offset_w=float(self.offset_w[i]),
            accessory_w=float(self.accessory_w[i]),
            regen_fraction=float(self.regen_fraction[i]),
        )

    def columns(self) -> dict[str, list]:
        """Column name -> list of values (:data:`FLEET_COLUMNS`), e.g. for ``pandas.DataFrame``."""
        v = self.vehicles
        return {
            "vehicle_id": [x.vehicle_id for x in v],
            "name": [x.name for x in v],
            "make": [x.make for x in v],
            "model": [x.model for x in v],
            "model_year": [x.model_year for x in v],
            "drive": [x.drive for x in v],
            "test_mass_kg": [x.test_mass_kg for x in v],
            "charge_efficiency": [x.charge_efficiency for x in v],
            "city_mpge": [x.mpge("udds") for x in v],
            "highway_mpge": [x.mpge("hwfet") for x in v],
            "city_dc_wh_per_mi": self.dc_wh_per_mi[:, 0].tolist(),
            "highway_dc_wh_per_mi": self.dc_wh_per_mi[:, 1].tolist(),
            "city_tractive_kw": self.tractive_kw[:, 0].tolist(),
            "highway_tractive_kw": self.tractive_kw[:, 1].tolist(),
            "city_battery_kw": self.battery_kw[:, 0].tolist(),
            "highway_battery_kw": self.battery_kw[:, 1].tolist(),
            "marginal_efficiency_net": self.marginal_efficiency_net.tolist(),
            "offset_net_kw": self.offset_net_kw.tolist(),
            "fit_marginal_efficiency": self.marginal_efficiency.tolist(),
            "fit_offset_w": self.offset_w.tolist(),
            "fit_accessory_w": self.accessory_w.tolist(),
            "fit_regen_fraction": self.regen_fraction.tolist(),
            "fit_residual_city_pct": self.residual_pct[:, 0].tolist(),
            "fit_residual_highway_pct": self.residual_pct[:, 1].tolist(),
            "fit_exact": self.exact.tolist(),
            "fit_plausible": self.plausible.tolist(),
            "fit_status": self.status,
        }

    def rows(self) -> list[dict]:
        """One JSON-ready dict per vehicle, keys :data:`FLEET_COLUMNS`."""
        cols = self.columns()
        return [{k: cols[k][i] for k in FLEET_COLUMNS} for i in range(len(self))]


def fleet_results(
    vehicles: Sequence[Vehicle] | None = None,
    *,
    year=None,
    make=None,
    drive=None,
    charge_efficiency: float | None = None,
) -> FleetResults:
    """Simulate, draw the EPA net line and auto-fit many vehicles at once (City + Highway).

    Parameters
    ----------
    vehicles : sequence of Vehicle, optional
        Defaults to the whole catalogue. Each needs EPA MPGe on ``udds`` and ``hwfet``.
    year, make, drive : optional
        Filters (one value or several), see :func:`filter_vehicles`.
    charge_efficiency : float, optional
        If given, replaces every vehicle's charging efficiency (a fraction), Eq. (3.22).

    Returns
    -------
    FleetResults
        Vehicles along axis 0. The fit follows :func:`willans_core.fitting.autofit`'s rule and
        grid (see :func:`batch_autofit`); for a vehicle whose preset has a regen power limit the
        limit is applied exactly.
    """
    if vehicles is None:
        vehicles = catalogue_vehicles() if charge_efficiency is None else catalogue_vehicles(charge_efficiency)
    elif charge_efficiency is not None:
        vehicles = [replace(v, charge_efficiency=float(charge_efficiency)) for v in vehicles]
    vehicles = tuple(filter_vehicles(vehicles, year=year, make=make, drive=drive))
    for v in vehicles:
        for cycle_id in CITY_HIGHWAY:
            if v.mpge(cycle_id) is None:
                raise UnknownIdError(f"{v.name} has no measured EPA energy on cycle {cycle_id!r}")
    cycles = [load_cycle(c) for c in CITY_HIGHWAY]
    n = len(vehicles)
    if n == 0:
        empty2, empty1 = np.empty((0, 2)), np.empty(0)
        return FleetResults(
            vehicles=(),
            cycles=CITY_HIGHWAY,
            tractive_kw=empty2,
            battery_kw=empty2.copy(),
            dc_wh_per_mi=empty2.copy(),
            marginal_efficiency_net=empty1,
            offset_net_kw=empty1.copy(),
            marginal_efficiency=empty1.copy(),
            offset_w=empty1.copy(),
            accessory_w=empty1.copy(),
            regen_fraction=empty1.copy(),
            residual_pct=empty2.copy(),
            exact=np.zeros(0, dtype=bool),
            plausible=np.zeros(0, dtype=bool),
        )
    arrays = vehicle_arrays(vehicles)
    eta = np.array([v.charge_efficiency for v in vehicles])
    mpge = np.array([[v.mpge(c) for c in CITY_HIGHWAY] for v in vehicles])
    dc_wh_per_mi = WH_PER_GALLON_EQUIVALENT / mpge * eta[:, None]  # Eq. (3.21)-(3.22)
    battery_kw = np.stack([battery_kw_cycle_avg(dc_wh_per_mi[:, k], c) for k, c in enumerate(cycles)], axis=1)
    target_j = battery_kw * 1000.0 * np.array([c.duration_s for c in cycles])

    presets = [v.preset for v in vehicles]
    cutoff = np.array([p.cutoff_mps for p in presets])
    max_regen = np.array([p.max_regen_w for p in presets])
    fit = batch_autofit(arrays, cutoff, max_regen, target_j, cycles)

    # Simulate with the presets (EPA net line: model tractive power) and with the fitted parameters.
    fitted = {
        "marginal_efficiency": fit["marginal_efficiency"],
        "offset_w": fit["offset_w"],
        "accessory_w": fit["accessory_w"],
        "regen_fraction": fit["regen_fraction"],
        "cutoff_mps": cutoff,
        "max_regen_w": max_regen,
    }
    energies = [simulate_arrays(c, **arrays, **fitted) for c in cycles]
    tractive_kw = np.stack([e.tractive_kw_cycle_avg for e in energies], axis=1)
    model_j = np.stack([e.battery_net_j for e in energies], axis=1)
    slope, offset_net = line_through(tractive_kw, battery_kw)
    return FleetResults(
        vehicles=vehicles,
        cycles=CITY_HIGHWAY,
        tractive_kw=tractive_kw,
        battery_kw=battery_kw,
        dc_wh_per_mi=dc_wh_per_mi,
        marginal_efficiency_net=1.0 / slope,
        offset_net_kw=offset_net,
        marginal_efficiency=fit["marginal_efficiency"],
        offset_w=fit["offset_w"],
        accessory_w=fit["accessory_w"],
        regen_fraction=fit["regen_fraction"],
        residual_pct=(model_j - target_j) / target_j * 100.0,
        exact=fit["exact"],
        plausible=fit["plausible"],
    )


# ---- the vectorised auto-fit -----------------------------------------------------------------------------------------

_FIT_NAMES = ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction")
#: Vehicles per block of the grid search (keeps the (block, ME, RF) arrays in cache).
_BLOCK = 24


class _Batch:
    """City and Highway sums of S vehicles: what the fit needs, cycles as the last axis (2)."""

    def __init__(self, arrays: dict, cutoff_mps: np.ndarray, max_regen_w: np.ndarray, target_j: np.ndarray, cycles):
        n = len(target_j)
        self.target_j = target_j
        self.moving_s = np.array([c.duration_s - c.idle_s for c in cycles])
        self.duration_s = np.array([c.duration_s for c in cycles])
        self.propel_j = np.empty((n, 2))
        self.regen_total_j = np.empty((n, 2))
        self.max_regen_w = np.asarray(max_regen_w, dtype=float)
        self.limited = np.flatnonzero(np.isfinite(self.max_regen_w))
        # Sorted regen-active braking steps, only for vehicles with a regen power limit.
        self.sorted = {}
        for cut in np.unique(cutoff_mps):
            rows = np.flatnonzero(cutoff_mps == cut)
            sub = {k: np.asarray(v)[rows] for k, v in arrays.items()}
            for k, cycle in enumerate(cycles):
                sums = cycle_sums(cycle, cutoff_mps=float(cut), **sub)
                self.propel_j[rows, k] = sums.tractive_propel_j
                self.regen_total_j[rows, k] = sums.regen_active_brake_j
                lim = np.isfinite(self.max_regen_w[rows])
                for j, row in zip(np.flatnonzero(lim), rows[lim], strict=True):
                    self.sorted[(row, k)] = (sums.regen_power_w[j], sums.regen_cum_pw[j], sums.regen_cum_w[j])

    def regen_j(self, rows: np.ndarray, rf: np.ndarray) -> np.ndarray:
        """``E_regen`` [J] for vehicles ``rows`` and RF values ``rf`` (len(rows), B): shape (len(rows), B, 2)."""
        out = rf[..., None] * self.regen_total_j[rows][:, None, :]
        for j in np.flatnonzero(np.isfinite(self.max_regen_w[rows])).tolist():
            row = int(rows[j])
            pmax = self.max_regen_w[row]
            r = rf[j]
            with np.errstate(divide="ignore"):
                threshold = np.where(r > 0, -pmax / np.where(r > 0, r, 1.0), -np.inf)
            for k in range(2):
                p, cum_pw, cum_w = self.sorted[(row, k)]
                idx = np.searchsorted(p, threshold, side="right")
                out[j, :, k] = r * (self.regen_total_j[row, k] - cum_pw[idx]) - pmax * cum_w[idx]
        return out


def _pick(batch: _Batch, rows: np.ndarray, me: np.ndarray, rf: np.ndarray, boxes: dict, tolerance_pct: float):
    """Vectorised :func:`willans_core.fitting._pick` for vehicles ``rows`` on grids me (R, A), rf (R, B)."""
    y = batch.target_j[rows][:, None, None, :]  # (R,1,1,2)
    regen = batch.regen_j(rows, rf)[:, None, :, :]  # (R,1,B,2)
    m = me[:, :, None, None]  # (R,A,1,1)
    nonlinear = batch.propel_j[rows][:, None, None, :] / m + m * regen  # (R,A,B,2)
    b = 1.0 - nonlinear / y  # target minus nonlinear part, relative (weights 1/target)
    c1 = batch.moving_s / batch.target_j[rows]  # (R,2)
    c2 = batch.duration_s / batch.target_j[rows]
    m11 = (c1 * c1).sum(-1)[:, None, None]
    m12 = (c1 * c2).sum(-1)[:, None, None]
    m22 = (c2 * c2).sum(-1)[:, None, None]
    b0, b1 = b[..., 0], b[..., 1]
    c1_0, c1_1 = (c1[:, k][:, None, None] for k in (0, 1))
    c2_0, c2_1 = (c2[:, k][:, None, None] for k in (0, 1))
    rhs1 = b0 * c1_0 + b1 * c1_1
    rhs2 = b0 * c2_0 + b1 * c2_1
    det = m11 * m22 - m12 * m12
    lo_o, hi_o = boxes["offset_w"]
    lo_a, hi_a = boxes["accessory_w"]
    shape = rhs1.shape
    candidates = [((m22 * rhs1 - m12 * rhs2) / det, (m11 * rhs2 - m12 * rhs1) / det)]  # the exact 2×2 solve
    for edge in (lo_o, hi_o):
        candidates.append((np.full(shape, edge), np.clip((rhs2 - edge * m12) / m22, lo_a, hi_a)))
    for edge in (lo_a, hi_a):
        candidates.append((np.clip((rhs1 - edge * m12) / m11, lo_o, hi_o), np.full(shape, edge)))
    best_off = np.full(shape, np.nan)
    best_acc = np.full(shape, np.nan)
    best_err = np.full(shape, np.inf)
    for off, acc in candidates:
        feasible = (off >= lo_o - 1e-9) & (off <= hi_o + 1e-9) & (acc >= lo_a - 1e-9) & (acc <= hi_a + 1e-9)
        r0 = b0 - off * c1_0 - acc * c2_0
        r1 = b1 - off * c1_1 - acc * c2_1
        err = np.where(feasible, r0 * r0 + r1 * r1, np.inf)
        better = err < best_err
        best_err = np.where(better, err, best_err)
        best_off = np.where(better, off, best_off)
        best_acc = np.where(better, acc, best_acc)
    off = np.clip(best_off, lo_o, hi_o)
    acc = np.clip(best_acc, lo_a, hi_a)
    res0 = -(b0 - off * c1_0 - acc * c2_0) * 100.0  # model minus EPA, over EPA [%]
    res1 = -(b1 - off * c1_1 - acc * c2_1) * 100.0
    worst = np.maximum(np.abs(res0), np.abs(res1))
    rms = np.sqrt(0.5 * (res0 * res0 + res1 * res1))
    exact = worst < tolerance_pct
    me_g = np.broadcast_to(me[:, :, None], shape)
    rf_g = np.broadcast_to(rf[:, None, :], shape)
    norm = {}
    for name, value in (("marginal_efficiency", me_g), ("offset_w", off), ("accessory_w", acc), ("regen_fraction", rf_g)):
        lo, hi = PLAUSIBLE_RANGES[name]
        norm[name] = (value - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
    centre = norm["marginal_efficiency"] ** 2 + norm["offset_w"] ** 2 + norm["accessory_w"] ** 2
    violation = sum(np.maximum(np.abs(x) - 1.0, 0.0) ** 2 for x in norm.values())
    flat = (len(rows), -1)
    exact_f, centre_f, rms_f = exact.reshape(flat), centre.reshape(flat), rms.reshape(flat)
    least = np.where(exact_f, violation.reshape(flat), np.inf)
    keep = least <= least.min(axis=1, keepdims=True) + 1e-12
    gap = np.where(keep, np.abs(rf_g.reshape(flat) - PREFERRED_REGEN_FRACTION), np.inf)
    rf_best = gap <= gap.min(axis=1, keepdims=True) + 1e-12
    score_exact = np.where(rf_best, centre_f, np.inf)
    near = rms_f <= rms_f.min(axis=1, keepdims=True) * (1 + 1e-9) + 1e-12
    score_ls = np.where(near, centre_f, np.inf)
    score = np.where(exact_f.any(axis=1, keepdims=True), score_exact, score_ls)
    i = np.argmin(score, axis=1)
    pick = np.arange(len(rows))
    return {
        "marginal_efficiency": me_g.reshape(flat)[pick, i],
        "offset_w": off.reshape(flat)[pick, i],
        "accessory_w": acc.reshape(flat)[pick, i],
        "regen_fraction": rf_g.reshape(flat)[pick, i],
        "worst_pct": worst.reshape(flat)[pick, i],
        "rms_pct": rms_f[pick, i],
    }


def _grid(box: tuple[float, float], step: float) -> np.ndarray:
    low, high = box
    return np.linspace(low, high, int(round((high - low) / step)) + 1)


def _search(batch: _Batch, rows: np.ndarray, boxes: dict, coarse: int = 1) -> dict:
    """Vectorised :func:`willans_core.fitting._search`: a grid, then five zooms (vehicles in blocks)."""
    out = {k: np.empty(len(rows)) for k in (*_FIT_NAMES, "worst_pct", "rms_pct")}
    me0 = _grid(boxes["marginal_efficiency"], _ME_STEP * coarse)
    rf0 = _grid(boxes["regen_fraction"], _RF_STEP * coarse)
    for start in range(0, len(rows), _BLOCK):
        block = rows[start : start + _BLOCK]
        n = len(block)
        found = _pick(
            batch, block, np.tile(me0, (n, 1)), np.tile(rf0, (n, 1)), boxes, EXACT_TOLERANCE_PCT
        )
        steps = {"marginal_efficiency": _ME_STEP * coarse, "regen_fraction": _RF_STEP * coarse}
        done = found["worst_pct"] < 1e-8
        t = np.linspace(0.0, 1.0, 21)
        for k in range(1, 6):
            if done.all():
                break
            grids = {}
            for name in steps:
                lo, hi = boxes[name]
                a = np.maximum(lo, found[name] - 2 * steps[name])
                z = np.minimum(hi, found[name] + 2 * steps[name])
                grids[name] = a[:, None] + (z - a)[:, None] * t
                steps[name] /= 5.0
            todo = np.flatnonzero(~done)
            new = _pick(
                batch,
                block[todo],
                grids["marginal_efficiency"][todo],
                grids["regen_fraction"][todo],
                boxes,
                EXACT_TOLERANCE_PCT * 10.0 ** (-2 * k),
            )
            for key in found:
                found[key][todo] = new[key]
            done = found["worst_pct"] < 1e-8
        for key in out:
            out[key][start : start + n] = found[key]
    return out


def batch_autofit(arrays: dict, cutoff_mps, max_regen_w, target_j: np.ndarray, cycles) -> dict:
    """Auto-fit ME, offset, accessory and RF of S vehicles to two EPA points at once.

    The same rule and grids as :func:`willans_core.fitting.autofit` with two cycles and no locks:
    a (ME, RF) grid over the plausible ranges (steps 0.0005 and 0.005), at each point the
    (offset, accessory) of the 2×2 solve, bounded to the plausible box; among exact fits the RF
    closest to 0.94, then the fit closest to the middle of the plausible ranges; five zooms
    around the pick. Vehicles without a plausible exact fit are searched again within the hard
    limits (a 4× coarser grid), keeping the fit with the least violation of the plausible ranges
    among exact ones, else the smallest residual.

    Parameters
    ----------
    arrays : dict
        ``mass_kg``, ``a_n``, ``b_n_per_mps``, ``c_n_per_mps2`` of shape (S,), as from
        :func:`~willans_core.simulation.vehicle_arrays`.
    cutoff_mps, max_regen_w : array_like, shape (S,)
        From each vehicle's preset (a finite ``max_regen_w`` is applied exactly).
    target_j : ndarray, shape (S, 2)
        EPA net battery energy per cycle [J].
    cycles : sequence of two Cycle

    Returns
    -------
    dict
        ``marginal_efficiency``, ``offset_w``, ``accessory_w``, ``regen_fraction`` (S,),
        ``worst_pct`` (largest |residual| [%]), ``exact`` and ``plausible`` (bool, S).
    """
    target_j = np.asarray(target_j, dtype=float)
    n = len(target_j)
    batch = _Batch(arrays, np.asarray(cutoff_mps, dtype=float), max_regen_w, target_j, cycles)
    rows = np.arange(n)
    plausible_boxes = dict(PLAUSIBLE_RANGES)
    found = _search(batch, rows, plausible_boxes)
    exact = found["worst_pct"] < EXACT_TOLERANCE_PCT
    redo = np.flatnonzero(~exact)
    if redo.size:
        hard = {name: HARD_LIMITS[name] for name in _FIT_NAMES}
        wide = _search(batch, redo, hard, coarse=4)
        better = wide["rms_pct"] < found["rms_pct"][redo] - 1e-9
        take = redo[better]
        for key in found:
            found[key][take] = wide[key][better]
        exact = found["worst_pct"] < EXACT_TOLERANCE_PCT
    plausible = np.ones(n, dtype=bool)
    for name in _FIT_NAMES:
        lo, hi = PLAUSIBLE_RANGES[name]
        plausible &= (found[name] >= lo - 1e-9) & (found[name] <= hi + 1e-9)
    return {**{k: found[k] for k in _FIT_NAMES}, "worst_pct": found["worst_pct"], "exact": exact, "plausible": plausible}


__all__ = [
    "CATALOGUE_FILE",
    "CATALOGUE_PRESET",
    "DRIVES",
    "FLEET_COLUMNS",
    "FleetResults",
    "batch_autofit",
    "catalogue_facets",
    "catalogue_ids",
    "catalogue_row",
    "catalogue_vehicle",
    "catalogue_vehicles",
    "filter_vehicles",
    "fleet_results",
    "load_catalogue",
    "search_rows",
    "search_vehicles",
    "thesis_vehicle_ids_in_catalogue",
    "vehicle_row",
]
