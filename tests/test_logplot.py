"""willans_core.logplot: what the Real-world logs page draws, against hand-worked values.

The line's slopes are Eq. (3.12)-(3.16) (1/ME propelling, ME·RF braking); the cold curve is the cold term of
willans_core.logfit, k_cold·max(T_ref − T, 0). Tolerances are float rounding (1e-12 relative).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from willans_core.logfit import LogParams, predict_trip
from willans_core.logplot import cold_curve_kw, fitted_lines_kw, mean_cold_w, operating_points, trip_temperature_c
from willans_core.logs import read_log
from willans_core.powertrain import PowertrainParams
from willans_core.vehicles import load_vehicle

PARAMS = LogParams(
    powertrain=PowertrainParams(
        marginal_efficiency=0.9,
        offset_w=400.0,
        accessory_w=300.0,
        regen_fraction=0.8,
        cutoff_mps=2.2352,
        max_regen_w=math.inf,
    ),
    cold_w_per_k=100.0,
    cold_reference_c=20.0,
)


def test_the_fitted_line_rises_by_one_over_me_and_falls_by_me_rf_lifted_by_the_cold_term():
    lines = fitted_lines_kw(PARAMS, -30_000.0, 60_000.0, cold_w=500.0)
    slope_propel = np.diff(lines["propel_y_kw"]) / np.diff(lines["propel_x_kw"])
    slope_brake = np.diff(lines["brake_y_kw"]) / np.diff(lines["brake_x_kw"])
    np.testing.assert_allclose(slope_propel, 1 / 0.9, rtol=1e-12)
    np.testing.assert_allclose(slope_brake, 0.9 * 0.8, rtol=1e-12)
    # At P_TR = 0 both lines meet at offset + accessory + the cold lift: 0.4 + 0.3 + 0.5 kW.
    assert lines["propel_y_kw"][0] == pytest.approx(1.2, rel=1e-12)
    assert lines["brake_y_kw"][-1] == pytest.approx(1.2, rel=1e-12)


def test_the_cold_curve_is_zero_above_the_reference_and_k_per_kelvin_below():
    curve = cold_curve_kw(PARAMS, -10.0, 30.0, points=41)  # 1 K steps
    temps, extra = curve["temperature_c"], curve["extra_kw"]
    assert np.all(extra[temps >= 20.0] == 0.0)
    assert extra[temps == -10.0][0] == pytest.approx(100.0 * 30.0 / 1000.0, rel=1e-12)  # 30 K below 20 °C: 3 kW
    np.testing.assert_allclose(np.diff(extra[temps <= 20.0]), -0.1, rtol=1e-12)


def test_operating_points_split_a_trip_into_standing_propelling_and_braking():
    rows = ["time_s,speed_kmh,battery_power_kw,battery_temperature_degc"]
    speeds = [0, 0, 10, 20, 30, 30, 20, 10, 0, 0]
    rows += [f"{t},{v},{5 if 0 < v else 0.3},{10}" for t, v in enumerate(speeds)]
    log = read_log("\n".join(rows), name="hand.csv")
    vehicle = load_vehicle("bmw-i3-2017")
    pts = operating_points(predict_trip(log, vehicle, PARAMS))
    assert pts["phase"].tolist()[:2] == [0, 1]  # standing, then accelerating
    assert 2 in pts["phase"].tolist()  # the deceleration brakes
    assert np.all((pts["tractive_kw"] >= 0) == (pts["phase"] != 2))
    np.testing.assert_allclose(pts["hvac_kw"], 0.0)  # no HVAC column: P_bat − P_HVAC is P_bat
    # Battery at 10 °C throughout: the mean cold term is k·(20 − 10) = 1 kW.
    assert trip_temperature_c(log) == pytest.approx(10.0)
    assert mean_cold_w(log, PARAMS) == pytest.approx(1000.0, rel=1e-12)
