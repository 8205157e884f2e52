"""Cold weather where the EPA measured it: the 20 °F FTP results and the heating load they imply.

The EPA Test Car List holds **Charge Depleting 20 °F FTP** results (test code
86; ``assets/vehicles/epa_cold_ftp_rows.csv``: 38 rows, 23 distinct tests, the
rest carry-over listings). The printed unit is ``MPG`` but many values are
kWh/100 mi, so each test's unit is confirmed against the same configuration's
warm City (UDDS) test in the catalogue, whose unit the catalogue has already
confirmed (``assets/vehicles/CATALOGUE.md``, rules 6-7):

- read the value both as MPGe (``AC Wh/mi = 33,700 / value``) and as
  kWh/100 mi (``AC Wh/mi = 10 · value``);
- a reading agrees when its cold energy per mile is :data:`COLD_RATIO_BAND`
  (1.0 to 2.0) times the warm City energy per mile: a cold test uses more
  than the warm one, and twice the warm energy on the FTP (about 21 mph)
  already means about 5 kW of average heating for these vehicles;
- the test is used when exactly one reading agrees; it is excluded when the
  configuration is not in the catalogue (its warm unit unconfirmed), or when
  no reading, or both, agree.

For each used test, the warm tuning (the auto-fit to City and Highway, or the
caller's parameters) is kept, the model is run on FTP-75 (cycle ``ftp75``) and
the extra constant load that makes its DC energy match the cold result is
solved exactly (battery energy is linear in a constant load, Eq. 4.3):

    P_heat = (E_cold,DC − E_model,DC) [Wh/mi] · d_cyc [mi] · 3600 / t_cyc [s]

with ``E_cold,DC = E_cold,AC · η_chrg`` (the test's recharge energy, Eq. 3.22).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import lru_cache

from .assets import read_rows
from .catalogue import catalogue_row, catalogue_vehicles, thesis_vehicle_ids_in_catalogue
from .cycles import load_cycle
from .errors import AssetError, ParameterError, UnknownIdError
from .fleet import fleet_results
from .label import constant_load_wh_per_mi
from .powertrain import PowertrainParams
from .simulation import params_to_public, simulate
from .units import WH_PER_GALLON_EQUIVALENT
from .vehicles import VEHICLES_DIR, Vehicle, load_vehicle

COLD_FILE = VEHICLES_DIR / "epa_cold_ftp_rows.csv"
#: EPA test procedure code of the Charge Depleting 20 °F FTP.
COLD_TEST_CODE = "86"
#: The drive cycle of the cold test.
COLD_CYCLE = "ftp75"
#: Cold energy per mile over the warm City energy per mile that confirms a reading.
COLD_RATIO_BAND = (1.0, 2.0)
READING_KWH = "kWh/100 mi"
READING_MPGE = "MPGe"


@dataclass(frozen=True, kw_only=True)
class ColdTest:
    """One 20 °F FTP test and how its unit was settled.

    ``ratio_kwh`` / ``ratio_mpge`` are the cold over warm City energy per mile under each reading
    (None without a warm test); ``reading`` is the confirmed one (None when excluded);
    ``cold_ac_wh_per_mi`` the cold wall-plug energy per mile under it.
    """

    test_number: str
    model_year: int
    make: str
    model: str
    mfr_code: str
    test_vehicle_id: str
    config: str
    etw_lb: float
    printed_value: float
    printed_unit: str
    listings: tuple[tuple[int, int], ...]
    catalogue_id: str | None
    warm_city_mpge: float | None
    ratio_kwh: float | None
    ratio_mpge: float | None
    reading: str | None
    cold_ac_wh_per_mi: float | None
    used: bool
    reason: str

    @property
    def name(self) -> str:
        """The vehicle's name: model year, make and model."""
        return f"{self.model_year} {self.make} {self.model}"

    @property
    def cold_kwh_per_100mi(self) -> float | None:
        """Cold wall-plug energy [kWh/100 mi] (unadjusted), or None when excluded."""
        return None if self.cold_ac_wh_per_mi is None else self.cold_ac_wh_per_mi / 10.0

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["listings"] = [list(x) for x in self.listings]
        out["name"] = self.name
        out["cold_kwh_per_100mi"] = self.cold_kwh_per_100mi
        return out


def _read_rows() -> list[dict]:
    return read_rows(COLD_FILE, "cold-weather data")


