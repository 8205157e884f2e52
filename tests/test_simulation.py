"""Tests for willans_core.simulation (with roadload and powertrain, which it chains).

Three kinds (HOUSE_STYLE.md): the thesis's reference values, each citing its table and
with an explicit tolerance; hand-worked small cases; invariants (energy balance, batch
equals loop, the fast CycleSums path equals the step-by-step model), several as
hypothesis property tests.

Sources cited below: docs/METHOD.md; its §9 restates the thesis's
Tables 4.2, 4.3, 4.4, 4.6 and 4.11.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import fields, replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from willans_core.cycles import cycle_from_csv, cycle_ids, load_cycle
from willans_core.errors import ParameterError
from willans_core.powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, PowertrainParams, battery_power_w
from willans_core.roadload import BRAKE, IDLE, PROPEL, ROTATING_INERTIA_FACTOR, grade_force_n, tractive_power_w
from willans_core.sensitivity import transfer_function
from willans_core.simulation import (
    CycleSums,
    Energies,
    SimulationResult,
    cycle_sums,
    params_arrays,
    simulate,
    simulate_arrays,
    simulate_batch,
    vehicle_arrays,
    vehicle_cycle_sums,
)
from willans_core.units import G_MPS2, J_PER_WH, MPS_PER_MPH, N_PER_LBF
from willans_core.vehicles import all_vehicles, custom_vehicle, load_vehicle

#: Float-rounding tolerance for two computations of the same sum in a different order.
REL_SAME = 1e-12

# Thesis Tables 4.3/4.4 (docs/METHOD.md §9): the 2017 BMW i3 with its Table 4.6 parameters, DC Wh/mi.
# quantity: (City, Highway)
BMW_NET = {
    "tractive_net": (113, 173),
    "battery_net": (166, 201),
}
BMW_PHASES = {
    "tractive_propel": (198, 190),
    "battery_propel": (228, 215),
    "tractive_regen": (-77.3, -16.4),
    "battery_regen": (-65.2, -14.1),
    "battery_idle": (2.87, 0.03),
}
# Thesis Table 4.2 (docs/METHOD.md §9): City / Highway DC Wh/mi.
TABLE_4_2_DC = {
    "bmw-i3-2017": (166, 201),
    "chevrolet-bolt-2020": (166, 197),
    "ford-mach-e-sr-2021": (201, 226),
    "ford-mach-e-er-2021": (201, 231),
    "jaguar-i-pace-2019": (247, 274),
    "nissan-leaf-2016": (168, 205),
    "porsche-taycan-turbo-2020": (297, 284),
    "tesla-model-x-lr-2019": (218, 231),
}
CITY_HWY = ("udds", "hwfet")


def bmw_value(energies: Energies, quantity: str) -> float:
    """A Table 4.4 quantity [Wh/mi] from the model's energies."""
    tractive, battery = energies.tractive_wh_per_mi, energies.battery_wh_per_mi
    return float(
        {
            "tractive_net": tractive["net"],
            "battery_net": battery["net"],
            "tractive_propel": tractive["propel"],
            "battery_propel": battery["propel"],
            # "regen tractive energy (the wheel energy routed to the motor, P_regen)"
            "tractive_regen": tractive["regen"],
            "battery_regen": battery["brake"],
            "battery_idle": battery["idle"],
        }[quantity]
    )


def standing_cycle(seconds: int = 60):
    """A cycle that stands still for ``seconds`` s, from a CSV string of zeros."""
    rows = "\n".join(f"{t},0" for t in range(seconds + 1))
    return cycle_from_csv("time_s,speed_mph\n" + rows + "\n", name="standing")


def step_battery_j(result: SimulationResult) -> float:
    """Battery energy by the step-by-step Eq. (3.12)-(3.17) traces, over the counted steps [J]."""
    return float(result.traces["p_battery_w"] @ result.cycle.step_weight_s)


# --------------------------------------------------------------------------------------
# Reference values: the BMW i3 (Tables 4.3, 4.4), all eight vehicles (Table 4.2), α and β (Table 4.11)
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("quantity", list(BMW_NET))
@pytest.mark.parametrize("column", [0, 1], ids=CITY_HWY)
def test_bmw_net_energies_table_4_4(bmw, quantity, column):
    # Thesis Tables 4.3/4.4 (docs/METHOD.md §9): BMW i3 net tractive 113/173, net battery 166/201 Wh/mi, within 1 %.
    energies = simulate(bmw, load_cycle(CITY_HWY[column])).energies
    assert bmw_value(energies, quantity) == pytest.approx(BMW_NET[quantity][column], rel=0.01)


