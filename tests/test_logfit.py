"""The Willans line fitted to logged drives (willans_core.logfit), and grade from elevation.

Synthetic trips made from known parameters are recovered to 1e-6; the fit's sums agree with a plain
per-second numpy least squares; the engine's trip energy equals the per-step kernel's; and on the
shared TUM BMW i3 trips (DOI 10.21227/6jr9-5235) the leave-one-trip-out errors meet the targets of
the real-world issue (winter median |error| ≤ 5 %, p90 ≤ 10 %, median R² ≥ 0.95).
"""

from __future__ import annotations

import glob
import math

import numpy as np
import pytest
from support import REPO_ROOT

from willans_core.logfit import LogParams, design, fit_logs, fit_sums, predict_trip, trip_sums
from willans_core.logs import TripLog, read_log
from willans_core.powertrain import PowertrainParams
from willans_core.roadload import elevation_grade_sin
from willans_core.units import G_MPS2
from willans_core.vehicles import load_vehicle

TUM = REPO_ROOT / "assets" / "real_world" / "tum_bmw_i3"
I3 = "epa-2014-bmx-vx51000-0"  # the TUM car: 2014 BMW i3 BEV (60 Ah)


@pytest.fixture(scope="module")
def i3():
    return load_vehicle(I3)


def _drive(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    accel = np.clip(np.convolve(rng.normal(0, 0.6, n), np.ones(8) / 8, mode="same"), -2.5, 2.0)
    v = np.zeros(n)
    for k in range(1, n):
        v[k] = min(max(v[k - 1] + accel[k], 0.0), 30.0)
    return v


def _synthetic_trip(vehicle, params: LogParams, *, seed: int, temp_c: float, n: int = 900, hill_m: float = 40.0):
    v = _drive(n, seed)
    t = np.arange(n, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]))])
    elevation = 500 + hill_m * np.sin(2 * np.pi * s / 3000.0)
    hvac = 800 + 300 * np.sin(t / 50.0)
    temp = temp_c + 3 * np.sin(t / 200.0)
    base = TripLog(
        name=f"syn{seed}",
        time_s=t,
        speed_mps=v,
        battery_power_w=np.zeros(n),
        elevation_m=elevation,
        hvac_w=hvac,
        battery_temp_c=temp,
    )
    model = predict_trip(base, vehicle, params).p_predicted_w  # per step
    p = np.empty(n)
    p[0] = model[0]
    for k in range(1, n):  # samples whose step means are the model's step powers
        p[k] = 2 * model[k - 1] - p[k - 1]
    return TripLog(
        name=base.name,
        time_s=t,
        speed_mps=v,
        battery_power_w=p,
        elevation_m=elevation,
        hvac_w=hvac,
        battery_temp_c=temp,
    )


TRUE = {"marginal_efficiency": 0.9, "regen_fraction": 0.8, "offset_w": 300.0, "accessory_w": 400.0}


def _params(**over):
    values = {**TRUE, **{k: v for k, v in over.items() if k != "cold_w_per_k"}}
    return LogParams(powertrain=PowertrainParams(**values), cold_w_per_k=over.get("cold_w_per_k", 90.0))


def _check(fitted: LogParams, truth: LogParams, tol=1e-6):
    for name in ("marginal_efficiency", "regen_fraction", "offset_w", "accessory_w", "cold_w_per_k"):
        got, want = fitted.value(name), truth.value(name)
        assert got == pytest.approx(want, rel=tol, abs=tol), name


def test_fit_recovers_known_parameters_to_1e6(i3):
    truth = _params()
    trips = [_synthetic_trip(i3, truth, seed=s, temp_c=tc) for s, tc in ((1, 5.0), (2, 25.0), (3, 12.0))]
    report = fit_logs(trips, i3, resamples=20)
    _check(report.fit.params, truth)
    assert report.fit.bounds == ()
    for trip in report.trips:
        assert trip.error_pct == pytest.approx(0.0, abs=1e-6) and trip.r2 == pytest.approx(1.0, abs=1e-9)


def test_fit_at_a_bound_and_with_a_lock_recovers_the_rest(i3):
    truth = _params(accessory_w=0.0)
    trips = [_synthetic_trip(i3, truth, seed=s, temp_c=tc) for s, tc in ((4, 0.0), (5, 22.0))]
    total = trip_sums(trips[0], i3) + trip_sums(trips[1], i3)
    fit = fit_sums(total, base=i3.preset)
    _check(fit.params, truth)
    locked = fit_sums(total, base=i3.preset, locks={"marginal_efficiency": 0.9})
    _check(locked.params, truth)
    assert [(h.name, h.kind) for h in locked.bounds] == [("marginal_efficiency", "locked"), ("accessory_w", "lower")]