def _f(row: dict, key: str) -> float:
    try:
        return float(row[key])
    except (KeyError, TypeError, ValueError):
        raise AssetError(f"cold-weather data {COLD_FILE} is corrupt: column {key!r} is {row.get(key)!r}") from None


def confirm_reading(printed_value: float, warm_city_mpge: float) -> tuple[float, float, str | None]:
    """Cold/warm energy ratios under both readings and the one confirmed reading (None: none or both agree)."""
    warm_ac = WH_PER_GALLON_EQUIVALENT / warm_city_mpge
    ratio_kwh = 10.0 * printed_value / warm_ac
    ratio_mpge = (WH_PER_GALLON_EQUIVALENT / printed_value) / warm_ac
    low, high = COLD_RATIO_BAND
    agree = [name for name, r in ((READING_KWH, ratio_kwh), (READING_MPGE, ratio_mpge)) if low <= r <= high]
    return ratio_kwh, ratio_mpge, agree[0] if len(agree) == 1 else None


@lru_cache(maxsize=1)
def cold_tests() -> tuple[ColdTest, ...]:
    """Every distinct 20 °F FTP test (carry-over listings merged), with its unit check."""
    rows = [r for r in _read_rows() if r.get("test_proc_cd") == COLD_TEST_CODE]
    by_test: dict[str, list[dict]] = {}
    for row in rows:
        by_test.setdefault(row["test_number"], []).append(row)
    catalogue = {}
    for v in catalogue_vehicles():
        c = catalogue_row(v.vehicle_id)
        catalogue[(c["mfr_code"], c["test_vehicle_id"], str(c["config"]), float(c["etw_lb"]))] = v
    out = []
    for test_number, listed in by_test.items():
        first = min(listed, key=lambda r: int(r["source_file_year"]))
        value = _f(first, "rnd_adj_fe")
        key = (first["mfr_code"], first["test_vehicle_id"], first["config"], _f(first, "etw_lb"))
        vehicle = catalogue.get(key)
        warm = None if vehicle is None else vehicle.mpge("udds")
        ratio_kwh = ratio_mpge = reading = None
        if vehicle is None or warm is None:
            reason = (
                "no catalogue configuration with this test vehicle, configuration and ETW: its warm tests' unit "
                "is not confirmed (CATALOGUE.md rules 6-7), so the cold value's cannot be"
            )
        else:
            ratio_kwh, ratio_mpge, reading = confirm_reading(value, warm)
            low, high = COLD_RATIO_BAND
            if reading is None:
                agree = "both readings" if all(low <= r <= high for r in (ratio_kwh, ratio_mpge)) else "neither reading"
                reason = (
                    f"{agree} gives a cold energy {low:g}-{high:g} times the warm City test "
                    f"(as kWh/100 mi: {ratio_kwh:.2f}×, as MPGe: {ratio_mpge:.2f}×): unit not confirmed"
                )
            else:
                ratio = ratio_kwh if reading == READING_KWH else ratio_mpge
                reason = f"read as {reading}: cold energy {ratio:.2f}× the warm City test"
        cold_ac = None
        if reading == READING_KWH:
            cold_ac = 10.0 * value
        elif reading == READING_MPGE:
            cold_ac = WH_PER_GALLON_EQUIVALENT / value
        out.append(
            ColdTest(
                test_number=test_number,
                model_year=int(first["model_year"]),
                make=first["make"],
                model=first["model"],
                mfr_code=first["mfr_code"],
                test_vehicle_id=first["test_vehicle_id"],
                config=first["config"],
                etw_lb=_f(first, "etw_lb"),
                printed_value=value,
                printed_unit=first.get("fe_unit", ""),
                listings=tuple(sorted((int(r["source_file_year"]), int(r["csv_row"])) for r in listed)),
                catalogue_id=None if vehicle is None else vehicle.vehicle_id,
                warm_city_mpge=warm,
                ratio_kwh=ratio_kwh,
                ratio_mpge=ratio_mpge,
                reading=reading,
                cold_ac_wh_per_mi=cold_ac,
                used=reading is not None,
                reason=reason,
            )
        )
    out.sort(key=lambda t: (not t.used, t.model_year, t.make, t.model))
    return tuple(out)


def cold_vehicle_ids() -> list[str]:
    """Catalogue ids of the vehicles with a confirmed 20 °F FTP result."""
    return [t.catalogue_id for t in cold_tests() if t.used and t.catalogue_id is not None]