@pytest.mark.parametrize("quantity", list(BMW_PHASES))
@pytest.mark.parametrize("column", [0, 1], ids=CITY_HWY)
def test_bmw_phase_energies_table_4_4(bmw, quantity, column):
    # Thesis Table 4.4 (docs/METHOD.md §9): the BMW i3's phases within 2 %; the Highway idle 0.03 Wh/mi is
    # too small for a relative tolerance (printed to 0.01), so it gets an absolute 0.01 Wh/mi.
    energies = simulate(bmw, load_cycle(CITY_HWY[column])).energies
    expected = BMW_PHASES[quantity][column]
    tolerance = pytest.approx(expected, abs=0.01) if abs(expected) < 0.1 else pytest.approx(expected, rel=0.02)
    assert bmw_value(energies, quantity) == tolerance


@pytest.mark.parametrize("vehicle_id", list(TABLE_4_2_DC))
@pytest.mark.parametrize("column", [0, 1], ids=CITY_HWY)
def test_preset_net_battery_matches_table_4_2(vehicle_id, column):
    # Thesis Table 4.2 (docs/METHOD.md §9; City/Highway DC Wh/mi), with each vehicle's Table 4.6 preset,
    # within 1 % (docs/METHOD.md §9: a correct implementation "lands within about 1 %").
    vehicle = load_vehicle(vehicle_id)
    energies = simulate(vehicle, load_cycle(CITY_HWY[column])).energies
    assert float(energies.battery_net_wh_per_mi) == pytest.approx(TABLE_4_2_DC[vehicle_id][column], rel=0.01)


# Thesis Table 4.11 (docs/METHOD.md §9; eight-vehicle averages): City α 0.972, β 0.822; Highway α 0.995, β 0.995.
TABLE_4_11 = {"udds": (0.972, 0.822), "hwfet": (0.995, 0.995)}


@pytest.mark.parametrize("vehicle_id", list(TABLE_4_2_DC))
@pytest.mark.parametrize("cycle_id", CITY_HWY)
def test_alpha_beta_table_4_11(vehicle_id, cycle_id):
    # Thesis Table 4.11 (docs/METHOD.md §9): per-vehicle α and β within 0.005 of the averages.
    alpha, beta = TABLE_4_11[cycle_id]
    vehicle = load_vehicle(vehicle_id)
    energies = simulate(vehicle, load_cycle(cycle_id)).energies
    assert float(energies.alpha) == pytest.approx(alpha, abs=0.005)
    assert energies.beta == pytest.approx(beta, abs=0.005)
    # The transfer function reports the same α and β.
    tf = transfer_function(vehicle, cycle_id)
    assert tf.alpha == pytest.approx(float(energies.alpha), rel=REL_SAME)
    assert tf.beta == pytest.approx(energies.beta, rel=REL_SAME)


def test_alpha_beta_eight_vehicle_averages(vehicles):
    # Thesis Table 4.11 (docs/METHOD.md §9): the averages over the eight vehicles, within 0.005.
    for cycle_id, (alpha, beta) in TABLE_4_11.items():
        batch = simulate_batch(vehicles, load_cycle(cycle_id))
        assert float(np.mean(batch.alpha)) == pytest.approx(alpha, abs=0.005)
        assert batch.beta == pytest.approx(beta, abs=0.005)


# --------------------------------------------------------------------------------------
# Hand-worked small case
# --------------------------------------------------------------------------------------

#: Speeds 0, 2, 2, 0 m/s at t = 0..3 s: step speeds 1, 2, 1 m/s, accelerations 2, 0, -2 m/s².
TINY_CSV = "time_s,speed_mps\n0,0\n1,2\n2,2\n3,0\n"
TINY_A_N = 100.0
TINY_MASS_KG = 1000.0


@pytest.fixture(scope="module")
def tiny():
    """A 1000 kg vehicle with road load A = 100 N only, on the 3-step TINY cycle."""
    vehicle = custom_vehicle(
        name="tiny",
        test_mass_kg=TINY_MASS_KG,
        a_lbf=TINY_A_N / N_PER_LBF,
        b_lbf_per_mph=0.0,
        c_lbf_per_mph2=0.0,
        charge_efficiency=0.9,
        city_mpge=100.0,
        highway_mpge=100.0,
    )
    return vehicle, cycle_from_csv(TINY_CSV, name="tiny")


