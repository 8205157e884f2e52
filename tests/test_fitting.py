"""Tests for willans_core.fitting: auto-fit of the four parameters and the family of exact fits.

Sources: docs/METHOD.md §5 (tuning: four unknowns, two EPA points,
plausible ranges, the 2×2 solve for offset and accessory at fixed ME and RF) and §9
(Table 4.2's EPA data).

The strongest check of a fit is to hand it data the model itself produced for known
parameters, and see those parameters come back.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from willans_core.cycles import load_cycle
from willans_core.epa import epa_dc_wh_per_mi
from willans_core.errors import FitError, ParameterError, UnknownIdError
from willans_core.fitting import EXACT_TOLERANCE_PCT, FitFamily, FitResult, autofit, exact_fit_family
from willans_core.powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, TUNED_PARAMETERS, PowertrainParams, battery_power_w
from willans_core.roadload import tractive_power_w
from willans_core.simulation import simulate
from willans_core.units import J_PER_WH
from willans_core.vehicles import all_vehicles, custom_vehicle, load_vehicle

CITY_HWY = ("udds", "hwfet")
IDS = [v.vehicle_id for v in all_vehicles()]

#: Known parameters, deliberately off the search grids (ME step 0.0005, RF step 0.005).
KNOWN = [
    PowertrainParams(marginal_efficiency=0.91373, offset_w=312.7, accessory_w=487.3, regen_fraction=0.8612),
    PowertrainParams(marginal_efficiency=0.95617, offset_w=611.9, accessory_w=702.2, regen_fraction=0.7934),
]
#: Tolerances of a recovered parameter: the fit's grid is refined five times by a factor 5
#: (ME to about 2e-7), and offset and accessory come from an exact linear solve.
RECOVER_ABS = {"marginal_efficiency": 1e-5, "offset_w": 0.1, "accessory_w": 0.1, "regen_fraction": 1e-4}


def model_dc_wh_per_mi(vehicle, params, cycle_id) -> float:
    return float(simulate(vehicle, load_cycle(cycle_id), params).energies.battery_net_wh_per_mi)


def synthetic_vehicle(params: PowertrainParams, like: str = "bmw-i3-2017"):
    """A custom vehicle (road load and mass of ``like``) whose EPA data is the model's own output for ``params``."""
    donor = load_vehicle(like)
    params = replace(params, max_regen_w=donor.preset.max_regen_w)
    # A preset far from the truth, so nothing can leak from it into a free parameter.
    preset = replace(params, marginal_efficiency=0.97, offset_w=50.0, accessory_w=800.0, regen_fraction=0.76)
    vehicle = custom_vehicle(
        name="synthetic",
        test_mass_kg=donor.test_mass_kg,
        a_lbf=donor.a_lbf,
        b_lbf_per_mph=donor.b_lbf_per_mph,
        c_lbf_per_mph2=donor.c_lbf_per_mph2,
        charge_efficiency=0.9,
        city_dc_wh_per_mi=model_dc_wh_per_mi(donor, params, "udds"),
        highway_dc_wh_per_mi=model_dc_wh_per_mi(donor, params, "hwfet"),
        preset=preset,
    )
    return vehicle, params


# --------------------------------------------------------------------------------------
# Recovering known parameters
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("known", KNOWN, ids=["set1", "set2"])
@pytest.mark.parametrize("locked", list(itertools.combinations(TUNED_PARAMETERS, 2)), ids="+".join)
def test_autofit_recovers_known_parameters(known, locked):
    vehicle, truth = synthetic_vehicle(known)
    # The synthetic EPA data is the model's output (round trip through MPGe, Eq. 3.21-3.22).
    assert vehicle.dc_wh_per_mi("udds") == pytest.approx(model_dc_wh_per_mi(vehicle, truth, "udds"), rel=1e-12)
    locks = {name: getattr(truth, name) for name in locked}
    result = autofit(vehicle, locks=locks)
    assert result.exact
    assert result.locked == locked
    for name in TUNED_PARAMETERS:
        if name in locked:
            assert getattr(result.params, name) == getattr(truth, name)  # locked: unchanged, exactly
        else:
            assert getattr(result.params, name) == pytest.approx(getattr(truth, name), abs=RECOVER_ABS[name]), name
    for residual in result.residual_pct.values():
        assert abs(residual) < 1e-3
    # The regen limit and cutoff come from the base (the vehicle's preset), untouched.
    assert result.params.max_regen_w == vehicle.preset.max_regen_w
    assert result.params.cutoff_mps == vehicle.preset.cutoff_mps