def cold_test_for(vehicle_id: str) -> ColdTest:
    """The confirmed cold test of a vehicle (a catalogue id, or a thesis id whose EPA row has one).

    Raises
    ------
    UnknownIdError
        If the vehicle has no confirmed 20 °F FTP result (the message lists the ones that do).
    """
    catalogue_id = thesis_vehicle_ids_in_catalogue().get(vehicle_id, vehicle_id)
    for test in cold_tests():
        if test.catalogue_id == catalogue_id:
            if test.used:
                return test
            raise UnknownIdError(f"the 20 °F FTP result of {vehicle_id!r} is excluded: {test.reason}")
    have = ", ".join(cold_vehicle_ids())
    raise UnknownIdError(f"{vehicle_id!r} has no 20 °F FTP result; vehicles with one: {have}")


def heating_load_w(vehicle: Vehicle, params: PowertrainParams, cold_dc_wh_per_mi: float, cycle=None) -> float:
    """The constant extra load [W] that makes the model's FTP-75 DC energy equal ``cold_dc_wh_per_mi``.

    Exact: battery energy is linear in a constant load (Eq. 4.3), so
    ``P = (E_cold − E_model) · d_cyc · 3600 / t_cyc``. Negative when the cold result is below the warm model.
    """
    cycle = load_cycle(COLD_CYCLE) if cycle is None else cycle
    target = float(cold_dc_wh_per_mi)
    if not (math.isfinite(target) and target > 0):
        raise ParameterError(f"cold DC energy {cold_dc_wh_per_mi!r} Wh/mi must be a positive number")
    model = float(simulate(vehicle, cycle, params).energies.battery_net_wh_per_mi)
    per_watt = constant_load_wh_per_mi(1.0, cycle.duration_s, cycle.distance_mi)
    return (target - model) / per_watt


@dataclass(frozen=True, kw_only=True)
class ColdFit:
    """A vehicle's cold result and the heating load the model needs to match it, with the warm tuning kept."""

    vehicle_id: str
    name: str
    test: ColdTest
    params: PowertrainParams
    charge_efficiency: float
    warm_ftp_dc_wh_per_mi: float
    cold_dc_wh_per_mi: float
    heating_w: float
    usable_kwh: float | None
    usable_source: str = ""

    @property
    def cold_kwh_per_100mi(self) -> float:
        """Cold wall-plug energy [kWh/100 mi] (unadjusted, as measured)."""
        return self.cold_dc_wh_per_mi / self.charge_efficiency / 10.0

    @property
    def warm_ftp_kwh_per_100mi(self) -> float:
        """The model's warm FTP-75 wall-plug energy [kWh/100 mi]."""
        return self.warm_ftp_dc_wh_per_mi / self.charge_efficiency / 10.0

    @property
    def increase_pct(self) -> float:
        """Cold over the warm model on FTP-75, minus one [%]."""
        return 100.0 * (self.cold_dc_wh_per_mi / self.warm_ftp_dc_wh_per_mi - 1.0)

    @property
    def cold_range_mi(self) -> float | None:
        """Usable energy over the cold DC energy per mile [mi] (a dynamometer range, not a label); None unknown."""
        return None if self.usable_kwh is None else self.usable_kwh * 1000.0 / self.cold_dc_wh_per_mi

    @property
    def warm_ftp_range_mi(self) -> float | None:
        """Usable energy over the warm model's FTP-75 DC energy per mile [mi]; None unknown."""
        return None if self.usable_kwh is None else self.usable_kwh * 1000.0 / self.warm_ftp_dc_wh_per_mi

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "vehicle": self.vehicle_id,
            "name": self.name,
            "test": self.test.to_dict(),
            "params": params_to_public(self.params),
            "charge_efficiency": self.charge_efficiency,
            "cycle": COLD_CYCLE,
            "warm_ftp_dc_wh_per_mi": self.warm_ftp_dc_wh_per_mi,
            "warm_ftp_kwh_per_100mi": self.warm_ftp_kwh_per_100mi,
            "cold_dc_wh_per_mi": self.cold_dc_wh_per_mi,
            "cold_kwh_per_100mi": self.cold_kwh_per_100mi,
            "increase_pct": self.increase_pct,
            "heating_w": self.heating_w,
            "usable_kwh": self.usable_kwh,
            "usable_source": self.usable_source,
            "cold_range_mi": self.cold_range_mi,
            "warm_ftp_range_mi": self.warm_ftp_range_mi,
        }