def test_tiny_tractive_power_by_hand(tiny):
    vehicle, cycle = tiny
    # F = A + m·f_i·a (Eq. 3.2-3.6) and P = F·v_avg (Eq. 3.7), f_i = 1.04:
    # step 1: (100 + 1000·1.04·2)·1 = 2180 W; step 2: 100·2 = 200 W; step 3: (100 - 2080)·1 = -1980 W.
    assert ROTATING_INERTIA_FACTOR == 1.04
    a_n, b, c = vehicle.road_load_si
    p = tractive_power_w(cycle, mass_kg=vehicle.test_mass_kg, a_n=a_n, b_n_per_mps=b, c_n_per_mps2=c)
    np.testing.assert_allclose(p, [2180.0, 200.0, -1980.0], rtol=1e-12)
    result = simulate(vehicle, cycle)
    np.testing.assert_array_equal(result.traces["phase"], [PROPEL, PROPEL, BRAKE])


def test_tiny_battery_energy_by_hand(tiny):
    vehicle, cycle = tiny
    params = PowertrainParams(
        marginal_efficiency=0.9, offset_w=100.0, accessory_w=50.0, regen_fraction=0.8, cutoff_mps=0.0
    )
    e = simulate(vehicle, cycle, params).energies
    # Propel (Eq. 3.12-3.13): 2180/0.9 + 150 and 200/0.9 + 150; brake (Eq. 3.14-3.16): 0.8·(-1980)·0.9 + 150.
    assert float(e.tractive_propel_j) == pytest.approx(2380.0, rel=1e-12)
    assert float(e.tractive_brake_j) == pytest.approx(-1980.0, rel=1e-12)
    assert float(e.tractive_regen_j) == pytest.approx(-1584.0, rel=1e-12)
    assert float(e.battery_propel_j) == pytest.approx(2380.0 / 0.9 + 300.0, rel=1e-12)
    assert float(e.battery_brake_j) == pytest.approx(-1425.6 + 150.0, rel=1e-12)
    assert float(e.battery_idle_j) == 0.0
    assert e.distance_m == pytest.approx(4.0, rel=1e-12)
    assert float(e.alpha) == pytest.approx(1.0, rel=1e-12)
    assert e.beta == 1.0
    # A 1 kW regen limit binds in step 3: P_regen = max(-1584, -1000) = -1000 W, battery -900 + 150.
    limited = simulate(vehicle, cycle, replace(params, max_regen_w=1000.0)).energies
    assert float(limited.tractive_regen_j) == pytest.approx(-1000.0, rel=1e-12)
    assert float(limited.battery_brake_j) == pytest.approx(-750.0, rel=1e-12)
    assert float(limited.alpha) == pytest.approx(1000.0 / 1584.0, rel=1e-12)
    # The default 5 mph cutoff (2.2352 m/s) is above step 3's 1 m/s: no regen, the offset still applies.
    cut = simulate(vehicle, cycle, replace(params, cutoff_mps=5 * MPS_PER_MPH)).energies
    assert float(cut.tractive_regen_j) == 0.0
    assert float(cut.battery_brake_j) == pytest.approx(150.0, rel=1e-12)


def test_grade_force_by_hand():
    # Eq. (3.1): m·g·sin θ with θ = atan(grade/100); 1000 kg on 10 %: 9806.65 · 0.1/sqrt(1.01) N.
    assert float(grade_force_n(1000.0, 10.0)) == pytest.approx(1000.0 * G_MPS2 * 0.1 / math.sqrt(1.01), rel=1e-12)
    assert float(grade_force_n(1000.0, 0.0)) == 0.0


# --------------------------------------------------------------------------------------
# Invariants
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("cycle_id", cycle_ids())
def test_phases_sum_to_net(bmw, cycle_id):
    # Eq. (3.9) and (3.20): the phase energies add up to the net, for battery and tractive.
    e = simulate(bmw, load_cycle(cycle_id)).energies
    assert float(e.tractive_net_j) == pytest.approx(float(e.tractive_propel_j + e.tractive_brake_j), rel=REL_SAME)
    assert float(e.battery_net_j) == float(e.battery_propel_j + e.battery_brake_j + e.battery_idle_j)
    t, b = e.tractive_wh_per_mi, e.battery_wh_per_mi
    assert float(t["net"]) == pytest.approx(float(t["propel"] + t["brake"]), rel=REL_SAME)
    assert float(b["net"]) == pytest.approx(float(b["propel"] + b["brake"] + b["idle"]), rel=REL_SAME)
    # Times: idle + propel + brake = duration.
    assert e.idle_s + float(e.propel_s) + float(e.brake_s) == pytest.approx(e.duration_s, rel=REL_SAME)
    # Regen at the wheel is a part of the braking energy, between it and zero.
    assert float(e.tractive_brake_j) <= float(e.tractive_regen_j) <= 0.0


