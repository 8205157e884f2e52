"""Every battery-electric vehicle the EPA tested: the catalogue, search and fleet fits.

The catalogue ``assets/vehicles/epa_catalogue.csv`` holds the battery-electric rows of the
MY2011-2023 EPA Test Car Lists, one per tested configuration, with a stable id such as
``epa-2019-tsl-xd219-126944-0`` (``epa-<file year>-<manufacturer code>-<Test Vehicle ID>-<config>``).
It is built by ``tools/build_catalogue.py``; ``assets/vehicles/CATALOGUE.md`` gives the source and
every exclusion rule with its count.

The Test Car List gives road load, ETW and City/Highway fuel economy but no charging efficiency:
catalogue vehicles use :data:`~willans_core.vehicles.DEFAULT_CHARGE_EFFICIENCY` (0.88, inside the
85-92 % band of docs/METHOD.md §4) unless the caller gives another. Their preset is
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
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .cycles import load_cycle
from .epa import battery_kw_cycle_avg
from .errors import AssetError, ParameterError, UnknownIdError
from .fitting import EXACT_TOLERANCE_PCT, ME_STEP, PREFERRED_REGEN_FRACTION, RF_STEP
from .netline import CITY_HIGHWAY, line_through
from .powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, PowertrainParams
from .simulation import cycle_sums, simulate_arrays, vehicle_arrays
from .units import KG_PER_LB, WH_PER_GALLON_EQUIVALENT
from .vehicles import DEFAULT_CHARGE_EFFICIENCY, VEHICLES_DIR, Vehicle, all_vehicles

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
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    return UnknownIdError(
        f"unknown catalogue vehicle {vehicle_id!r}{hint}; find ids with "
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

    Case-insensitive. ``text`` is split into words at spaces and punctuation; every word must
    begin a word of the vehicle's text (a one- or two-digit number must equal one), or, from
    three characters on, occur anywhere in it. So ``"model 3 2019"``, ``"mach-e"``, ``"xd219"``
    and ``"aycan"`` all work, while ``"3"`` does not match every 2013 vehicle. The thesis vehicles come first, then the catalogue in its
    order (make, model, year). An empty ``text`` matches every vehicle.

    Parameters
    ----------
    text : str
        What the user typed.
    limit : int or None
        Largest number of vehicles returned (None for all).
    """
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ParameterError(f"limit must be a positive whole number or None, got {limit!r}")
    query = _words(str(text or ""))
    found = []
    for vehicle, words, joined in _haystacks():
        if all(_matches(q, words, joined) for q in query):
            found.append(vehicle)
            if limit is not None and len(found) >= limit:
                break
    return found


def _matches(word: str, words: tuple[str, ...], joined: str) -> bool:
    if len(word) >= 3 and word in joined:
        return True
    if word.isdigit():  # "3" is Model 3, not every id or year holding a 3
        return word in words
    return any(w.startswith(word) for w in words)


