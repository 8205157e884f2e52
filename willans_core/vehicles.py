"""Vehicles: EPA road load, test mass, EPA energy data and tuned presets.

The eight thesis vehicles ship in ``assets/vehicles/thesis_vehicles.csv``
(road load from the EPA Test Car List, the rest from the thesis's Tables 4.1,
4.2 and 4.6), measured extra cycles in ``measured_cycles.csv``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

from .assets import ASSETS_DIR, read_rows
from .errors import AssetError, ParameterError, UnknownIdError
from .powertrain import PowertrainParams
from .units import KG_PER_LB, MPS_PER_MPH, WH_PER_GALLON_EQUIVALENT, road_load_to_si

VEHICLES_DIR = ASSETS_DIR / "vehicles"
THESIS_VEHICLES_FILE = VEHICLES_DIR / "thesis_vehicles.csv"
MEASURED_CYCLES_FILE = VEHICLES_DIR / "measured_cycles.csv"

#: Charging efficiencies outside this range are suspect, docs/METHOD.md §4 (Eq. 3.23).
PLAUSIBLE_CHARGE_EFFICIENCY = (0.85, 0.92)
#: Charging efficiency used when a source gives none (EPA Test Car List rows).
DEFAULT_CHARGE_EFFICIENCY = 0.88
#: Allowed vehicle inputs (EPA units): a vehicle outside them is refused, and a what-if is clipped to them.
VEHICLE_LIMITS: dict[str, tuple[float, float]] = {
    "test_mass_kg": (300.0, 10_000.0),
    "a_lbf": (-50.0, 500.0),
    "b_lbf_per_mph": (-5.0, 10.0),
    "c_lbf_per_mph2": (0.0, 1.0),
}
#: The dashboard's custom vehicle's road-load force A + B·v + C·v² must be positive at every speed from 0 to this [mph]
#: (250 km/h, the fastest speed a cycle may have): a road load that pushes the car makes every per-mile energy
#: meaningless. Every EPA catalogue and thesis vehicle has at least 16 lbf over that range.
ROAD_LOAD_CHECK_MPH = 250.0 / 1.609344


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A vehicle as the model sees it.

    Road load is kept in EPA's native units (``*_lbf*``), exactly as the Test
    Car List prints it; ``road_load_si`` gives it in SI. ``epa_mpge`` maps a
    cycle id (``udds``, ``hwfet``, and any measured extra cycle such as
    ``us06-city``) to the unadjusted MPGe measured on it.
    """

    vehicle_id: str
    name: str
    make: str = ""
    model: str = ""
    model_year: int = 0
    drive: str = ""
    test_mass_kg: float
    a_lbf: float
    b_lbf_per_mph: float
    c_lbf_per_mph2: float
    charge_efficiency: float
    epa_mpge: tuple[tuple[str, float], ...]
    preset: PowertrainParams
    motor_kw: float = math.nan
    usable_kwh: float = math.nan
    recharge_ac_kwh: float = math.nan
    label_range_mi: float = math.nan
    source: str = ""
    thesis_values: tuple[tuple[str, float], ...] = field(default=())
    #: Every model year EPA listed this test under (catalogue rows: carry-over listings included).
    model_years: tuple[int, ...] = field(default=())

    def __post_init__(self):
        for name, unit in (("test_mass_kg", "kg"), ("a_lbf", "lbf"), ("b_lbf_per_mph", "lbf/mph")):
            _check(name, getattr(self, name), *VEHICLE_LIMITS[name], unit)
        _check("c_lbf_per_mph2", self.c_lbf_per_mph2, *VEHICLE_LIMITS["c_lbf_per_mph2"], "lbf/mph²")
        _check("charge_efficiency", self.charge_efficiency, 0.5, 1.0, "(fraction)")
        for cycle_id, mpge in self.epa_mpge:
            _check(f"MPGe on {cycle_id}", mpge, 10.0, 500.0, "MPGe")
        object.__setattr__(self, "epa_mpge", tuple((str(k), float(v)) for k, v in self.epa_mpge))
        years = tuple(sorted({int(y) for y in self.model_years} | ({self.model_year} if self.model_year else set())))
        object.__setattr__(self, "model_years", years)

    @property
    def road_load_si(self) -> tuple[float, float, float]:
        """Road-load coefficients ``(A [N], B [N/(m/s)], C [N/(m/s)²])``."""
        return road_load_to_si(self.a_lbf, self.b_lbf_per_mph, self.c_lbf_per_mph2)

    @property
    def charge_efficiency_suspect(self) -> bool:
        """True when the charging efficiency is outside 85-92 % (docs/METHOD.md §4)."""
        low, high = PLAUSIBLE_CHARGE_EFFICIENCY
        return not (low - 1e-9 <= self.charge_efficiency <= high + 1e-9)

    def mpge(self, cycle_id: str) -> float | None:
        """Measured MPGe on a cycle, or None if the vehicle has none."""
        return dict(self.epa_mpge).get(cycle_id)

    def dc_wh_per_mi(self, cycle_id: str) -> float | None:
        """Measured DC battery energy per mile [Wh/mi], Eq. (3.21)-(3.22), or None."""
        mpge = self.mpge(cycle_id)
        if mpge is None:
            return None
        return dc_wh_per_mi_from_mpge(mpge, self.charge_efficiency)

    @property
    def measured_cycles(self) -> tuple[str, ...]:
        """Ids of the cycles with measured EPA energy data."""
        return tuple(k for k, _ in self.epa_mpge)