@pytest.mark.parametrize("cycle_id", cycle_ids())
def test_traces_sum_to_energies(bmw, cycle_id):
    result = simulate(bmw, load_cycle(cycle_id))
    tr = result.traces
    e = result.energies
    w = result.cycle.step_weight_s
    assert step_battery_j(result) == pytest.approx(float(e.battery_net_j), rel=REL_SAME)
    assert float(tr["p_tractive_w"] @ w) == pytest.approx(float(e.tractive_net_j), rel=REL_SAME)
    assert float(tr["p_regen_w"] @ w) == pytest.approx(float(e.tractive_regen_j), rel=REL_SAME)
    # Phase by phase (Eq. 3.18-3.19).
    for code, expected in ((PROPEL, e.battery_propel_j), (BRAKE, e.battery_brake_j), (IDLE, e.battery_idle_j)):
        got = float(np.where(tr["phase"] == code, tr["p_battery_w"], 0.0) @ w)
        assert got == pytest.approx(float(expected), rel=REL_SAME, abs=1e-9)
    # Only counted steps count: US06 City and Highway split the whole US06.
    assert tr["counted"].sum() == np.count_nonzero(result.cycle.step_mask)
    for arr in tr.values():
        assert not arr.flags.writeable


def test_us06_parts_add_up_to_the_whole(bmw):
    whole = simulate(bmw, load_cycle("us06")).energies
    city = simulate(bmw, load_cycle("us06-city")).energies
    hwy = simulate(bmw, load_cycle("us06-highway")).energies
    for name in ("battery_net_j", "tractive_net_j", "tractive_regen_j"):
        assert float(getattr(city, name)) + float(getattr(hwy, name)) == pytest.approx(
            float(getattr(whole, name)), rel=REL_SAME
        )
    assert city.duration_s + hwy.duration_s == whole.duration_s


def test_results_are_read_only(udds):
    e = simulate_batch(all_vehicles(), udds)
    for f in fields(e):
        value = getattr(e, f.name)
        if isinstance(value, np.ndarray):
            assert not value.flags.writeable, f.name


@pytest.mark.parametrize("cycle_id", ["udds", "hwfet", "us06", "us06-city"])
def test_batch_of_vehicles_equals_loop(vehicles, cycle_id):
    cycle = load_cycle(cycle_id)
    batch = simulate_batch(vehicles, cycle)
    for i, vehicle in enumerate(vehicles):
        one = simulate(vehicle, cycle).energies
        for f in fields(Energies):
            got = getattr(batch, f.name)
            got = got[i] if np.ndim(got) else got
            np.testing.assert_allclose(got, getattr(one, f.name), rtol=1e-12, err_msg=f.name)
        np.testing.assert_allclose(batch.alpha[i], one.alpha, rtol=1e-12)
        np.testing.assert_allclose(batch.battery_net_wh_per_mi[i], one.battery_net_wh_per_mi, rtol=1e-12)


def test_batch_with_one_parameter_set_for_all(vehicles, hwfet):
    params = PowertrainParams(marginal_efficiency=0.9, offset_w=300.0, accessory_w=600.0, regen_fraction=0.85)
    batch = simulate_batch(vehicles, hwfet, params)
    for i, vehicle in enumerate(vehicles):
        np.testing.assert_allclose(
            batch.battery_net_j[i], simulate(vehicle, hwfet, params).energies.battery_net_j, rtol=1e-12
        )


def test_batch_rejects_mismatched_parameter_sets(vehicles, udds):
    with pytest.raises(ValueError, match="parameter sets"):
        simulate_batch(vehicles, udds, [vehicles[0].preset] * 3)


def test_batch_of_parameter_sets_equals_loop(bmw, us06):
    # A batch of parameter sets is axis 0 of simulate_arrays (HOUSE_STYLE.md: vectorised, not a loop).
    rng = np.random.default_rng(3)
    sets = [
        PowertrainParams(
            marginal_efficiency=float(rng.uniform(0.6, 1.0)),
            offset_w=float(rng.uniform(0, 1000)),
            accessory_w=float(rng.uniform(0, 1500)),
            regen_fraction=float(rng.uniform(0, 1)),
            cutoff_mps=float(rng.uniform(0, 5)),
            max_regen_w=float(rng.choice([math.inf, 20e3, 60e3])),
        )
        for _ in range(12)
    ]
    a_n, b, c = bmw.road_load_si
    batch = simulate_arrays(
        us06, mass_kg=bmw.test_mass_kg, a_n=a_n, b_n_per_mps=b, c_n_per_mps2=c, **params_arrays(sets)
    )
    assert batch.battery_net_j.shape == (12,)
    for i, p in enumerate(sets):
        one = simulate(bmw, us06, p).energies
        for name in ("battery_net_j", "battery_brake_j", "tractive_regen_j", "brake_s", "alpha"):
            np.testing.assert_allclose(np.asarray(getattr(batch, name))[i], getattr(one, name), rtol=1e-12)