def _words(text: str) -> tuple[str, ...]:
    return tuple(re.findall(r"[0-9a-z]+", text.casefold()))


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
def _haystacks() -> tuple[tuple[Vehicle, tuple[str, ...], str], ...]:
    texts = [(v, f"{v.vehicle_id} {v.name} {v.make} {v.model} {v.model_year} {v.drive}") for v in all_vehicles()]
    for v, row in zip(catalogue_vehicles(), load_catalogue(), strict=True):
        extra = f"{row['test_vehicle_id']} {row.get('epa_make', '')} {row.get('epa_model', '')}"
        texts.append((v, f"{v.vehicle_id} {v.name} {v.drive} {extra}"))
    return tuple((v, _words(text), " ".join(_words(text))) for v, text in texts)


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
    """Keep the vehicles matching every filter given (in their order).

    Each filter is one value or several (any of them matches). ``year`` is a model year;
    ``make`` matches case-insensitively, as the whole make or part of it (``"mercedes"``);
    ``drive`` is one of AWD, 4WD, FWD, RWD (any case). Each value is checked against all of
    ``vehicles``, so valid filters whose combination matches nothing give an empty list.

    Raises
    ------
    UnknownIdError
        If a value matches none of the vehicles (the message lists the values there are).
    ParameterError
        If a year is not a whole number.
    """
    vehicles = list(vehicles)
    keep = [True] * len(vehicles)
    years = _as_list(year)
    if years is not None:
        have = sorted({v.model_year for v in vehicles})
        wanted: set[int] = set()
        for y in years:
            try:
                y_int = int(y)
            except (TypeError, ValueError):
                raise ParameterError(f"year {y!r} is not a whole number; years here: {_span(have)}") from None
            if not isinstance(y, str) and y_int != y:
                raise ParameterError(f"year {y!r} is not a whole number; years here: {_span(have)}")
            if y_int not in have:
                raise UnknownIdError(f"no vehicle of model year {y_int}; years here: {_span(have)}")
            wanted.add(y_int)
        keep = [k and v.model_year in wanted for k, v in zip(keep, vehicles, strict=True)]
    makes = _as_list(make)
    if makes is not None:
        have_makes = sorted({v.make for v in vehicles}, key=str.casefold)
        wanted_makes: set[str] = set()
        for m in makes:
            needle = str(m).strip().casefold()
            exact = {h for h in have_makes if h.casefold() == needle}
            hits = exact or {h for h in have_makes if needle and needle in h.casefold()}
            if not hits:
                raise UnknownIdError(f"no vehicle of make {m!r}; makes here: {', '.join(have_makes)}")
            wanted_makes |= hits
        keep = [k and v.make in wanted_makes for k, v in zip(keep, vehicles, strict=True)]
    drives = _as_list(drive)
    if drives is not None:
        wanted_drives: set[str] = set()
        for d in drives:
            label = str(d).strip().upper()
            if label not in DRIVES:
                raise UnknownIdError(f"unknown drive {d!r}; allowed: {', '.join(DRIVES)}")
            wanted_drives.add(label)
        keep = [k and v.drive.upper() in wanted_drives for k, v in zip(keep, vehicles, strict=True)]
    return [v for k, v in zip(keep, vehicles, strict=True) if k]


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


@dataclass(frozen=True, kw_only=True, eq=False)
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


#: Grid points per block of vehicles in :func:`_pick` (keeps the (block, ME, RF) arrays in cache).
_BLOCK_POINTS = 120_000


def _pick(
    batch: _Batch,
    rows: np.ndarray,
    me: np.ndarray,
    rf: np.ndarray,
    boxes: dict,
    tolerance_pct: float,
    *,
    plausible_box: bool,
) -> dict:
    """Vectorised :func:`willans_core.fitting._pick` for vehicles ``rows`` on grids me (R, A), rf (R, B).

    At every grid point the exact (offset, accessory) comes from the 2×2 solve, in closed form.
    The residual of the bounded fit is zero where that solution lies in the box; elsewhere it is
    bounded below by ``λ_min(M)·d²`` and above by the residual of the clipped solution (``M`` the
    normal matrix of the relative residuals, ``d`` the distance to the box), so the bounded
    least-squares fit (the same candidates as ``fitting._solve_linear``) is computed only where
    those bounds leave the answer open: near the box for the exact-fit test, and near the
    smallest residual for vehicles with no exact fit. Vehicles are processed in blocks.
    """
    per_block = max(1, _BLOCK_POINTS // (me.shape[1] * rf.shape[1]))
    parts = [
        _pick_block(
            batch,
            rows[i : i + per_block],
            me[i : i + per_block],
            rf[i : i + per_block],
            boxes,
            tolerance_pct,
            plausible_box,
        )
        for i in range(0, len(rows), per_block)
    ]
    return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}


def _normalised(name: str, value):
    lo, hi = PLAUSIBLE_RANGES[name]
    return (value - 0.5 * (lo + hi)) / (0.5 * (hi - lo))


