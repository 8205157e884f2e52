"""Tests for willans_core.vehicles: the thesis vehicles, their assets, EPA energy conversions, custom vehicles.

Sources cited below:

* docs/METHOD.md, the method with the thesis's equation and table numbers; §9 holds the thesis's
  Table 4.1 (vehicle inputs), Table 4.2 (EPA energy data) and Table 4.7 (measured US06).
* assets/vehicles/seed_vehicles_roadload.csv, the EPA Test Car List road load (docs/METHOD.md §9:
  "The thesis does not print road-load coefficients; they come from the EPA Test Car List, in ...
  seed_vehicles_roadload.csv").
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from support import read_csv

from willans_core.assets import ASSETS_DIR
from willans_core.errors import ParameterError, UnknownIdError
from willans_core.powertrain import PLAUSIBLE_RANGES, PowertrainParams
from willans_core.units import KG_PER_LB, N_PER_LBF, WH_PER_GALLON_EQUIVALENT
from willans_core.vehicles import (
    Vehicle,
    ac_wh_per_mi_from_mpge,
    all_vehicles,
    charge_efficiency_from_energies,
    custom_vehicle,
    dc_wh_per_mi_from_mpge,
    load_vehicle,
    mpge_from_dc_wh_per_mi,
    vehicle_ids,
)

SEED_FILE = ASSETS_DIR / "vehicles" / "seed_vehicles_roadload.csv"
THESIS_FILE = ASSETS_DIR / "vehicles" / "thesis_vehicles.csv"

# Thesis Table 4.1 and 4.2 (docs/METHOD.md §9), typed here independently of the assets:
# id: (test mass kg, usable kWh, recharge AC kWh, η_chrg %, City MPGe, City DC Wh/mi, Hwy MPGe, Hwy DC Wh/mi)
TABLE_4_1_4_2 = {
    "bmw-i3-2017": (1474, 29.3, 32.3, 90.7, 184, 166, 152, 201),
    "chevrolet-bolt-2020": (1758, 66, 73.6, 89.7, 182, 166, 154, 197),
    "ford-mach-e-sr-2021": (2155, 68, 77.6, 87.6, 147, 201, 131, 226),
    "ford-mach-e-er-2021": (2268, 88.5, 102, 87.2, 146, 201, 127, 231),
    "jaguar-i-pace-2019": (2268, 87.6, 104, 84.2, 115, 247, 104, 274),
    "nissan-leaf-2016": (1701, 27.9, 31.8, 87.8, 177, 168, 145, 205),
    "porsche-taycan-turbo-2020": (2495, 83.7, 98.1, 85.4, 96.9, 297, 102, 284),
    "tesla-model-x-lr-2019": (2722, 98, 115, 85.4, 132, 218, 125, 231),
}
IDS = list(TABLE_4_1_4_2)

#: The Mach-E Extended Range row of Table 4.1 does not agree with itself: 88.5 kWh / 102 kWh = 86.76 %,
#: but the η column says 87.2 % (0.44 points off). The recharge energy is printed to 3 significant
#: figures; 88.5 / 0.872 = 101.5 kWh, which also prints as "102". This is the source table's
#: rounding, not a defect of Eq. (3.23), so the 0.3-point check is an expected failure for this row.
MACH_E_ER_XFAIL = pytest.mark.xfail(
    strict=True,
    reason="thesis Table 4.1 is inconsistent for the Mach-E ER: 88.5/102 kWh = 86.76 % vs the printed 87.2 % "
    "(recharge energy rounded to 3 s.f.); data rounding, not a core bug",
)


# --------------------------------------------------------------------------------------
# The built-in vehicles and their assets
# --------------------------------------------------------------------------------------


def test_eight_thesis_vehicles_in_table_order():
    # docs/METHOD.md §9 (Table 4.1) lists eight vehicles in this order.
    assert vehicle_ids() == IDS
    assert [v.vehicle_id for v in all_vehicles()] == IDS


def test_unknown_vehicle_names_the_choices():
    with pytest.raises(UnknownIdError, match="allowed: bmw-i3-2017"):
        load_vehicle("bmw-i3-2018")
    # A subclass of ValueError, so callers may catch either (HOUSE_STYLE.md "Errors").
    with pytest.raises(ValueError):
        load_vehicle("")


def test_thesis_road_load_equals_the_seed_test_car_list():
    """thesis_vehicles.csv carries the EPA Test Car List rows of seed_vehicles_roadload.csv unchanged."""
    thesis = read_csv(THESIS_FILE)
    seed = read_csv(SEED_FILE)
    assert len(thesis) == len(seed) == 8
    for t, s in zip(thesis, seed, strict=True):
        # Same vehicle in the same row: model year and make agree.
        assert t["model_year"] == s["model_year"]
        assert t["make"].lower() == s["make"].lower()
        for key in ("etw_lb", "target_a_lbf", "target_b_lbf_per_mph", "target_c_lbf_per_mph2"):
            # Exact: the same printed number (compared as floats so "31" equals "31.0").
            assert float(t[key]) == float(s[key]), (t["vehicle_id"], key)


def test_loaded_vehicles_carry_the_seed_road_load():
    for vehicle, s in zip(all_vehicles(), read_csv(SEED_FILE), strict=True):
        assert vehicle.a_lbf == float(s["target_a_lbf"])
        assert vehicle.b_lbf_per_mph == float(s["target_b_lbf_per_mph"])
        assert vehicle.c_lbf_per_mph2 == float(s["target_c_lbf_per_mph2"])
        # Test mass is the ETW in lb, converted once with the exact pound (1e-12: float rounding only).
        assert vehicle.test_mass_kg == pytest.approx(float(s["etw_lb"]) * KG_PER_LB, rel=1e-12)


@pytest.mark.parametrize("vehicle_id", IDS)
def test_test_mass_matches_thesis(vehicle_id):
    # Thesis Table 4.1 (docs/METHOD.md §9): test mass in kg (= EPA ETW, printed to the kg), within 0.5 kg.
    assert load_vehicle(vehicle_id).test_mass_kg == pytest.approx(TABLE_4_1_4_2[vehicle_id][0], abs=0.5)


def test_road_load_si_conversion(bmw):
    # Hand-worked: A = 31 lbf, B = 0.229 lbf/mph, C = 0.01717 lbf/mph² (EPA Test Car List, BMW i3 MY2017).
    a_n, b_n, c_n = bmw.road_load_si
    assert a_n == pytest.approx(31 * N_PER_LBF, rel=1e-12)
    assert b_n == pytest.approx(0.229 * N_PER_LBF / 0.44704, rel=1e-12)
    assert c_n == pytest.approx(0.01717 * N_PER_LBF / 0.44704**2, rel=1e-12)


def test_presets_are_table_4_6(vehicles):
    # Thesis Table 4.6 (docs/METHOD.md §9): (ME, offset W, accessory W, RF), 5 mph cutoff for all.
    table_4_6 = {
        "bmw-i3-2017": (0.920, 143, 315, 0.94),
        "chevrolet-bolt-2020": (0.977, 160, 351, 0.80),
        "ford-mach-e-sr-2021": (0.949, 650, 410, 0.94),
        "ford-mach-e-er-2021": (0.920, 246, 410, 0.94),
        "jaguar-i-pace-2019": (0.975, 790, 831, 0.94),
        "nissan-leaf-2016": (0.970, 184, 585, 0.94),
        "porsche-taycan-turbo-2020": (0.890, 900, 738, 0.94),
        "tesla-model-x-lr-2019": (0.983, 173, 343, 0.75),
    }
    for v in vehicles:
        me, off, acc, rf = table_4_6[v.vehicle_id]
        p = v.preset
        assert p.marginal_efficiency == pytest.approx(me, abs=1e-12)
        assert p.offset_w == pytest.approx(off, abs=1e-9)
        assert p.accessory_w == pytest.approx(acc, abs=1e-9)
        assert p.regen_fraction == pytest.approx(rf, abs=1e-12)
        assert p.cutoff_mph == pytest.approx(5.0, abs=1e-12)
        # The regen power limit is the motor's rated power (Table 4.1 motor kW).
        assert p.max_regen_w == pytest.approx(v.motor_kw * 1000.0, rel=1e-12)


def test_vehicle_is_frozen(bmw):
    with pytest.raises(dataclasses.FrozenInstanceError):
        bmw.test_mass_kg = 1.0
    assert dataclasses.replace(bmw, test_mass_kg=1500.0).test_mass_kg == 1500.0


# --------------------------------------------------------------------------------------
# EPA energy data: charging efficiency and DC energy per mile
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "vehicle_id", [pytest.param(v, marks=MACH_E_ER_XFAIL) if v == "ford-mach-e-er-2021" else v for v in IDS]
)
def test_charge_efficiency_matches_table_4_1(vehicle_id):
    # Thesis Table 4.1 (docs/METHOD.md §9): η_chrg = usable / recharge AC (Eq. 3.23) vs the η column,
    # within 0.3 percentage points.
    eta_pct = TABLE_4_1_4_2[vehicle_id][3]
    assert load_vehicle(vehicle_id).charge_efficiency * 100.0 == pytest.approx(eta_pct, abs=0.3)


def test_mach_e_er_charge_efficiency_is_table_rounding():
    """The Mach-E ER's printed 87.2 % lies within the rounding of its own 3-significant-figure inputs."""
    vehicle = load_vehicle("ford-mach-e-er-2021")
    # Eq. (3.23) on the printed numbers, exactly.
    assert vehicle.charge_efficiency == pytest.approx(88.5 / 102.0, rel=1e-12)
    # usable 88.5 ± 0.05 kWh, recharge 102 ± 0.5 kWh; η printed to 0.1 % (± 0.05 points).
    low = 88.45 / 102.5 * 100.0 - 0.05
    high = 88.55 / 101.5 * 100.0 + 0.05
    assert low <= 87.2 <= high