def test_vehicle_arrays_shape(vehicles):
    arrays = vehicle_arrays(vehicles)
    assert set(arrays) == {"mass_kg", "a_n", "b_n_per_mps", "c_n_per_mps2"}
    for arr in arrays.values():
        assert arr.shape == (8,)


def test_standing_still_draws_only_accessory():
    # docs/METHOD.md §3 (Eq. 3.17): a step standing still draws P_accy and nothing else.
    cycle = standing_cycle(60)
    params = PowertrainParams(marginal_efficiency=0.9, offset_w=250.0, accessory_w=420.0, regen_fraction=0.9)
    result = simulate(load_vehicle("bmw-i3-2017"), cycle, params)
    e = result.energies
    assert e.duration_s == 60.0
    assert e.idle_s == 60.0
    assert e.distance_m == 0.0
    assert float(e.battery_net_j) == pytest.approx(420.0 * 60.0, rel=1e-15)
    assert float(e.battery_idle_j) == pytest.approx(420.0 * 60.0, rel=1e-15)
    assert float(e.battery_propel_j) == 0.0
    assert float(e.battery_brake_j) == 0.0
    assert float(e.tractive_net_j) == 0.0
    assert e.beta == 0.0
    assert float(e.alpha) == 1.0
    np.testing.assert_array_equal(result.traces["p_battery_w"], np.full(60, 420.0))
    np.testing.assert_array_equal(result.traces["phase"], np.full(60, IDLE))
    assert float(e.battery_kw_cycle_avg) == pytest.approx(0.42, rel=1e-15)


def test_standing_still_per_mile_is_undefined():
    # No distance: energy per mile is undefined, NaN (None in the JSON summary), and no numpy warning.
    e = simulate(load_vehicle("bmw-i3-2017"), standing_cycle(30)).energies
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert math.isnan(float(e.battery_net_wh_per_mi))
        assert all(math.isnan(float(v)) for v in e.tractive_wh_per_mi.values())
        summary = e.to_dict()
    assert summary["battery_wh_per_mi"]["net"] is None
    assert summary["battery_kw_cycle_avg"] == pytest.approx(0.315, rel=1e-12)  # the BMW's 315 W accessory load


@pytest.mark.parametrize("cycle_id", ["udds", "hwfet", "us06", "us06-highway"])
def test_lossless_powertrain_passes_tractive_energy(vehicles, cycle_id):
    # ME = 1, offset 0, RF = 1, cutoff 0 and no limit: battery = tractive + accessory × time.
    cycle = load_cycle(cycle_id)
    ideal = PowertrainParams(
        marginal_efficiency=1.0,
        offset_w=0.0,
        accessory_w=333.0,
        regen_fraction=1.0,
        cutoff_mps=0.0,
        max_regen_w=math.inf,
    )
    for vehicle in vehicles:
        e = simulate(vehicle, cycle, ideal).energies
        assert float(e.battery_net_j) == pytest.approx(float(e.tractive_net_j) + 333.0 * e.duration_s, rel=REL_SAME)
        assert float(e.alpha) == pytest.approx(1.0, rel=REL_SAME)


def test_grade_raises_energy(bmw, udds, hwfet):
    # Eq. (3.1): an uphill grade adds m·g·sin θ to the road load, so every cycle needs more energy.
    for cycle in (udds, hwfet):
        flat = simulate(bmw, cycle).energies
        hill = simulate(bmw, cycle, grade_pct=2.0).energies
        assert float(hill.tractive_net_j) > float(flat.tractive_net_j)
        assert float(hill.battery_net_j) > float(flat.battery_net_j)
        # The extra net tractive energy is exactly the grade force over the distance.
        extra = float(grade_force_n(bmw.test_mass_kg, 2.0)) * cycle.distance_m
        assert float(hill.tractive_net_j - flat.tractive_net_j) == pytest.approx(extra, rel=1e-9)
        downhill = simulate(bmw, cycle, grade_pct=-2.0).energies
        assert float(downhill.battery_net_j) < float(flat.battery_net_j)


