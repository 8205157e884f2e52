"""The one energy engine (CycleSums) against the per-step reference kernel, and the one fit engine.

The reference is Eq. (3.12)-(3.17) step by step (``powertrain.battery_power_w``) summed over the
counted steps with their Δt, an independent evaluation of the same equations; the engine regroups
the sums (docs/METHOD.md §3). Tolerance: relative 1e-9 (float rounding of sums over ≤ 1,370 steps).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from willans_core import autofit, fit_vehicles, load_cycle, load_vehicle, simulate, vehicle_ids
from willans_core.fitting import FitProblem, fit_problem
from willans_core.powertrain import PowertrainParams, battery_power_w
from willans_core.roadload import tractive_power_w
from willans_core.simulation import cycle_sums, simulate_arrays, vehicle_arrays
from willans_core.units import MPS_PER_MPH

CYCLES = ("udds", "hwfet", "us06", "us06-city", "us06-highway", "nycc")


def reference_battery_j(vehicle_si: dict, cycle, p: PowertrainParams) -> tuple[float, float]:
    """(net battery energy, regen energy) [J] from the per-step kernel."""
    p_tr = tractive_power_w(cycle, **vehicle_si)
    p_bat, p_regen = battery_power_w(p_tr, cycle.step_speed_mps, cycle.moving, **p.as_dict())
    w = cycle.step_weight_s
    return float(p_bat @ w), float(p_regen @ w)


vehicles_si = st.fixed_dictionaries(
    {
        "mass_kg": st.floats(800.0, 3500.0),
        "a_n": st.floats(50.0, 700.0),
        "b_n_per_mps": st.floats(-5.0, 30.0),
        "c_n_per_mps2": st.floats(0.2, 1.2),
    }
)
params = st.builds(
    PowertrainParams,
    marginal_efficiency=st.floats(0.6, 1.0),
    offset_w=st.floats(0.0, 2000.0),
    accessory_w=st.floats(0.0, 3000.0),
    regen_fraction=st.floats(0.0, 1.0),
    cutoff_mps=st.floats(0.0, 30.0 * MPS_PER_MPH),
    # From a limit that binds on most braking steps to none at all.
    max_regen_w=st.one_of(st.floats(1000.0, 200_000.0), st.just(math.inf)),
)


@settings(max_examples=150)
@given(vehicle=vehicles_si, p=params, cycle_id=st.sampled_from(CYCLES))
def test_engine_equals_the_per_step_kernel(vehicle, p, cycle_id):
    cycle = load_cycle(cycle_id)
    expected_bat, expected_regen = reference_battery_j(vehicle, cycle, p)
    energies = simulate_arrays(cycle, **vehicle, **p.as_dict())
    assert energies.battery_net_j == pytest.approx(expected_bat, rel=1e-9, abs=1e-6)
    assert energies.tractive_regen_j == pytest.approx(expected_regen, rel=1e-9, abs=1e-6)


@settings(max_examples=40)
@given(
    vehicles=st.lists(vehicles_si, min_size=2, max_size=6),
    p=params,
    rf=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=5),
    cycle_id=st.sampled_from(CYCLES),
)
def test_batched_sums_equal_the_kernel_per_vehicle(vehicles, p, rf, cycle_id):
    # A batch of vehicles (axis 0), a grid of RF values per vehicle, and a limit that may bind on some.
    cycle = load_cycle(cycle_id)
    arrays = {k: np.array([v[k] for v in vehicles]) for k in vehicles[0]}
    sums = cycle_sums(cycle, **arrays, cutoff_mps=p.cutoff_mps)
    rf_grid = np.array(rf)[:, None] * np.ones(len(vehicles))  # (len(rf), vehicles): vehicles trailing
    got = sums.regen_j(rf_grid, p.max_regen_w)
    for j, v in enumerate(vehicles):
        for i, r in enumerate(rf):
            _, expected = reference_battery_j(v, cycle, replace(p, regen_fraction=r))
            assert got[i, j] == pytest.approx(expected, rel=1e-9, abs=1e-6)


def test_a_binding_limit_is_exercised():
    # Guard for the tests above: with the BMW on US06 and a 20 kW limit the limit binds.
    bmw = load_vehicle("bmw-i3-2017")
    p = replace(bmw.preset, max_regen_w=20e3)
    res = simulate(bmw, load_cycle("us06"), p)
    assert res.traces["p_regen_w"].min() == pytest.approx(-20e3)
    unlimited = simulate(bmw, load_cycle("us06"), replace(p, max_regen_w=math.inf))
    assert res.energies.tractive_regen_j > unlimited.energies.tractive_regen_j + 1e5  # less regen [J]


@pytest.mark.parametrize("max_regen_w", [math.inf, 30e3, 12e3])
def test_the_fleet_fit_is_autofit_on_many_vehicles(max_regen_w):
    # One engine: a batch of the eight thesis vehicles, each with a regen limit that binds (or none),
    # gives exactly the single-vehicle autofit of each.
    vehicles = [load_vehicle(v) for v in vehicle_ids()]
    vehicles = [replace(v, preset=replace(v.preset, max_regen_w=max_regen_w)) for v in vehicles]
    batch = fit_vehicles(vehicles)
    for i, v in enumerate(vehicles):
        single = autofit(v, with_family=False)
        for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"):
            assert batch[name][i] == pytest.approx(getattr(single.params, name), rel=1e-12, abs=1e-9), (v.name, name)
        assert bool(batch["exact"][i]) == single.exact
        assert bool(batch["plausible"][i]) == single.plausible


def test_fit_engine_with_three_cycles_and_locks():
    tesla = load_vehicle("tesla-model-x-lr-2019")
    cycles = ("udds", "hwfet", "us06")
    locks = {"regen_fraction": 0.8}
    batch = fit_problem(FitProblem.for_vehicles([tesla, tesla], cycles), locks=locks)
    single = autofit(tesla, cycles=cycles, locks=locks)
    assert single.status == "least-squares"
    assert np.all(batch["regen_fraction"] == 0.8)
    for name in ("marginal_efficiency", "offset_w", "accessory_w"):
        assert batch[name] == pytest.approx([getattr(single.params, name)] * 2, rel=1e-12)


def test_fit_hits_targets_made_by_the_model():
    # Hand-made data: the EPA targets are the model's own energies at known plausible parameters, with RF
    # at the preferred 0.94, so the pick must return those parameters (the family contains them).
    bmw = load_vehicle("bmw-i3-2017")
    truth = replace(bmw.preset, marginal_efficiency=0.91, offset_w=300.0, accessory_w=500.0, regen_fraction=0.94)
    target = [[simulate(bmw, load_cycle(c), truth).energies.battery_net_j for c in ("udds", "hwfet")]]
    fit = fit_vehicles([bmw], target_j=target)
    assert fit["exact"][0]
    assert fit["regen_fraction"][0] == pytest.approx(0.94)
    # Two points leave a ridge: the pick is the one closest to the plausible middle, on the family.
    arrays = vehicle_arrays([bmw])
    for k, c in enumerate(("udds", "hwfet")):
        e = simulate_arrays(
            load_cycle(c),
            **arrays,
            marginal_efficiency=fit["marginal_efficiency"],
            offset_w=fit["offset_w"],
            accessory_w=fit["accessory_w"],
            regen_fraction=fit["regen_fraction"],
            cutoff_mps=truth.cutoff_mps,
            max_regen_w=truth.max_regen_w,
        )
        assert e.battery_net_j[0] == pytest.approx(target[0][k], rel=1e-9)