@pytest.mark.parametrize("vehicle_id", IDS)
def test_charge_efficiency_is_eq_3_23_of_the_table_energies(vehicle_id):
    _, usable, recharge, *_ = TABLE_4_1_4_2[vehicle_id]
    vehicle = load_vehicle(vehicle_id)
    assert vehicle.usable_kwh == usable
    assert vehicle.recharge_ac_kwh == recharge
    assert vehicle.charge_efficiency == pytest.approx(usable / recharge, rel=1e-12)


def test_charge_efficiency_suspect_flag(vehicles):
    # docs/METHOD.md §4: values outside 85-92 % are suspect. Of the eight, only the Jaguar (84.2 %) is outside.
    suspect = {v.vehicle_id for v in vehicles if v.charge_efficiency_suspect}
    assert suspect == {"jaguar-i-pace-2019"}


@pytest.mark.parametrize("vehicle_id", IDS)
def test_epa_mpge_and_dc_energy_match_table_4_2(vehicle_id):
    # Thesis Table 4.2 (docs/METHOD.md §9): MPGe exact as printed; DC Wh/mi = 33,700/MPGe · η_chrg
    # (Eq. 3.21-3.22) within 1 % of the printed City and Highway DC Wh/mi.
    _, _, _, _, city_mpge, city_dc, hwy_mpge, hwy_dc = TABLE_4_1_4_2[vehicle_id]
    vehicle = load_vehicle(vehicle_id)
    assert vehicle.mpge("udds") == city_mpge
    assert vehicle.mpge("hwfet") == hwy_mpge
    assert vehicle.dc_wh_per_mi("udds") == pytest.approx(city_dc, rel=0.01)
    assert vehicle.dc_wh_per_mi("hwfet") == pytest.approx(hwy_dc, rel=0.01)