def test_battery_power_w_matches_equations():
    # Eq. (3.12)-(3.17) on four steps: propel, brake above cutoff, brake below cutoff, idle.
    p_tr = np.array([10_000.0, -8_000.0, -1_000.0, 0.0])
    v = np.array([10.0, 10.0, 1.0, 0.0])
    moving = v > 0
    p_bat, p_regen = battery_power_w(
        p_tr,
        v,
        moving,
        marginal_efficiency=0.8,
        offset_w=200.0,
        accessory_w=300.0,
        regen_fraction=0.5,
        cutoff_mps=2.0,
        max_regen_w=3_000.0,
    )
    # By hand: regen 0.5 × (-8000 W) = -4000 W, limited to -3000 W; below the cutoff none.
    np.testing.assert_allclose(p_regen, [0.0, -3_000.0, 0.0, 0.0])
    # By hand: propel 10 000 W / 0.8 = 12 500 W, plus offset 200 W and accessory 300 W = 13 000 W;
    # regen -3000 W × 0.8 = -2400 W, plus 500 W = -1900 W; braking below the cutoff draws the 500 W moving;
    # standing still only the 300 W accessory load.
    np.testing.assert_allclose(p_bat, [13_000.0, -1_900.0, 500.0, 300.0], rtol=1e-12)


# ---- CycleSums: the fast path used by fits and sweeps equals the step-by-step model -------------------------------


@pytest.mark.parametrize("cycle_id", cycle_ids())
def test_cycle_sums_equal_step_by_step(bmw, cycle_id):
    cycle = load_cycle(cycle_id)
    p = bmw.preset
    sums = vehicle_cycle_sums(bmw, cycle, cutoff_mps=p.cutoff_mps)
    assert isinstance(sums, CycleSums)
    result = simulate(bmw, cycle, p)
    got = float(sums.battery_j(p.marginal_efficiency, p.offset_w, p.accessory_w, p.regen_fraction, p.max_regen_w))
    assert got == pytest.approx(step_battery_j(result), rel=REL_SAME)
    assert float(sums.tractive_kw) == pytest.approx(float(result.energies.tractive_kw_cycle_avg), rel=REL_SAME)
    assert sums.beta == pytest.approx(result.energies.beta, rel=REL_SAME)


def test_cycle_sums_with_a_binding_regen_limit(bmw, us06):
    # A 20 kW regen limit on US06 binds (the BMW brakes harder than that), and CycleSums applies it exactly.
    p = replace(bmw.preset, max_regen_w=20e3)
    result = simulate(bmw, us06, p)
    assert result.traces["p_regen_w"].min() == pytest.approx(-20e3, rel=1e-15)
    unlimited = simulate(bmw, us06, replace(p, max_regen_w=math.inf)).energies
    # The limit bites: more than a tenth of the regen energy is lost to it.
    assert abs(float(result.energies.tractive_regen_j)) < 0.9 * abs(float(unlimited.tractive_regen_j))
    sums = vehicle_cycle_sums(bmw, us06, cutoff_mps=p.cutoff_mps)
    got = float(sums.battery_j(p.marginal_efficiency, p.offset_w, p.accessory_w, p.regen_fraction, p.max_regen_w))
    assert got == pytest.approx(step_battery_j(result), rel=REL_SAME)
    assert float(sums.regen_j(p.regen_fraction, p.max_regen_w)) == pytest.approx(
        float(result.energies.tractive_regen_j), rel=REL_SAME
    )
    # Arrays of RF and limits in one call equal one-by-one.
    rf = np.array([0.0, 0.5, 0.94, 1.0])
    pmax = np.array([20e3, 5e3, math.inf, 0.0])
    many = sums.battery_j(p.marginal_efficiency, p.offset_w, p.accessory_w, rf, pmax)
    for i in range(rf.size):
        one = simulate(bmw, us06, replace(p, regen_fraction=float(rf[i]), max_regen_w=float(pmax[i])))
        assert float(many[i]) == pytest.approx(step_battery_j(one), rel=REL_SAME)