def _check(name: str, value, low: float, high: float, unit: str) -> None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number) or not (low <= number <= high):
        raise ParameterError(f"{name} = {value!r} {unit} is out of range; allowed {low:g} to {high:g} {unit}")


def ac_wh_per_mi_from_mpge(mpge: float) -> float:
    """AC energy per mile [Wh/mi] from fuel economy: ``33,700 / MPGe``, Eq. (3.21)."""
    return WH_PER_GALLON_EQUIVALENT / mpge


def dc_wh_per_mi_from_mpge(mpge: float, charge_efficiency: float) -> float:
    """DC battery energy per mile [Wh/mi]: ``E_AC·η_chrg``, Eq. (3.22)."""
    return ac_wh_per_mi_from_mpge(mpge) * charge_efficiency


def mpge_from_dc_wh_per_mi(dc_wh_per_mi: float, charge_efficiency: float) -> float:
    """Inverse of :func:`dc_wh_per_mi_from_mpge`."""
    return WH_PER_GALLON_EQUIVALENT * charge_efficiency / dc_wh_per_mi


def charge_efficiency_from_energies(usable_kwh: float, recharge_ac_kwh: float) -> float:
    """Charging efficiency ``E_usable / E_recharge,AC``, Eq. (3.23)."""
    if not (usable_kwh > 0 and recharge_ac_kwh > 0):
        raise ParameterError(
            f"usable ({usable_kwh!r} kWh) and recharge ({recharge_ac_kwh!r} kWh) energies must both be positive"
        )
    if usable_kwh > recharge_ac_kwh:
        raise ParameterError(
            f"usable energy {usable_kwh:g} kWh exceeds the AC recharge energy {recharge_ac_kwh:g} kWh; "
            "the charging efficiency would be above 100 %"
        )
    return usable_kwh / recharge_ac_kwh


def custom_vehicle(
    *,
    name: str,
    test_mass_kg: float,
    a_lbf: float,
    b_lbf_per_mph: float,
    c_lbf_per_mph2: float,
    charge_efficiency: float,
    city_mpge: float | None = None,
    highway_mpge: float | None = None,
    city_dc_wh_per_mi: float | None = None,
    highway_dc_wh_per_mi: float | None = None,
    preset: PowertrainParams | None = None,
    vehicle_id: str = "custom",
) -> Vehicle:
    """Build a user's vehicle from EPA-style inputs.

    City and Highway energy may be given as MPGe or as DC Wh/mi (one of each
    pair). The preset defaults to the middle of the plausible ranges.
    """
    city = _mpge_from_either("City", city_mpge, city_dc_wh_per_mi, charge_efficiency)
    highway = _mpge_from_either("Highway", highway_mpge, highway_dc_wh_per_mi, charge_efficiency)
    if preset is None:
        preset = PowertrainParams(marginal_efficiency=0.92, offset_w=400.0, accessory_w=500.0, regen_fraction=0.94)
    return Vehicle(
        vehicle_id=vehicle_id,
        name=name or "Custom vehicle",
        test_mass_kg=test_mass_kg,
        a_lbf=a_lbf,
        b_lbf_per_mph=b_lbf_per_mph,
        c_lbf_per_mph2=c_lbf_per_mph2,
        charge_efficiency=charge_efficiency,
        epa_mpge=(("udds", city), ("hwfet", highway)),
        preset=preset,
        source="user input",
    )