@pytest.mark.parametrize("like", IDS)
def test_autofit_recovers_offset_and_accessory_for_every_road_load(like):
    # Lock ME and RF: offset and accessory are then the exact 2×2 solve of docs/METHOD.md §5.
    vehicle, truth = synthetic_vehicle(KNOWN[0], like=like)
    result = autofit(
        vehicle, locks={"marginal_efficiency": truth.marginal_efficiency, "regen_fraction": truth.regen_fraction}
    )
    assert result.params.offset_w == pytest.approx(truth.offset_w, abs=1e-6)
    assert result.params.accessory_w == pytest.approx(truth.accessory_w, abs=1e-6)


# --------------------------------------------------------------------------------------
# The eight thesis vehicles
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("vehicle_id", IDS)
def test_autofit_thesis_vehicles(vehicle_id):
    vehicle = load_vehicle(vehicle_id)
    result = autofit(vehicle)
    assert isinstance(result, FitResult)
    assert result.cycles == CITY_HWY
    # Residual below 0.1 % on both cycles, as the fit reports it ...
    for cycle_id in CITY_HWY:
        assert abs(result.residual_pct[cycle_id]) < 0.1
        # ... and as the full simulation with the fitted parameters confirms against EPA (Table 4.2 data).
        model = model_dc_wh_per_mi(vehicle, result.params, cycle_id)
        epa = vehicle.dc_wh_per_mi(cycle_id)
        assert model == pytest.approx(epa, rel=0.001)
        assert (model - epa) / epa * 100.0 == pytest.approx(result.residual_pct[cycle_id], abs=1e-6)
    # "plausible" means every parameter inside its docs/METHOD.md §5 range.
    inside = all(
        PLAUSIBLE_RANGES[n][0] - 1e-9 <= getattr(result.params, n) <= PLAUSIBLE_RANGES[n][1] + 1e-9
        for n in TUNED_PARAMETERS
    )
    assert result.plausible == inside
    if not result.plausible:
        assert result.binding_bounds, "a fit outside the plausible ranges must say which bounds it crossed"
    assert result.message
    assert result.family is not None


@pytest.mark.parametrize("vehicle_id", [v for v in IDS if v != "tesla-model-x-lr-2019"])
def test_autofit_is_plausible_for_seven_vehicles(vehicle_id):
    result = autofit(load_vehicle(vehicle_id))
    assert result.plausible
    assert result.exact
    assert result.family.count > 0


def test_autofit_tesla_reports_why_it_is_not_plausible(tesla):
    # The Tesla's EPA points need ME above 98 % together with RF below 75 % (the thesis's own
    # Table 4.6 fit is ME 98.3 %, RF 75 %, on the plausible edge): no exact fit is plausible.
    result = autofit(tesla)
    assert result.exact
    assert not result.plausible
    assert result.family.count == 0
    assert result.binding_bounds
    text = "; ".join(map(str, result.binding_bounds))
    assert "marginal_efficiency above its plausible range" in text
    assert "regen_fraction below its plausible range" in text
    assert result.params.marginal_efficiency > PLAUSIBLE_RANGES["marginal_efficiency"][1]
    assert result.params.regen_fraction < PLAUSIBLE_RANGES["regen_fraction"][0]
    assert "outside the plausible ranges" in result.message


# --------------------------------------------------------------------------------------
# Locks
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "locks",
    [
        {"regen_fraction": 0.9},
        {"regen_fraction": 0.95},  # at its plausible bound: a locked value is not a "binding bound"
        {"marginal_efficiency": 0.93},
        {"accessory_w": 400.0},
        {"offset_w": 120.0, "accessory_w": 350.0},
        {"marginal_efficiency": 0.92, "regen_fraction": 0.94},
    ],
    ids=lambda d: ",".join(d),
)
def test_locked_values_are_unchanged(bmw, locks):
    result = autofit(bmw, locks=locks)
    assert result.locked == tuple(locks)
    for name, value in locks.items():
        assert getattr(result.params, name) == value
    # With at most two locks the BMW still has an exact fit.
    assert result.exact
    assert all(abs(r) < EXACT_TOLERANCE_PCT for r in result.residual_pct.values())
    # A locked parameter is never reported as a binding bound.
    assert not any(b.parameter in locks for b in result.binding_bounds)


def test_lock_outside_the_plausible_range(bmw):
    # ME locked at 70 %: no exact fit exists within the hard limits (the 2×2 solve needs a negative
    # offset); the fit says so and names the free parameters it pushed to their limits, never the lock.
    result = autofit(bmw, locks={"marginal_efficiency": 0.7})
    assert result.params.marginal_efficiency == 0.7
    assert not result.exact
    assert not result.plausible
    assert result.binding_bounds
    assert not any(b.parameter == "marginal_efficiency" for b in result.binding_bounds)
    assert "no exact fit" in result.message
    family = exact_fit_family(bmw, marginal_efficiency=[0.7], regen_fraction=np.linspace(0.0, 1.0, 11))
    assert np.all(family.offset_w < 0.0)