def cold_fit(
    vehicle: str | Vehicle,
    params: PowertrainParams | None = None,
    *,
    usable_kwh: float | None = None,
    usable_source: str | None = None,
) -> ColdFit:
    """Fit the heating load of one vehicle with a confirmed 20 °F FTP result.

    Parameters
    ----------
    vehicle : str or Vehicle
        A catalogue id, or a thesis id whose EPA row has a cold result (``tesla-model-x-lr-2019``);
        a thesis vehicle keeps its own charging efficiency and usable energy.
    params : PowertrainParams, optional
        The warm tuning to keep; defaults to the vehicle's auto-fit to City and Highway
        (:func:`~willans_core.catalogue.fleet_results`, the rule of :func:`~willans_core.fitting.autofit`).
    usable_kwh : float, optional
        Usable battery energy [kWh] for the cold range; defaults to the vehicle's own (thesis vehicles).
    usable_source : str, optional
        Where ``usable_kwh`` comes from, for the result (default: "given", or "thesis Table 4.1").
    """
    if isinstance(vehicle, str):
        vehicle = load_vehicle(vehicle)
    test = cold_test_for(vehicle.vehicle_id)
    if params is None:
        params = fleet_results([vehicle]).fit_params(0)
    if usable_source is None:
        usable_source = "" if usable_kwh is None else "given"
    if usable_kwh is None and math.isfinite(vehicle.usable_kwh):
        usable_kwh, usable_source = vehicle.usable_kwh, "thesis Table 4.1"
    if usable_kwh is not None and not (math.isfinite(float(usable_kwh)) and float(usable_kwh) > 0):
        raise ParameterError(f"usable energy {usable_kwh!r} kWh must be a positive number")
    cycle = load_cycle(COLD_CYCLE)
    warm = float(simulate(vehicle, cycle, params).energies.battery_net_wh_per_mi)
    if test.cold_ac_wh_per_mi is None:  # cold_test_for returns used tests only, which have a reading
        raise UnknownIdError(f"the 20 °F FTP result of {vehicle.vehicle_id!r} has no confirmed unit")
    cold_dc = test.cold_ac_wh_per_mi * vehicle.charge_efficiency
    return ColdFit(
        vehicle_id=vehicle.vehicle_id,
        name=vehicle.name,
        test=test,
        params=params,
        charge_efficiency=vehicle.charge_efficiency,
        warm_ftp_dc_wh_per_mi=warm,
        cold_dc_wh_per_mi=cold_dc,
        heating_w=heating_load_w(vehicle, params, cold_dc, cycle),
        usable_kwh=None if usable_kwh is None else float(usable_kwh),
        usable_source=usable_source,
    )


@lru_cache(maxsize=1)
def cold_fits() -> tuple[ColdFit, ...]:
    """The heating fit of every vehicle with a confirmed cold result (catalogue vehicles, auto-fitted warm tuning).

    The cold range uses the usable energy the vehicle's fueleconomy.gov label implies
    (:func:`~willans_core.label_check.implied_usable_kwh`: label range × kWh/100 mi × η_chrg), an
    estimate, where the vehicle has a match; else it is None. The 2019 Tesla Model X LR's EPA row is a
    thesis vehicle; its catalogue row is used here (0.88 charging efficiency), as for every other vehicle;
    ``cold_fit("tesla-model-x-lr-2019")`` gives the thesis vehicle's own (Table 4.1 usable energy).
    """
    ids = cold_vehicle_ids()
    vehicles = [load_vehicle(i) for i in ids]
    fleet = fleet_results(vehicles)
    out = []
    for k, v in enumerate(vehicles):
        usable = label_implied_usable_kwh(v)
        source = "" if usable is None else LABEL_IMPLIED
        out.append(cold_fit(v, fleet.fit_params(k), usable_kwh=usable, usable_source=source))
    return tuple(out)


#: How a usable energy estimated from the printed label is named in results.
LABEL_IMPLIED = "implied by the fueleconomy.gov label"


def label_implied_usable_kwh(vehicle: Vehicle) -> float | None:
    """Usable energy [kWh] the vehicle's fueleconomy.gov label implies (catalogue vehicles with a match), or None.

    See :func:`~willans_core.label_check.implied_usable_kwh`; an estimate, not a measurement.
    """
    from .label_check import implied_usable_kwh, match_fueleconomy

    if not vehicle.vehicle_id.startswith("epa-"):
        return None
    row = match_fueleconomy(vehicle, catalogue_row(vehicle.vehicle_id).get("epa_model", ""))
    return None if row is None else implied_usable_kwh(vehicle, row)