def test_sums_equal_a_plain_per_second_least_squares(i3):
    logs = [read_log((TUM / "1hz" / f"Trip{k}.csv").read_bytes(), name=k) for k in ("B05", "B11", "A09")]
    rows = [design(log, i3) for log in logs]
    x = np.vstack([r[0] for r in rows])
    y = np.concatenate([r[1] for r in rows])
    theta_np = np.linalg.lstsq(x, y, rcond=None)[0]  # the baseline: numpy lstsq on every second
    total = trip_sums(logs[0], i3) + trip_sums(logs[1], i3) + trip_sums(logs[2], i3)
    theta = np.linalg.solve(total.xtx, total.xty)
    np.testing.assert_allclose(theta, theta_np, rtol=1e-9)


def test_engine_energy_equals_the_per_step_kernel_with_and_without_a_regen_limit(i3):
    log = read_log((TUM / "1hz" / "TripB03.csv").read_bytes(), name="B03")
    for limit in (math.inf, 20_000.0):
        params = LogParams(powertrain=PowertrainParams(**TRUE, max_regen_w=limit), cold_w_per_k=50.0)
        pred = predict_trip(log, i3, params)
        trace_wh = float(pred.p_predicted_w @ log.cycle.dt_s) / 3600.0
        assert pred.energy_engine_wh == pytest.approx(trace_wh, rel=1e-12)


def test_hvac_and_cold_add_their_energy_exactly(i3):
    log = read_log((TUM / "1hz" / "TripB03.csv").read_bytes(), name="B03")
    warm = predict_trip(log, i3, LogParams(powertrain=i3.preset)).result.predicted_wh
    bare = TripLog(
        name="bare",
        time_s=log.time_s,
        speed_mps=log.speed_mps,
        battery_power_w=log.battery_power_w,
        elevation_m=log.elevation_m,
    )
    no_hvac = predict_trip(bare, i3, LogParams(powertrain=i3.preset)).result.predicted_wh
    hvac_wh = float(np.sum(0.5 * (log.hvac_w[1:] + log.hvac_w[:-1]))) / 3600.0
    assert warm - no_hvac == pytest.approx(hvac_wh, rel=1e-12)
    cold = predict_trip(log, i3, LogParams(powertrain=i3.preset, cold_w_per_k=100.0)).result.predicted_wh
    kelvin = np.maximum(20.0 - 0.5 * (log.battery_temp_c[1:] + log.battery_temp_c[:-1]), 0.0)
    assert cold - warm == pytest.approx(100.0 * kelvin.sum() / 3600.0, rel=1e-12)


def test_grade_of_a_constant_ramp_and_a_hill_from_rounded_noisy_elevation():
    v = np.full(1201, 15.0)  # 18 km at 15 m/s
    t = np.arange(v.size, dtype=float)
    s = 15.0 * t
    rng = np.random.default_rng(0)
    ramp = np.round(0.05 * s + rng.normal(0, 0.3, s.size))  # 5 % ramp, logged to whole metres with noise
    sin = elevation_grade_sin(t, v, ramp)
    interior = slice(60, -60)
    assert np.mean(sin[interior]) == pytest.approx(math.sin(math.atan(0.05)), abs=5e-4)
    assert np.max(np.abs(sin[interior] - 0.05)) < 0.01
    hill = 60.0 * np.sin(2 * np.pi * s / 6000.0)  # ±60 m over 6 km: grade up to 6.3 %
    sin_h = elevation_grade_sin(t, v, np.round(hill))
    true = np.gradient(hill, s)[1:]
    assert np.sqrt(np.mean((sin_h[interior] - true[interior]) ** 2)) < 0.003
    climb = float(np.sum(sin_h * 15.0))  # Σ sin θ · v · Δt = Δh of the smoothed profile
    assert climb == pytest.approx(hill[-1] - hill[0], abs=1.0)