def test_tesla_measured_us06_parts(tesla):
    # Thesis Table 4.7 (docs/METHOD.md §9): US06 City 81.6 MPGe / 353 DC Wh/mi, US06 Highway 94.6 / 304,
    # DC within 1 % (the thesis's η 85.4 % vs Eq. 3.23's 85.2 %).
    assert tesla.measured_cycles == ("udds", "hwfet", "us06-city", "us06-highway")
    assert tesla.mpge("us06-city") == 81.6
    assert tesla.mpge("us06-highway") == 94.6
    assert tesla.dc_wh_per_mi("us06-city") == pytest.approx(353, rel=0.01)
    assert tesla.dc_wh_per_mi("us06-highway") == pytest.approx(304, rel=0.01)


def test_no_measurement_is_none(bmw):
    assert bmw.mpge("us06") is None
    assert bmw.dc_wh_per_mi("us06-city") is None
    assert bmw.measured_cycles == ("udds", "hwfet")


def test_energy_conversions_hand_worked():
    # Eq. (3.21): 33,700 Wh/gal / 184 MPGe = 183.152... Wh/mi AC; Eq. (3.22) with η = 0.9 gives 164.837 Wh/mi DC.
    assert WH_PER_GALLON_EQUIVALENT == 33_700.0
    assert ac_wh_per_mi_from_mpge(184.0) == pytest.approx(33_700.0 / 184.0, rel=1e-15)
    assert dc_wh_per_mi_from_mpge(184.0, 0.9) == pytest.approx(33_700.0 / 184.0 * 0.9, rel=1e-15)
    assert mpge_from_dc_wh_per_mi(dc_wh_per_mi_from_mpge(184.0, 0.9), 0.9) == pytest.approx(184.0, rel=1e-14)
    assert charge_efficiency_from_energies(29.3, 32.3) == pytest.approx(29.3 / 32.3, rel=1e-15)