def check_road_load_positive(a_lbf, b_lbf_per_mph, c_lbf_per_mph2) -> None:
    """ParameterError unless A + B·v + C·v² > 0 for every v in [0, ROAD_LOAD_CHECK_MPH] (inputs range-checked first).

    The dashboard's custom vehicle (its form and its link) must pass it: a road load that pushes the car
    gives negative energies per mile, and none at all gives one net-line point for two cycles. The
    library's ``custom_vehicle`` leaves it to the caller (the physics runs either way).
    """
    for name, value, unit in (
        ("a_lbf", a_lbf, "lbf"),
        ("b_lbf_per_mph", b_lbf_per_mph, "lbf/mph"),
        ("c_lbf_per_mph2", c_lbf_per_mph2, "lbf/mph²"),
    ):
        _check(name, value, *VEHICLE_LIMITS[name], unit)
    a, b, c = float(a_lbf), float(b_lbf_per_mph), float(c_lbf_per_mph2)
    speeds = [0.0, ROAD_LOAD_CHECK_MPH]
    if c > 0 and 0.0 < -b / (2 * c) < ROAD_LOAD_CHECK_MPH:
        speeds.append(-b / (2 * c))  # the parabola's lowest point
    force, speed = min((a + b * v + c * v * v, v) for v in speeds)
    if not force > 0:
        raise ParameterError(
            f"the road load A + B·v + C·v² is {force:.3g} lbf at {speed:.0f} mph; it must be positive at every speed "
            f"from 0 to {ROAD_LOAD_CHECK_MPH:.0f} mph (EPA's vehicles have at least 16 lbf): raise A, B or C"
        )


def _mpge_from_either(label: str, mpge, wh_per_mi, charge_efficiency: float) -> float:
    if mpge is not None and wh_per_mi is not None:
        raise ParameterError(f"give the {label} energy as MPGe or as DC Wh/mi, not both")
    if mpge is not None:
        _check(f"{label} MPGe", mpge, 10.0, 500.0, "MPGe")
        return float(mpge)
    if wh_per_mi is not None:
        _check(f"{label} DC energy", wh_per_mi, 20.0, 2000.0, "Wh/mi")
        _check("charge_efficiency", charge_efficiency, 0.5, 1.0, "(fraction)")
        return mpge_from_dc_wh_per_mi(float(wh_per_mi), charge_efficiency)
    raise ParameterError(f"the {label} energy is missing; give MPGe or DC Wh/mi")


def vehicle_ids() -> list[str]:
    """Ids of the built-in (thesis) vehicles."""
    return list(_thesis_vehicles())


#: Prefix of the EPA catalogue's ids (``willans_core.catalogue``), e.g. ``epa-2019-tsl-xd219-126944-0``.
CATALOGUE_ID_PREFIX = "epa-"
#: Id of the user's own vehicle (built from its inputs by :func:`custom_vehicle`, never stored).
CUSTOM_VEHICLE_ID = "custom"


@dataclass(frozen=True)
class VehicleSource:
    """One source of vehicles for :func:`load_vehicle`: which ids it owns and how it loads one."""

    name: str
    owns: Callable[[str], bool]
    load: Callable[[str], Vehicle]
    ids: Callable[[], list[str]]


_SOURCES: list[VehicleSource] = []


def register_vehicle_source(source: VehicleSource) -> None:
    """Add (or replace, by name) a source of :func:`load_vehicle`; sources are asked in the order added."""
    for i, known in enumerate(_SOURCES):
        if known.name == source.name:
            _SOURCES[i] = source
            return
    _SOURCES.append(source)