def _pick_block(batch, rows, me, rf, boxes, tolerance_pct, plausible_box) -> dict:
    n_rows = len(rows)
    y = batch.target_j[rows]  # (R,2)
    p = batch.propel_j[rows]
    regen = batch.regen_j(rows, rf)  # (R,B,2)
    t, d = batch.moving_s, batch.duration_s
    det = t[0] * d[1] - t[1] * d[0]
    # N_k = P_k/ME + ME·E_regen,k; offset* = ((Y0-N0)·D1 - (Y1-N1)·D0)/det, accessory* = (T0·(Y1-N1) - T1·(Y0-N0))/det
    inv_me = 1.0 / me
    k_o = (y[:, 0] * d[1] - y[:, 1] * d[0]) / det
    b_o = -(p[:, 0] * d[1] - p[:, 1] * d[0]) / det
    q_o = -(regen[..., 0] * d[1] - regen[..., 1] * d[0]) / det
    k_a = (t[0] * y[:, 1] - t[1] * y[:, 0]) / det
    b_a = -(t[0] * p[:, 1] - t[1] * p[:, 0]) / det
    q_a = -(t[0] * regen[..., 1] - t[1] * regen[..., 0]) / det
    o = (k_o[:, None] + b_o[:, None] * inv_me)[:, :, None] + me[:, :, None] * q_o[:, None, :]  # (R,A,B)
    a = (k_a[:, None] + b_a[:, None] * inv_me)[:, :, None] + me[:, :, None] * q_a[:, None, :]
    c1, c2 = t / y, d / y  # relative-residual columns of offset and accessory, (R,2)
    m11 = (c1 * c1).sum(-1)
    m12 = (c1 * c2).sum(-1)
    m22 = (c2 * c2).sum(-1)
    lam = 0.5 * (m11 + m22) - np.sqrt((0.5 * (m11 - m22)) ** 2 + m12 * m12)
    lo_o, hi_o = boxes["offset_w"]
    lo_a, hi_a = boxes["accessory_w"]
    do = np.clip(o, lo_o, hi_o)
    do -= o
    da = np.clip(a, lo_a, hi_a)
    da -= a
    inside = (do == 0.0) & (da == 0.0)
    q = do * do
    q += da * da
    # The bounded fit's err = r0² + r1² (relative residuals) is at least lam·q, and
    # worst |residual| >= 100·sqrt(err/2): below this bound a point may be exact.
    full = ~inside & (q < (2.0 * (tolerance_pct / 100.0) ** 2 / lam)[:, None, None])
    any_inside = inside.reshape(n_rows, -1).any(axis=1)
    open_rows = np.flatnonzero(~any_inside)
    if open_rows.size:  # no sure exact fit: also evaluate every point that may have the least residual
        dos, das = do[open_rows], da[open_rows]
        upper = m11[open_rows, None, None] * dos * dos
        upper += 2.0 * m12[open_rows, None, None] * dos * das
        upper += m22[open_rows, None, None] * das * das
        best_upper = upper.reshape(open_rows.size, -1).min(axis=1)
        full[open_rows] |= (
            lam[open_rows, None, None] * q[open_rows] <= (best_upper * (1.0 + 1e-6) + 1e-26)[:, None, None]
        )

    off = np.where(inside, o, np.nan)
    acc = np.where(inside, a, np.nan)
    exact = inside.copy()
    idx = np.flatnonzero(full)  # flat indices: much faster to gather and scatter than index tuples
    r = idx // (o.shape[1] * o.shape[2])
    fo, fa = o.ravel()[idx], a.ravel()[idx]
    g11, g12, g22 = m11[r], m12[r], m22[r]
    within = (fo >= lo_o - 1e-9) & (fo <= hi_o + 1e-9) & (fa >= lo_a - 1e-9) & (fa <= hi_a + 1e-9)
    # The bounded optimum lies on an edge that the exact solution is beyond (convexity), so of
    # fitting._solve_linear's four edge candidates only those one or two can win; ties go to
    # the offset edge, as there.
    fdo, fda = do.ravel()[idx], da.ravel()[idx]
    edge_o = np.clip(fo, lo_o, hi_o)  # offset on its edge, accessory by least squares along it
    along_a = np.clip(fa - g12 / g22 * fdo, lo_a, hi_a)
    dy = along_a - fa
    err_o = np.where(fdo != 0.0, fdo * (g11 * fdo + 2.0 * g12 * dy) + g22 * dy * dy, np.inf)
    edge_a = np.clip(fa, lo_a, hi_a)  # accessory on its edge, offset along it
    along_o = np.clip(fo - g12 / g11 * fda, lo_o, hi_o)
    dx = along_o - fo
    err_a = np.where(fda != 0.0, dx * (g11 * dx + 2.0 * g12 * fda) + g22 * fda * fda, np.inf)
    use_a = err_a < err_o
    best_o = np.where(within, fo, np.where(use_a, along_o, edge_o))
    best_a = np.where(within, fa, np.where(use_a, edge_a, along_a))
    best_o = np.clip(best_o, lo_o, hi_o)
    best_a = np.clip(best_a, lo_a, hi_a)
    dx, dy = best_o - fo, best_a - fa
    res0 = 100.0 * (dx * c1[r, 0] + dy * c2[r, 0])  # model minus EPA, over EPA [%]
    res1 = 100.0 * (dx * c1[r, 1] + dy * c2[r, 1])
    full_worst = np.maximum(np.abs(res0), np.abs(res1))
    full_rms = np.sqrt(0.5 * (res0 * res0 + res1 * res1))
    off.ravel()[idx], acc.ravel()[idx] = best_o, best_a
    exact.ravel()[idx] = full_worst < tolerance_pct

    # Closeness to the middle of the plausible ranges (ME, offset, accessory).
    with np.errstate(invalid="ignore"):
        n_me = _normalised("marginal_efficiency", me)[:, :, None]
        n_off = _normalised("offset_w", off)
        n_acc = _normalised("accessory_w", acc)
        centre = n_me * n_me + n_off * n_off + n_acc * n_acc
    rf_gap = np.abs(rf - PREFERRED_REGEN_FRACTION)  # (R,B)
    if plausible_box:
        keep = exact  # every point of the plausible box violates nothing
    else:
        n_rf = _normalised("regen_fraction", rf)[:, None, :]
        with np.errstate(invalid="ignore"):
            violation = np.maximum(np.abs(n_me) - 1.0, 0.0) ** 2 + np.maximum(np.abs(n_rf) - 1.0, 0.0) ** 2
            violation = (
                violation + np.maximum(np.abs(n_off) - 1.0, 0.0) ** 2 + np.maximum(np.abs(n_acc) - 1.0, 0.0) ** 2
            )
        least = np.where(exact, violation, np.inf)
        keep = least <= least.reshape(n_rows, -1).min(axis=1)[:, None, None] + 1e-12
    # Among those: the RF closest to the preferred one (a property of the grid column), then the centre.
    col_gap = np.where(keep.any(axis=1), rf_gap, np.inf)  # (R,B)
    best_cols = col_gap <= col_gap.min(axis=1, keepdims=True) + 1e-12
    score = np.where(keep & best_cols[:, None, :], centre, np.inf)
    any_exact = exact.reshape(n_rows, -1).any(axis=1)
    ls_rows = np.flatnonzero(~any_exact)
    if ls_rows.size:  # no exact fit: the smallest residual, near-ties broken by the centre
        rms = np.full(o.shape, np.inf)
        rms.ravel()[idx] = full_rms
        rms_ls = rms[ls_rows].reshape(ls_rows.size, -1)
        near = rms_ls <= rms_ls.min(axis=1, keepdims=True) * (1 + 1e-9) + 1e-12
        score[ls_rows] = np.where(near, centre[ls_rows].reshape(ls_rows.size, -1), np.inf).reshape(score[ls_rows].shape)
    flat = score.reshape(n_rows, -1)
    i = np.argmin(flat, axis=1)
    ia, ib = np.unravel_index(i, o.shape[1:])
    pick = np.arange(n_rows)
    me_p, rf_p = me[pick, ia], rf[pick, ib]
    off_p, acc_p = off[pick, ia, ib], acc[pick, ia, ib]
    # Residual at the pick (zero, to rounding, where the exact solution was inside the box).
    dx, dy = off_p - o[pick, ia, ib], acc_p - a[pick, ia, ib]
    res0 = 100.0 * (dx * c1[:, 0] + dy * c2[:, 0])
    res1 = 100.0 * (dx * c1[:, 1] + dy * c2[:, 1])
    return {
        "marginal_efficiency": me_p,
        "offset_w": off_p,
        "accessory_w": acc_p,
        "regen_fraction": rf_p,
        "worst_pct": np.maximum(np.abs(res0), np.abs(res1)),
        "rms_pct": np.sqrt(0.5 * (res0 * res0 + res1 * res1)),
        "any_exact": any_exact,
    }