def test_cycle_sums_batch_of_vehicles(vehicles, us06):
    # A batch of vehicles along axis 0 (ragged braking sets are padded), with per-vehicle parameters
    # and a 20 kW limit that binds for every one of them on US06.
    sums = cycle_sums(us06, **vehicle_arrays(vehicles), cutoff_mps=5 * MPS_PER_MPH)
    arrays = params_arrays([replace(v.preset, max_regen_w=20e3) for v in vehicles])
    got = sums.battery_j(
        arrays["marginal_efficiency"],
        arrays["offset_w"],
        arrays["accessory_w"],
        arrays["regen_fraction"],
        arrays["max_regen_w"],
    )
    assert got.shape == (8,)
    for i, vehicle in enumerate(vehicles):
        result = simulate(vehicle, us06, replace(vehicle.preset, max_regen_w=20e3))
        assert result.traces["p_regen_w"].min() == pytest.approx(-20e3, rel=1e-15)
        assert float(got[i]) == pytest.approx(step_battery_j(result), rel=REL_SAME)
    # And with no limit.
    free = sums.battery_j(
        arrays["marginal_efficiency"], arrays["offset_w"], arrays["accessory_w"], arrays["regen_fraction"]
    )
    for i, vehicle in enumerate(vehicles):
        result = simulate(vehicle, us06, replace(vehicle.preset, max_regen_w=math.inf))
        assert float(free[i]) == pytest.approx(step_battery_j(result), rel=REL_SAME)


def test_cycle_sums_tiny_regen_fraction_warns_nothing(bmw, us06):
    sums = vehicle_cycle_sums(bmw, us06, cutoff_mps=bmw.preset.cutoff_mps)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        regen = float(sums.regen_j(1e-310, 20e3))
    assert regen == pytest.approx(1e-310 * float(sums.regen_active_brake_j), rel=1e-9)


# ---- Property tests -----------------------------------------------------------------------------------------------


def unit_interval(name):
    low, high = HARD_LIMITS[name]
    return st.floats(min_value=low, max_value=high, allow_nan=False, allow_infinity=False)


params_strategy = st.builds(
    PowertrainParams,
    marginal_efficiency=unit_interval("marginal_efficiency"),
    offset_w=unit_interval("offset_w"),
    accessory_w=unit_interval("accessory_w"),
    regen_fraction=unit_interval("regen_fraction"),
    cutoff_mps=unit_interval("cutoff_mps"),
    max_regen_w=st.one_of(st.just(math.inf), st.floats(min_value=0.0, max_value=500e3)),
)
vehicle_strategy = st.builds(
    custom_vehicle,
    name=st.just("random"),
    test_mass_kg=st.floats(min_value=300.0, max_value=10_000.0),
    a_lbf=st.floats(min_value=-50.0, max_value=500.0),
    b_lbf_per_mph=st.floats(min_value=-5.0, max_value=10.0),
    c_lbf_per_mph2=st.floats(min_value=0.0, max_value=1.0),
    charge_efficiency=st.floats(min_value=0.5, max_value=1.0),
    city_mpge=st.floats(min_value=10.0, max_value=500.0),
    highway_mpge=st.floats(min_value=10.0, max_value=500.0),
)
any_vehicle = st.one_of(st.sampled_from(all_vehicles()), vehicle_strategy)
built_in_cycle = st.sampled_from(cycle_ids()).map(load_cycle)
grade = st.one_of(st.just(0.0), st.floats(min_value=-30.0, max_value=30.0))
PROPERTY = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@PROPERTY
@given(vehicle=any_vehicle, cycle=built_in_cycle, params=params_strategy, grade_pct=grade)
def test_valid_inputs_give_finite_consistent_output(vehicle, cycle, params, grade_pct):
    result = simulate(vehicle, cycle, params, grade_pct=grade_pct)
    summary = result.energies.to_dict()
    flat = [summary[k] for k in ("distance_mi", "duration_s", "idle_s", "propel_s", "brake_s", "alpha", "beta")]
    flat += list(summary["tractive_wh_per_mi"].values()) + list(summary["battery_wh_per_mi"].values())
    flat += [summary["tractive_kw_cycle_avg"], summary["battery_kw_cycle_avg"]]
    assert all(math.isfinite(x) for x in flat)
    e = result.energies
    scale = abs(float(e.tractive_propel_j)) / params.marginal_efficiency + abs(float(e.tractive_brake_j))
    scale += (params.offset_w + params.accessory_w) * e.duration_s + 1.0
    # Step by step equals the regrouped sums, and the fast CycleSums path equals both.
    assert step_battery_j(result) == pytest.approx(float(e.battery_net_j), abs=1e-11 * scale)
    sums = vehicle_cycle_sums(vehicle, cycle, cutoff_mps=params.cutoff_mps, grade_pct=grade_pct)
    fast = sums.battery_j(
        params.marginal_efficiency, params.offset_w, params.accessory_w, params.regen_fraction, params.max_regen_w
    )
    assert float(fast) == pytest.approx(float(e.battery_net_j), abs=1e-11 * scale)
    # Regen never exceeds the limit and never has the wrong sign.
    assert np.all(result.traces["p_regen_w"] <= 0.0)
    assert np.all(result.traces["p_regen_w"] >= -params.max_regen_w)
    assert 0.0 <= e.beta <= 1.0