def load_vehicle(vehicle_id: str) -> Vehicle:
    """Load a built-in vehicle by id, through the registered sources.

    The sources are the thesis vehicles (this module), the EPA catalogue (``epa-...`` ids and the
    ids of their carry-over listings, :mod:`willans_core.catalogue`, registered when the package is
    imported) and the custom vehicle (``"custom"``: built from its inputs, so never loaded by id).
    Catalogue vehicles come with the default charging efficiency 0.88 and the catalogue preset.

    Raises
    ------
    UnknownIdError
        If no source owns ``vehicle_id``; the message lists the thesis ids and how to find catalogue ids.
    """
    if isinstance(vehicle_id, str):
        for source in _SOURCES:
            if source.owns(vehicle_id):
                return source.load(vehicle_id)
    raise UnknownIdError(
        f"unknown vehicle {vehicle_id!r}; allowed: {', '.join(_thesis_vehicles())}, or an EPA catalogue id such as "
        "epa-2019-tsl-xd219-126944-0 (find one with `python -m willans_core vehicles --search TEXT`)"
    )


def _custom_by_id(vehicle_id: str) -> Vehicle:
    raise UnknownIdError(
        f"the {vehicle_id!r} vehicle has no stored data: build it from its inputs with "
        "willans_core.custom_vehicle(name=..., test_mass_kg=..., a_lbf=..., ...)"
    )


def all_vehicles() -> list[Vehicle]:
    """The built-in vehicles, in table order."""
    return list(_thesis_vehicles().values())


@lru_cache(maxsize=1)
def _thesis_vehicles() -> dict[str, Vehicle]:
    measured: dict[str, list[tuple[str, float]]] = {}
    for row in _read_csv(MEASURED_CYCLES_FILE):
        measured.setdefault(row["vehicle_id"], []).append((row["cycle_id"], _float(row, "mpge", MEASURED_CYCLES_FILE)))
    vehicles = {}
    for row in _read_csv(THESIS_VEHICLES_FILE):
        f = lambda key, row=row: _float(row, key, THESIS_VEHICLES_FILE)  # noqa: E731
        vid = row["vehicle_id"]
        usable, recharge = f("usable_kwh"), f("recharge_ac_kwh")
        preset = PowertrainParams(
            marginal_efficiency=f("preset_marginal_efficiency"),
            offset_w=f("preset_offset_w"),
            accessory_w=f("preset_accessory_w"),
            regen_fraction=f("preset_regen_fraction"),
            cutoff_mps=f("preset_cutoff_mph") * MPS_PER_MPH,
            max_regen_w=f("motor_kw") * 1000.0,
        )
        vehicles[vid] = Vehicle(
            vehicle_id=vid,
            name=row["name"],
            make=row["make"],
            model=row["model"],
            model_year=int(f("model_year")),
            drive=row["drive"],
            test_mass_kg=f("etw_lb") * KG_PER_LB,
            a_lbf=f("target_a_lbf"),
            b_lbf_per_mph=f("target_b_lbf_per_mph"),
            c_lbf_per_mph2=f("target_c_lbf_per_mph2"),
            charge_efficiency=charge_efficiency_from_energies(usable, recharge),
            epa_mpge=(("udds", f("city_mpge")), ("hwfet", f("highway_mpge")), *measured.get(vid, [])),
            preset=preset,
            motor_kw=f("motor_kw"),
            usable_kwh=usable,
            recharge_ac_kwh=recharge,
            label_range_mi=f("label_range_mi"),
            source=f"EPA Test Car List {row['epa_test_vehicle']}; thesis Tables 4.1, 4.2, 4.6",
            thesis_values=tuple(
                (key, f(key))
                for key in (
                    "thesis_test_mass_kg",
                    "thesis_charge_efficiency_pct",
                    "thesis_city_dc_wh_per_mi",
                    "thesis_highway_dc_wh_per_mi",
                    "capacity_ah",
                    "nominal_v",
                )
            ),
        )
    return vehicles


def _read_csv(path) -> list[dict]:
    return read_rows(path, "vehicle asset")


def _float(row: dict, key: str, path) -> float:
    try:
        return float(row[key])
    except (KeyError, TypeError, ValueError):
        raise AssetError(f"vehicle asset {path} is corrupt: column {key!r} is {row.get(key)!r}") from None


register_vehicle_source(
    VehicleSource(
        name="thesis",
        owns=lambda vehicle_id: vehicle_id in _thesis_vehicles(),
        load=lambda vid: _thesis_vehicles()[vid],
        ids=vehicle_ids,
    )
)
register_vehicle_source(
    VehicleSource(
        name="custom", owns=lambda vehicle_id: vehicle_id == CUSTOM_VEHICLE_ID, load=_custom_by_id, ids=lambda: []
    )
)