@pytest.mark.parametrize(("usable", "recharge"), [(0.0, 30.0), (30.0, 0.0), (-1.0, 30.0), (31.0, 30.0)])
def test_charge_efficiency_rejects_impossible_energies(usable, recharge):
    with pytest.raises(ParameterError):
        charge_efficiency_from_energies(usable, recharge)


# --------------------------------------------------------------------------------------
# Custom vehicles
# --------------------------------------------------------------------------------------


def custom(**changes):
    base = dict(
        name="test car",
        test_mass_kg=1500.0,
        a_lbf=30.0,
        b_lbf_per_mph=0.2,
        c_lbf_per_mph2=0.018,
        charge_efficiency=0.9,
        city_mpge=150.0,
        highway_mpge=120.0,
    )
    base.update(changes)
    return custom_vehicle(**base)


def test_custom_vehicle_from_mpge():
    vehicle = custom()
    assert isinstance(vehicle, Vehicle)
    assert vehicle.vehicle_id == "custom"
    assert vehicle.mpge("udds") == 150.0
    assert vehicle.mpge("hwfet") == 120.0
    assert vehicle.dc_wh_per_mi("udds") == pytest.approx(33_700.0 / 150.0 * 0.9, rel=1e-14)
    # The default preset sits inside the plausible ranges (docs/METHOD.md §5).
    for name, (low, high) in PLAUSIBLE_RANGES.items():
        assert low <= getattr(vehicle.preset, name) <= high


def test_custom_vehicle_from_dc_energy_round_trips():
    vehicle = custom(city_mpge=None, highway_mpge=None, city_dc_wh_per_mi=180.0, highway_dc_wh_per_mi=210.0)
    assert vehicle.dc_wh_per_mi("udds") == pytest.approx(180.0, rel=1e-13)
    assert vehicle.dc_wh_per_mi("hwfet") == pytest.approx(210.0, rel=1e-13)


def test_custom_vehicle_keeps_its_preset():
    preset = PowertrainParams(marginal_efficiency=0.9, offset_w=200.0, accessory_w=400.0, regen_fraction=0.8)
    assert custom(preset=preset).preset is preset


@pytest.mark.parametrize(
    "changes",
    [
        {"city_dc_wh_per_mi": 180.0},  # both MPGe and Wh/mi for City
        {"highway_mpge": None},  # Highway missing
        {"test_mass_kg": 50.0},  # below 300 kg
        {"test_mass_kg": math.nan},
        {"charge_efficiency": 1.2},
        {"c_lbf_per_mph2": -0.1},
        {"city_mpge": 5.0},  # below 10 MPGe
        {"city_mpge": "many"},
    ],
)
def test_custom_vehicle_rejects_bad_input(changes):
    with pytest.raises(ParameterError):
        custom(**changes)