@PROPERTY
@given(
    vehicle=st.sampled_from(all_vehicles()),
    params=params_strategy,
    me=st.lists(unit_interval("marginal_efficiency"), min_size=2, max_size=2, unique=True),
)
def test_battery_energy_decreases_with_me(vehicle, params, me):
    # HWFET is propel-dominated: E_bat = E_TR+/ME + ME·E_regen + ... falls as ME rises.
    low, high = sorted(me)
    hwfet = load_cycle("hwfet")
    e_low = float(simulate(vehicle, hwfet, replace(params, marginal_efficiency=low)).energies.battery_net_j)
    e_high = float(simulate(vehicle, hwfet, replace(params, marginal_efficiency=high)).energies.battery_net_j)
    assert e_high < e_low


@PROPERTY
@given(
    vehicle=st.sampled_from(all_vehicles()),
    cycle=built_in_cycle,
    params=params_strategy,
    delta=st.floats(min_value=1.0, max_value=500.0),
)
def test_accessory_and_offset_add_linearly(vehicle, cycle, params, delta):
    # Eq. (4.3): ∂E/∂P_accy = t_cyc and ∂E/∂offset = t_moving, exactly linear.
    base = simulate(vehicle, cycle, params).energies
    acc = replace(params, accessory_w=min(params.accessory_w + delta, HARD_LIMITS["accessory_w"][1]))
    off = replace(params, offset_w=min(params.offset_w + delta, HARD_LIMITS["offset_w"][1]))
    e_acc = simulate(vehicle, cycle, acc).energies
    e_off = simulate(vehicle, cycle, off).energies
    scale = abs(float(base.battery_net_j)) + 1.0
    assert float(e_acc.battery_net_j - base.battery_net_j) == pytest.approx(
        (acc.accessory_w - params.accessory_w) * base.duration_s, abs=1e-11 * scale
    )
    assert float(e_off.battery_net_j - base.battery_net_j) == pytest.approx(
        (off.offset_w - params.offset_w) * (base.duration_s - base.idle_s), abs=1e-11 * scale
    )


@PROPERTY
@given(
    vehicle=st.sampled_from(all_vehicles()),
    cycle=built_in_cycle,
    params=params_strategy,
    rf=st.lists(unit_interval("regen_fraction"), min_size=2, max_size=2),
)
def test_more_regen_never_costs_energy(vehicle, cycle, params, rf):
    low, high = sorted(rf)
    e_low = float(simulate(vehicle, cycle, replace(params, regen_fraction=low)).energies.battery_net_j)
    e_high = float(simulate(vehicle, cycle, replace(params, regen_fraction=high)).energies.battery_net_j)
    assert e_high <= e_low + 1e-9 * abs(e_low)


@PROPERTY
@given(vehicle=st.sampled_from(all_vehicles()), params=params_strategy)
def test_plausible_parameters_draw_energy_on_udds(vehicle, params):
    # Inside the plausible ranges E_TR+/ME exceeds ME·RF·|E_TR-| (E_TR,net > 0), so the battery discharges.
    clipped = replace(
        params,
        **{name: float(np.clip(getattr(params, name), *PLAUSIBLE_RANGES[name])) for name in PLAUSIBLE_RANGES},
    )
    e = simulate(vehicle, load_cycle("udds"), clipped).energies
    assert float(e.battery_net_j) > float(e.tractive_net_j) * 0.5 > 0.0
    assert float(e.battery_net_wh_per_mi) * J_PER_WH * e.distance_mi == pytest.approx(
        float(e.battery_net_j), rel=REL_SAME
    )


def test_parameters_out_of_range_are_refused():
    with pytest.raises(ParameterError, match="marginal_efficiency"):
        PowertrainParams(marginal_efficiency=92.0, offset_w=0.0, accessory_w=0.0, regen_fraction=0.9)
    with pytest.raises(ParameterError):
        PowertrainParams(marginal_efficiency=0.9, offset_w=-1.0, accessory_w=0.0, regen_fraction=0.9)
    with pytest.raises(ParameterError):
        PowertrainParams(marginal_efficiency=0.9, offset_w=0.0, accessory_w=math.nan, regen_fraction=0.9)
    with pytest.raises(ParameterError):
        PowertrainParams(marginal_efficiency=0.9, offset_w=0.0, accessory_w=0.0, regen_fraction=0.9, max_regen_w=-1)