def test_stops_add_no_grade_energy():
    v = np.concatenate([np.full(100, 10.0), np.zeros(100), np.full(100, 10.0)])
    t = np.arange(v.size, dtype=float)
    elevation = 500 + np.random.default_rng(1).normal(0, 1.0, v.size)  # noise while standing still
    sin = elevation_grade_sin(t, v, elevation)
    assert np.all(sin[101:199] == 0.0)
    assert G_MPS2 * float(np.sum(np.abs(sin) * 0.5 * (v[1:] + v[:-1]))) < 9.81 * 10  # under 10 m of climb equivalent


def test_a_log_without_temperature_is_fitted_with_the_warm_model(i3):
    truth = _params(cold_w_per_k=0.0)
    trips = [_synthetic_trip(i3, truth, seed=s, temp_c=25) for s in (6, 7)]
    warm = [
        TripLog(
            name=t.name,
            time_s=t.time_s,
            speed_mps=t.speed_mps,
            battery_power_w=t.battery_power_w,
            elevation_m=t.elevation_m,
            hvac_w=t.hvac_w,
        )
        for t in trips
    ]
    fit = fit_logs(warm, i3, resamples=5).fit
    assert ("cold_w_per_k", "unidentified") in [(h.name, h.kind) for h in fit.bounds]
    _check(fit.params, truth)


@pytest.fixture(scope="module")
def tum_report(i3):
    logs = [
        read_log(open(f, "rb").read(), name=f.rsplit("/", 1)[-1]) for f in sorted(glob.glob(str(TUM / "1hz" / "*.csv")))
    ]
    return fit_logs(logs, i3)


def test_tum_winter_leave_one_trip_out_meets_the_targets(tum_report):
    loo = [t for t in tum_report.leave_one_out if t.name.startswith("TripB")]
    assert len(loo) == 15  # PROVENANCE.md: the 15 shared winter trips
    abs_err = np.abs([t.error_pct for t in loo])
    assert np.median(abs_err) <= 5.0
    assert np.percentile(abs_err, 90) <= 10.0
    assert np.median([t.r2 for t in loo]) >= 0.95


def test_tum_summer_trips_are_reported_with_their_quality_flags(tum_report):
    summer = [t for t in tum_report.leave_one_out if t.name.startswith("TripA")]
    assert len(summer) == 32
    flagged = {t.name for t in summer if t.quality}
    assert "TripA06.csv" in flagged  # 5.3 kW of "heating" at 30 °C ambient: more HVAC energy than battery energy
    assert set(tum_report.fit.trips_excluded) <= flagged


def test_tum_intervals_hold_the_fit_and_are_reproducible(tum_report, i3):
    p = tum_report.fit.params
    for name, (low, high) in tum_report.intervals.items():
        assert low <= p.value(name) <= high, name
    again = fit_logs(
        [read_log((TUM / "1hz" / f"Trip{k}.csv").read_bytes(), name=k) for k in ("B03", "B05", "B11", "B13")],
        i3,
        resamples=8,
        seed=3,
    )
    twice = fit_logs(
        [read_log((TUM / "1hz" / f"Trip{k}.csv").read_bytes(), name=k) for k in ("B03", "B05", "B11", "B13")],
        i3,
        resamples=8,
        seed=3,
    )
    assert again.intervals == twice.intervals


def test_auto_regen_limit_recovers_a_limit_the_data_holds(i3):
    from willans_core.logfit import REGEN_LIMIT_GRID_W

    j = 3  # a limit on the grid (13 kW: the synthetic drives brake harder than that now and then): P_regen = RF·max(P_TR, -L_j), so P_max = RF·L_j at the wheel
    truth = LogParams(
        powertrain=PowertrainParams(**TRUE, max_regen_w=TRUE["regen_fraction"] * REGEN_LIMIT_GRID_W[j]),
        cold_w_per_k=90.0,
    )
    trips = [_synthetic_trip(i3, truth, seed=s, temp_c=tc) for s, tc in ((8, 5.0), (9, 24.0), (10, 12.0))]
    total = trip_sums(trips[0], i3) + trip_sums(trips[1], i3) + trip_sums(trips[2], i3)
    fit = fit_sums(total, base=i3.preset, regen_limit="auto")
    assert fit.limit_index == j
    _check(fit.params, truth)
    assert fit.params.powertrain.max_regen_w == pytest.approx(truth.powertrain.max_regen_w, rel=1e-6)
    none = fit_sums(total, base=i3.preset)
    assert none.params.powertrain.max_regen_w == math.inf and none.sse > fit.sse