def _grid(box: tuple[float, float], step: float) -> np.ndarray:
    low, high = box
    return np.linspace(low, high, int(round((high - low) / step)) + 1)


def _search(batch: _Batch, rows: np.ndarray, boxes: dict, *, coarse: int = 1, plausible_box: bool) -> dict:
    """Vectorised :func:`willans_core.fitting._search`: a grid, then five zooms around the pick.

    In the plausible box every exact fit violates nothing, so the RF rule decides first: the
    grid column(s) nearest the preferred RF are tried alone, and only vehicles with no exact fit
    there are searched over the whole grid (the same pick, found sooner).
    """
    me0 = _grid(boxes["marginal_efficiency"], ME_STEP * coarse)
    rf0 = _grid(boxes["regen_fraction"], RF_STEP * coarse)
    n = len(rows)
    found: dict = {}  # filled by the first _pick below
    if plausible_box:
        gap = np.abs(rf0 - PREFERRED_REGEN_FRACTION)
        cols = rf0[gap <= gap.min() + 1e-12]
        found = _pick(
            batch, rows, np.tile(me0, (n, 1)), np.tile(cols, (n, 1)), boxes, EXACT_TOLERANCE_PCT, plausible_box=True
        )
        todo = np.flatnonzero(~found["any_exact"])
    else:
        todo = np.arange(n)
    if todo.size:
        rest = _pick(
            batch,
            rows[todo],
            np.tile(me0, (todo.size, 1)),
            np.tile(rf0, (todo.size, 1)),
            boxes,
            EXACT_TOLERANCE_PCT,
            plausible_box=plausible_box,
        )
        if not found:
            found = rest
        else:
            for key in found:
                found[key][todo] = rest[key]
    steps = {"marginal_efficiency": ME_STEP * coarse, "regen_fraction": RF_STEP * coarse}
    t = np.linspace(0.0, 1.0, 21)
    for k in range(1, 6):
        done = found["worst_pct"] < 1e-8
        if done.all():
            break
        grids = {}
        for name in steps:
            lo, hi = boxes[name]
            low = np.maximum(lo, found[name] - 2 * steps[name])
            high = np.minimum(hi, found[name] + 2 * steps[name])
            grids[name] = low[:, None] + (high - low)[:, None] * t
            steps[name] /= 5.0
        todo = np.flatnonzero(~done)
        new = _pick(
            batch,
            rows[todo],
            grids["marginal_efficiency"][todo],
            grids["regen_fraction"][todo],
            boxes,
            EXACT_TOLERANCE_PCT * 10.0 ** (-2 * k),
            plausible_box=plausible_box,
        )
        for key in found:
            found[key][todo] = new[key]
    return found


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
    found = _search(batch, rows, plausible_boxes, plausible_box=True)
    exact = found["worst_pct"] < EXACT_TOLERANCE_PCT
    redo = np.flatnonzero(~exact)
    if redo.size:
        hard = {name: HARD_LIMITS[name] for name in _FIT_NAMES}
        wide = _search(batch, redo, hard, coarse=4, plausible_box=False)
        better = wide["rms_pct"] < found["rms_pct"][redo] - 1e-9
        take = redo[better]
        for key in found:
            found[key][take] = wide[key][better]
        exact = found["worst_pct"] < EXACT_TOLERANCE_PCT
    plausible = np.ones(n, dtype=bool)
    for name in _FIT_NAMES:
        lo, hi = PLAUSIBLE_RANGES[name]
        plausible &= (found[name] >= lo - 1e-9) & (found[name] <= hi + 1e-9)
    return {
        **{k: found[k] for k in _FIT_NAMES},
        "worst_pct": found["worst_pct"],
        "exact": exact,
        "plausible": plausible,
    }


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
