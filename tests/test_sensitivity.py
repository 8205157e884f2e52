"""Tests for willans_core.sensitivity: the transfer function (Eq. 4.3), its derivatives and sweeps.

Sources: docs/METHOD.md §7 (Eq. 4.3-4.8, the sweep ranges and the
thesis's BMW i3 sensitivity study).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from willans_core.cycles import load_cycle
from willans_core.errors import FitError, ParameterError
from willans_core.netline import model_net_line
from willans_core.powertrain import SWEEP_RANGES, TUNED_PARAMETERS, PowertrainParams
from willans_core.roadload import IDLE
from willans_core.sensitivity import (
    Sweep,
    TransferFunction,
    default_sweep_values,
    finite_difference,
    sweep,
    transfer_function,
)
from willans_core.simulation import simulate
from willans_core.vehicles import all_vehicles, load_vehicle

IDS = [v.vehicle_id for v in all_vehicles()]


# --------------------------------------------------------------------------------------
# Transfer function and derivatives
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("cycle_id", ["udds", "hwfet", "us06", "us06-city", "us06-highway"])
def test_transfer_function_equals_simulation_at_the_base(bmw, cycle_id):
    # Eq. (4.3) with α and β of this vehicle and cycle reproduces the simulated net battery power.
    tf = transfer_function(bmw, cycle_id)
    assert isinstance(tf, TransferFunction)
    p = bmw.preset
    simulated = float(simulate(bmw, load_cycle(cycle_id)).energies.battery_kw_cycle_avg)
    assert float(tf.battery_kw(p.marginal_efficiency, p.offset_w, p.accessory_w, p.regen_fraction)) == pytest.approx(
        simulated, rel=1e-12
    )
    assert tf.propel_kw > 0.0 > tf.brake_kw
    assert set(tf.to_dict()) == {"cycle", "propel_kw", "brake_kw", "alpha", "beta"}


@pytest.mark.parametrize("parameter", TUNED_PARAMETERS)
@pytest.mark.parametrize("cycle_id", ["udds", "hwfet"])
@pytest.mark.parametrize("vehicle_id", IDS)
def test_analytic_derivatives_equal_finite_differences(vehicle_id, cycle_id, parameter):
    # Eq. (4.5)-(4.8) against a central difference of the full 1 Hz simulation, within rel 1e-5.
    vehicle = load_vehicle(vehicle_id)
    analytic = transfer_function(vehicle, cycle_id).derivatives(vehicle.preset)[parameter]
    numeric = finite_difference(vehicle, cycle_id, vehicle.preset, parameter)
    assert analytic == pytest.approx(numeric, rel=1e-5)


@pytest.mark.parametrize("parameter", TUNED_PARAMETERS)
@pytest.mark.parametrize("cycle_id", ["us06", "us06-city", "us06-highway"])
def test_derivatives_on_us06_and_its_parts(bmw, cycle_id, parameter):
    analytic = transfer_function(bmw, cycle_id).derivatives(bmw.preset)[parameter]
    assert analytic == pytest.approx(finite_difference(bmw, cycle_id, bmw.preset, parameter), rel=1e-5)


def moving_share(cycle_id: str) -> float:
    """β from the raw speed trace alone: the share of counted time in steps that start or end moving.

    Independent of the core's bookkeeping: a step i..i+1 moves when either end's speed is above zero
    (its average speed is then above zero, docs/METHOD.md §3), weighted by its length in counted time.
    """
    cycle = load_cycle(cycle_id)
    v = np.asarray(cycle.speed_mps)
    dt = np.diff(np.asarray(cycle.time_s)) * np.asarray(cycle.step_mask, dtype=float)
    moving = (v[:-1] > 0.0) | (v[1:] > 0.0)
    return float(dt[moving].sum() / dt.sum())


def test_accessory_derivative_is_exactly_one(bmw):
    # docs/METHOD.md §7: ∂P/∂P_accy = 1, i.e. exactly 0.001 kW per W; ∂P/∂offset = β, the moving share of the
    # cycle, here counted from the speed trace itself. Thesis Table 4.11: β is 0.822 on UDDS and 0.995 on
    # HWFET (eight-vehicle averages, but β does not depend on the vehicle), within 0.005.
    for cycle_id, table in (("udds", 0.822), ("hwfet", 0.995), ("us06", None)):
        d = transfer_function(bmw, cycle_id).derivatives(bmw.preset)
        assert d["accessory_w"] == 0.001
        beta = moving_share(cycle_id)
        assert d["offset_w"] == pytest.approx(beta / 1000.0, rel=1e-12)
        if table is not None:
            assert beta == pytest.approx(table, abs=0.005)


def per_step_me_derivative_kw(vehicle, cycle_id: str, params) -> float:
    """∂P̄_bat/∂ME [kW] differentiated step by step from the reference traces, Eq. (3.12)-(3.17).

    A propelling step draws P_TR/ME + offset, so it contributes -P_TR/ME²; a braking step with regen
    returns P_regen·ME + offset, so it contributes P_regen; idle and regen-free steps do not depend on ME.
    """
    result = simulate(vehicle, load_cycle(cycle_id), params)
    tr, w = result.traces, result.cycle.step_weight_s
    moving = tr["phase"] != IDLE
    propel = np.where(moving & (tr["p_tractive_w"] > 0.0), tr["p_tractive_w"], 0.0)
    d_w = float((tr["p_regen_w"] - propel / params.marginal_efficiency**2) @ w)
    return d_w / result.energies.duration_s / 1000.0


@pytest.mark.parametrize("cycle_id", ["udds", "hwfet", "us06"])
def test_me_derivative_equals_the_per_step_derivative(bmw, cycle_id):
    # Eq. (4.6) from the cycle averages against the derivative of the per-step model, with the BMW's preset
    # regen limit (it does not bind on these cycles), without a limit, and at a low ME.
    p = bmw.preset
    for params in (p, replace(p, max_regen_w=math.inf), replace(p, marginal_efficiency=0.7)):
        got = transfer_function(bmw, cycle_id, params).derivatives(params)["marginal_efficiency"]
        assert got == pytest.approx(per_step_me_derivative_kw(bmw, cycle_id, params), rel=1e-12)
    # Negative, and steeper as ME falls.
    tf = transfer_function(bmw, cycle_id)
    low = tf.derivatives(replace(p, marginal_efficiency=0.6))["marginal_efficiency"]
    assert low < tf.derivatives(p)["marginal_efficiency"] < 0.0


@settings(max_examples=40, deadline=None)
@given(
    vehicle=st.sampled_from(all_vehicles()),
    cycle_id=st.sampled_from(["udds", "hwfet", "us06", "nycc", "wltc3b"]),
    me=st.floats(min_value=0.65, max_value=0.99),
    off=st.floats(min_value=0.0, max_value=1000.0),
    acc=st.floats(min_value=0.0, max_value=1500.0),
    rf=st.floats(min_value=0.05, max_value=0.99),
    parameter=st.sampled_from(TUNED_PARAMETERS),
)
def test_derivatives_property(vehicle, cycle_id, me, off, acc, rf, parameter):
    # No regen limit: the analytic derivatives are exact (Eq. 4.3 is then the model itself).
    params = PowertrainParams(
        marginal_efficiency=me, offset_w=off, accessory_w=acc, regen_fraction=rf, max_regen_w=math.inf
    )
    analytic = transfer_function(vehicle, cycle_id, params).derivatives(params)[parameter]
    numeric = finite_difference(vehicle, cycle_id, params, parameter)
    assert analytic == pytest.approx(numeric, rel=1e-5, abs=1e-9)


def test_finite_difference_rejects_unknown_parameter(bmw):
    with pytest.raises(ParameterError, match="unknown parameter"):
        finite_difference(bmw, "udds", bmw.preset, "cutoff_mps")


# --------------------------------------------------------------------------------------
# Sweeps
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bmw_sweeps():
    bmw = load_vehicle("bmw-i3-2017")
    return {parameter: sweep(bmw, parameter) for parameter in TUNED_PARAMETERS}


def test_default_sweep_ranges():
    # docs/METHOD.md §7: ME 60-100 %, offset 0-1000 W, accessory 0-1500 W, RF 75-100 %.
    assert SWEEP_RANGES == {
        "marginal_efficiency": (0.60, 1.00),
        "offset_w": (0.0, 1000.0),
        "accessory_w": (0.0, 1500.0),
        "regen_fraction": (0.75, 1.00),
    }
    for parameter, (low, high) in SWEEP_RANGES.items():
        values = default_sweep_values(parameter, points=11)
        assert values[0] == low and values[-1] == high and values.size == 11


#: Physics says: battery power falls with ME and RF, rises with offset and accessory load.
DIRECTION = {"marginal_efficiency": -1, "offset_w": +1, "accessory_w": +1, "regen_fraction": -1}


@pytest.mark.parametrize("parameter", TUNED_PARAMETERS)
def test_sweeps_are_monotone(bmw_sweeps, parameter):
    s = bmw_sweeps[parameter]
    assert isinstance(s, Sweep)
    for cycle_id in s.cycles:
        steps = np.diff(s.battery_kw[cycle_id])
        assert np.all(DIRECTION[parameter] * steps > 0.0), (parameter, cycle_id)


@pytest.mark.parametrize("vehicle_id", IDS)
@pytest.mark.parametrize("parameter", TUNED_PARAMETERS)
def test_sweeps_are_monotone_for_every_vehicle(vehicle_id, parameter):
    s = sweep(load_vehicle(vehicle_id), parameter, cycles=("udds", "hwfet", "us06"))
    for cycle_id in s.cycles:
        assert np.all(DIRECTION[parameter] * np.diff(s.battery_kw[cycle_id]) > 0.0)


@pytest.mark.parametrize("parameter", TUNED_PARAMETERS)
def test_linear_formula_equals_exact_sweep_without_a_binding_limit(bmw_sweeps, parameter):
    # With no power limit binding, α does not depend on ME or RF, so Eq. (4.3) is the model exactly.
    s = bmw_sweeps[parameter]
    for cycle_id in s.cycles:
        np.testing.assert_allclose(s.linear_battery_kw[cycle_id], s.battery_kw[cycle_id], rtol=1e-12)


def test_linear_formula_departs_when_the_limit_binds(bmw):
    # A 20 kW regen limit binds on US06; the exact sweep sees it, Eq. (4.3) with α held does not.
    params = replace(bmw.preset, max_regen_w=20e3)
    s = sweep(bmw, "regen_fraction", [0.5, params.regen_fraction, 1.0], params, cycles=("hwfet", "us06"))
    exact, linear = s.battery_kw["us06"], s.linear_battery_kw["us06"]
    assert exact[1] == pytest.approx(linear[1], rel=1e-12)  # at the base, α is the base's
    assert exact[2] > linear[2]  # more RF, but the limit caps the capture: more battery energy than linear
    assert exact[0] < linear[0]  # less RF, fewer steps limited: less than linear
    # Exact values equal the full simulation.
    for value, got in zip(s.values, exact, strict=True):
        sim = simulate(bmw, load_cycle("us06"), replace(params, regen_fraction=float(value)))
        assert got == pytest.approx(float(sim.energies.battery_kw_cycle_avg), rel=1e-12)


def test_sweep_values_equal_the_simulation(bmw_sweeps, bmw):
    for parameter, s in bmw_sweeps.items():
        for k in (0, 17, 40):
            value = float(s.values[k])
            params = replace(bmw.preset, **{parameter: value})
            for cycle_id in s.cycles:
                sim = float(simulate(bmw, load_cycle(cycle_id), params).energies.battery_kw_cycle_avg)
                assert s.battery_kw[cycle_id][k] == pytest.approx(sim, rel=1e-12)


def test_bmw_me_sweep_is_convex(bmw_sweeps):
    # The thesis's BMW i3 study: the ME response is non-linear (1/ME), convex, steepest at low ME.
    s = bmw_sweeps["marginal_efficiency"]
    for cycle_id in s.cycles:
        second = np.diff(s.battery_kw[cycle_id], 2)
        assert np.all(second > 0.0)
        first = np.diff(s.battery_kw[cycle_id])
        assert abs(first[0]) > 2 * abs(first[-1])  # clearly not a straight line


def test_bmw_offset_slope_is_beta(bmw, bmw_sweeps):
    # The thesis's BMW i3 study: battery power rises with offset at slope β (Eq. 4.5), per cycle.
    # β is counted from the speed trace (moving_share), not taken from the core.
    s = bmw_sweeps["offset_w"]
    for cycle_id in s.cycles:
        slope_kw_per_w = np.diff(s.battery_kw[cycle_id]) / np.diff(s.values)
        np.testing.assert_allclose(slope_kw_per_w * 1000.0, moving_share(cycle_id), rtol=1e-9)


def test_bmw_accessory_and_rf_slopes(bmw, bmw_sweeps):
    # Accessory: slope exactly 1 W/W. RF: slope α·P̄_TR-·ME (Eq. 4.8), constant without a binding limit.
    s = bmw_sweeps["accessory_w"]
    for cycle_id in s.cycles:
        np.testing.assert_allclose(np.diff(s.battery_kw[cycle_id]) / np.diff(s.values) * 1000.0, 1.0, rtol=1e-9)
    # The RF slope from the per-step reference: each regen step returns RF·P_TR·ME, so the slope is
    # ME·Σ P_regen/RF over the cycle time (the preset's limit does not bind on these cycles).
    s = bmw_sweeps["regen_fraction"]
    p = bmw.preset
    for cycle_id in s.cycles:
        result = simulate(bmw, load_cycle(cycle_id), p)
        regen_at_rf_1_kw = float(result.traces["p_regen_w"] @ result.cycle.step_weight_s) / p.regen_fraction
        expected = p.marginal_efficiency * regen_at_rf_1_kw / result.energies.duration_s / 1000.0
        np.testing.assert_allclose(np.diff(s.battery_kw[cycle_id]) / np.diff(s.values), expected, rtol=1e-9)


def test_sweep_moves_the_model_net_line(bmw, bmw_sweeps):
    line = model_net_line(bmw)
    for parameter, s in bmw_sweeps.items():
        assert s.base_marginal_efficiency_net == pytest.approx(line.marginal_efficiency_net, rel=1e-12)
        assert s.base_offset_net_kw == pytest.approx(line.offset_net_kw, rel=1e-12)
        # At each swept value the moved line equals the model line with that value.
        k = 25
        moved = model_net_line(bmw, replace(bmw.preset, **{parameter: float(s.values[k])}))
        assert s.marginal_efficiency_net[k] == pytest.approx(moved.marginal_efficiency_net, rel=1e-12)
        assert s.offset_net_kw[k] == pytest.approx(moved.offset_net_kw, rel=1e-12, abs=1e-12)
    # Accessory moves every cycle equally: it shifts the offset only (docs/METHOD.md §5).
    acc = bmw_sweeps["accessory_w"]
    np.testing.assert_allclose(acc.marginal_efficiency_net, acc.base_marginal_efficiency_net, rtol=1e-10)
    np.testing.assert_allclose(np.diff(acc.offset_net_kw) / np.diff(acc.values) * 1000.0, 1.0, rtol=1e-9)


def test_change_is_zero_at_the_base(bmw):
    s = sweep(bmw, "marginal_efficiency", [0.7, bmw.preset.marginal_efficiency, 0.99])
    for cycle_id in s.cycles:
        assert s.change_kw(cycle_id)[1] == pytest.approx(0.0, abs=1e-12)
    rows = s.as_rows()
    assert len(rows) == 3 * 2
    assert set(rows[0]) == {
        "value",
        "cycle",
        "battery_kw_cycle_avg",
        "change_kw",
        "marginal_efficiency_net",
        "offset_net_kw",
    }
    assert not s.values.flags.writeable


def test_single_cycle_sweep_has_no_silent_nan(bmw):
    # A sweep of one cycle is a fair request (the battery powers are well defined), but a net line needs
    # two points: the core should refuse it (FitError) or leave the line out, not divide 0 by 0.
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            s = sweep(bmw, "regen_fraction", [0.8, 0.9], cycles=("us06",))
        except FitError:
            return
    assert np.all(np.isfinite(s.battery_kw["us06"]))
    if s.marginal_efficiency_net is not None:
        assert not np.any(np.isnan(np.asarray(s.marginal_efficiency_net, dtype=float)))


@pytest.mark.parametrize(
    ("parameter", "values", "match"),
    [
        ("cutoff_mps", None, "unknown parameter"),
        ("marginal_efficiency", [92.0], "out of range"),
        ("regen_fraction", [0.5, math.nan], "out of range"),
        ("offset_w", [-1.0], "out of range"),
    ],
)
def test_sweep_rejects_bad_input(bmw, parameter, values, match):
    with pytest.raises(ParameterError, match=match):
        sweep(bmw, parameter, values)