def test_all_four_locked_is_refused(bmw):
    # Nothing is left to fit: the library says so (a degenerate fit gets a FitError saying what to change).
    p = bmw.preset
    locks = {n: getattr(p, n) for n in TUNED_PARAMETERS}
    with pytest.raises(FitError, match="unlock at least one"):
        autofit(bmw, locks=locks)


def test_repeated_cycles_are_refused(bmw):
    with pytest.raises(FitError, match="each cycle may appear once"):
        autofit(bmw, cycles=("udds", "udds"))


@pytest.mark.parametrize(
    ("locks", "match"),
    [
        ({"cutoff_mps": 1.0}, "cannot lock 'cutoff_mps'"),
        ({"offset": 100.0}, "cannot lock 'offset'"),
        ({"marginal_efficiency": 92.0}, "out of range"),
        ({"regen_fraction": math.nan}, "out of range"),
    ],
)
def test_bad_locks_are_refused(bmw, locks, match):
    with pytest.raises(ParameterError, match=match):
        autofit(bmw, locks=locks)


def test_fit_needs_two_cycles_with_data(bmw):
    with pytest.raises(FitError, match="at least 2"):
        autofit(bmw, cycles=("udds",))
    with pytest.raises(UnknownIdError, match="us06"):
        autofit(bmw, cycles=("udds", "us06"))


def test_three_point_fit_for_the_tesla(tesla):
    # docs/METHOD.md §8: re-fit with the whole US06 as a third point (least squares, no exact family).
    result = autofit(tesla, cycles=("udds", "hwfet", "us06"))
    assert result.cycles == ("udds", "hwfet", "us06")
    assert result.family is None
    for cycle_id, residual in result.residual_pct.items():
        epa = epa_dc_wh_per_mi(tesla, cycle_id)
        model = model_dc_wh_per_mi(tesla, result.params, cycle_id)
        assert (model - epa) / epa * 100.0 == pytest.approx(residual, abs=1e-6)
        # A least-squares fit of this model to three points lands within a few percent on each.
        assert abs(residual) < 5.0


# --------------------------------------------------------------------------------------
# The family of exact fits
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bmw_family():
    return exact_fit_family(load_vehicle("bmw-i3-2017"))


def test_family_shape(bmw_family):
    assert isinstance(bmw_family, FitFamily)
    assert bmw_family.marginal_efficiency.shape == (100,)
    assert bmw_family.regen_fraction.shape == (100,)
    assert bmw_family.offset_w.shape == (100, 100)
    assert bmw_family.accessory_w.shape == (100, 100)
    assert bmw_family.plausible.dtype == bool
    assert not bmw_family.offset_w.flags.writeable


def test_every_family_point_reproduces_both_epa_points(bmw, bmw_family):
    # Every (ME, RF) node with its (offset, accessory) through the per-step reference model (Eq. 3.2-3.17:
    # roadload.tractive_power_w and powertrain.battery_power_w, step by step), not the summed engine the
    # family is built with; no range checks there, so nodes outside the hard limits count too.
    a_n, b, c = bmw.road_load_si
    rf = bmw_family.regen_fraction
    for cycle_id in CITY_HWY:
        cycle = load_cycle(cycle_id)
        epa = bmw.dc_wh_per_mi(cycle_id)
        p_tr = tractive_power_w(cycle, mass_kg=bmw.test_mass_kg, a_n=a_n, b_n_per_mps=b, c_n_per_mps2=c)
        w = cycle.step_weight_s
        for i, me in enumerate(bmw_family.marginal_efficiency):
            p_bat, _ = battery_power_w(
                p_tr[None, :],
                cycle.step_speed_mps,
                cycle.moving,
                marginal_efficiency=me,
                offset_w=bmw_family.offset_w[i],
                accessory_w=bmw_family.accessory_w[i],
                regen_fraction=rf,
                cutoff_mps=bmw.preset.cutoff_mps,
                max_regen_w=bmw.preset.max_regen_w,
            )
            wh_per_mi = (p_bat @ w) / J_PER_WH / cycle.distance_mi
            np.testing.assert_allclose(wh_per_mi, epa, rtol=1e-10)


def test_family_points_inside_the_hard_limits_reproduce_both_epa_points(bmw, bmw_family):
    # A few nodes that are valid PowertrainParams but not plausible, through simulate itself.
    low_o, high_o = HARD_LIMITS["offset_w"]
    low_a, high_a = HARD_LIMITS["accessory_w"]
    valid = (
        (bmw_family.offset_w >= low_o)
        & (bmw_family.offset_w <= high_o)
        & (bmw_family.accessory_w >= low_a)
        & (bmw_family.accessory_w <= high_a)
        & ~bmw_family.plausible
    )
    ii, jj = np.nonzero(valid)
    assert ii.size >= 5
    for k in np.linspace(0, ii.size - 1, 5).astype(int):
        i, j = ii[k], jj[k]
        params = replace(
            bmw.preset,
            marginal_efficiency=float(bmw_family.marginal_efficiency[i]),
            regen_fraction=float(bmw_family.regen_fraction[j]),
            offset_w=float(bmw_family.offset_w[i, j]),
            accessory_w=float(bmw_family.accessory_w[i, j]),
        )
        for cycle_id in CITY_HWY:
            assert model_dc_wh_per_mi(bmw, params, cycle_id) == pytest.approx(bmw.dc_wh_per_mi(cycle_id), rel=1e-10)


def test_family_plausible_points_reproduce_both_epa_points(bmw, bmw_family):
    ii, jj = np.nonzero(bmw_family.plausible)
    assert ii.size > 0
    for i, j in list(zip(ii, jj, strict=True))[:: max(1, ii.size // 5)]:
        params = replace(
            bmw.preset,
            marginal_efficiency=float(bmw_family.marginal_efficiency[i]),
            regen_fraction=float(bmw_family.regen_fraction[j]),
            offset_w=float(bmw_family.offset_w[i, j]),
            accessory_w=float(bmw_family.accessory_w[i, j]),
        )
        for cycle_id in CITY_HWY:
            assert model_dc_wh_per_mi(bmw, params, cycle_id) == pytest.approx(bmw.dc_wh_per_mi(cycle_id), rel=1e-10)


@pytest.mark.parametrize("vehicle_id", IDS)
def test_family_plausible_flags_follow_the_ranges(vehicle_id):
    family = exact_fit_family(load_vehicle(vehicle_id))
    me, rf = np.meshgrid(family.marginal_efficiency, family.regen_fraction, indexing="ij")
    values = {
        "marginal_efficiency": me,
        "offset_w": family.offset_w,
        "accessory_w": family.accessory_w,
        "regen_fraction": rf,
    }
    expected = np.ones(me.shape, dtype=bool)
    for name, arr in values.items():
        low, high = PLAUSIBLE_RANGES[name]
        expected &= (arr >= low - 1e-9) & (arr <= high + 1e-9)
    np.testing.assert_array_equal(family.plausible, expected)
    ranges = family.ranges()
    assert ranges.count == int(expected.sum())
    assert ranges.total == 100 * 100
    for name, arr in values.items():
        if ranges.count:
            assert ranges.ranges[name] == [float(arr[expected].min()), float(arr[expected].max())]
        else:
            assert ranges.ranges[name] is None
    # autofit reports the same family.
    assert autofit(load_vehicle(vehicle_id)).family.count == ranges.count


def test_family_is_linear_in_offset_and_accessory(bmw):
    # docs/METHOD.md §5: at fixed (ME, RF) the two EPA points fix (offset, accessory) uniquely; a custom
    # grid gives the same numbers as the default grid at shared nodes.
    family = exact_fit_family(bmw, marginal_efficiency=[0.9, 0.92], regen_fraction=[0.94])
    assert family.offset_w.shape == (2, 1)
    params = replace(
        bmw.preset,
        marginal_efficiency=0.92,
        regen_fraction=0.94,
        offset_w=float(family.offset_w[1, 0]),
        accessory_w=float(family.accessory_w[1, 0]),
    )
    for cycle_id in CITY_HWY:
        assert model_dc_wh_per_mi(bmw, params, cycle_id) == pytest.approx(bmw.dc_wh_per_mi(cycle_id), rel=1e-10)


def test_family_needs_exactly_two_cycles(tesla):
    with pytest.raises(FitError, match="exactly 2"):
        exact_fit_family(tesla, cycles=("udds", "hwfet", "us06"))


def test_to_dict_layout(bmw, tesla):
    d = autofit(bmw).to_dict()
    assert set(d) == {
        "params",
        "cycles",
        "residual_pct",
        "plausible",
        "exact",
        "status",
        "binding_bounds",
        "locked",
        "family",
        "message",
    }
    assert set(d["family"]) == {"plausible_count", "grid_points", *TUNED_PARAMETERS}
    assert d["status"] == "exact"
    # Diagnostics are records, not sentences: the Tesla's fit names its parameters, kinds and limits.
    bounds = autofit(tesla).to_dict()["binding_bounds"]
    assert {(b["parameter"], b["kind"], b["limit"]) for b in bounds} == {
        ("marginal_efficiency", "above-plausible", PLAUSIBLE_RANGES["marginal_efficiency"][1]),
        ("regen_fraction", "below-plausible", PLAUSIBLE_RANGES["regen_fraction"][0]),
    }
