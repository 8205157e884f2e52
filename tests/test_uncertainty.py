"""Tests for willans_core.uncertainty: posterior intervals from EPA's test-to-test spread.

Sources: docs/METHOD.md "Uncertainty" (the method), assets/vehicles/epa_repeat_spread.csv (the
measured spread), docs/METHOD.md §5 (plausible ranges, the exact-fit family) and §9 Table 4.7 (the
Model X's measured US06 energies). The calibration check is in test_uncertainty_calibration.py.

The strongest checks compare with an independent construction: the posterior built by hand from
``fitting.exact_fit_family`` on a (ME, RF) grid for perturbed EPA values, and the limits where the
answer is known exactly (no spread: the net line is EPA's, every exact fit predicts EPA's City).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from willans_core.catalogue import thesis_vehicle_ids_in_catalogue
from willans_core.epa import epa_dc_wh_per_mi
from willans_core.errors import FitError, ParameterError, UnknownIdError
from willans_core.fitting import exact_fit_family
from willans_core.netline import epa_net_line
from willans_core.powertrain import PLAUSIBLE_RANGES
from willans_core.uncertainty import (
    MIN_ACCEPTED,
    QUANTITIES,
    Spread,
    charge_efficiency_band,
    fit_uncertainty,
    fleet_uncertainty,
    measured_spread,
    predict_interval,
    three_point_comparison,
)
from willans_core.vehicles import load_vehicle

NO_SPREAD = Spread(city_pct=0.0, highway_pct=0.0, correlation=0.0)


@pytest.fixture(scope="module")
def bmw_unc(bmw):
    return fit_uncertainty(bmw)


@pytest.fixture(scope="module")
def tesla_three(tesla):
    return three_point_comparison(tesla)


def test_measured_spread_is_the_shipped_pooled_cv():
    s = measured_spread()
    # assets/vehicles/epa_repeat_spread.csv, scope "all": pooled CV City 2.3088 %, Highway 1.4687 %, r 0.5755.
    assert s.city_pct == pytest.approx(2.3088, abs=1e-4)
    assert s.highway_pct == pytest.approx(1.4687, abs=1e-4)
    assert s.correlation == pytest.approx(0.5755, abs=1e-4)
    cov = s.covariance()
    assert cov[0, 1] == pytest.approx(0.5755 * 0.023088 * 0.014687, rel=1e-3)
    with pytest.raises(ParameterError, match="scope"):
        measured_spread("my1999")


def test_same_seed_same_result_other_seed_other_draws(bmw, bmw_unc):
    again = fit_uncertainty(bmw)
    assert again.intervals == bmw_unc.intervals
    other = fit_uncertainty(bmw, seed=1)
    assert other.intervals != bmw_unc.intervals
    # Monte Carlo error only: another seed moves ME's 90 % bounds by well under a tenth of the width.
    for a, b in zip(other.intervals["marginal_efficiency"], bmw_unc.intervals["marginal_efficiency"], strict=True):
        assert abs(a - b) < 0.1 * bmw_unc.width("marginal_efficiency")


def test_intervals_are_inside_the_prior_and_ordered(bmw_unc):
    assert bmw_unc.identified and bmw_unc.accepted >= MIN_ACCEPTED
    for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"):
        low, high = bmw_unc.intervals[name]
        lo, hi = PLAUSIBLE_RANGES[name]
        assert lo - 1e-9 <= low < bmw_unc.medians[name] < high <= hi + 1e-9
    corr = bmw_unc.correlation
    assert np.allclose(corr, corr.T) and np.allclose(np.diag(corr), 1.0)
    assert np.all(np.abs(corr) <= 1.0 + 1e-9)


def test_no_spread_gives_epa_net_line_exactly(bmw):
    """With exact EPA values every kept draw is an exact fit to them: ME_net and offset_net are EPA's (docs/METHOD.md §4)."""
    result = fit_uncertainty(bmw, spread=NO_SPREAD)
    line = epa_net_line(bmw)
    for name, expected in (
        ("marginal_efficiency_net", line.marginal_efficiency_net),
        ("offset_net_kw", line.offset_net_kw),
    ):
        low, high = result.intervals[name]
        assert low == pytest.approx(expected, rel=1e-9) and high == pytest.approx(expected, rel=1e-9)
    # ...and predicts EPA's City energy to rounding.
    city = predict_interval(result, "udds", measurement_spread_pct=0.0)
    measured = epa_dc_wh_per_mi(bmw, "udds")
    assert city.interval[0] == pytest.approx(measured, rel=1e-9) and city.interval[1] == pytest.approx(
        measured, rel=1e-9
    )


def test_matches_a_posterior_built_from_the_exact_fit_family(bmw, bmw_unc):
    """Independent construction: perturb the EPA MPGe, take exact_fit_family on a (ME, RF) grid, keep the
    plausible points, weight by E_City·E_Highway; its weighted 5 and 95 % quantiles match the Monte Carlo."""
    spread = measured_spread()
    rng = np.random.default_rng(7)
    me_grid = np.linspace(*PLAUSIBLE_RANGES["marginal_efficiency"], 61)
    rf_grid = np.linspace(*PLAUSIBLE_RANGES["regen_fraction"], 41)
    values = {n: [] for n in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction")}
    weights = []
    eps = rng.multivariate_normal([0.0, 0.0], spread.covariance(), size=400)
    for e_city, e_hwy in eps:
        # Energy × exp(ε) is MPGe × exp(-ε).
        mpge = (("udds", bmw.mpge("udds") * math.exp(-e_city)), ("hwfet", bmw.mpge("hwfet") * math.exp(-e_hwy)))
        fam = exact_fit_family(replace(bmw, epa_mpge=mpge), marginal_efficiency=me_grid, regen_fraction=rf_grid)
        mask = fam.plausible
        me, rf = np.meshgrid(me_grid, rf_grid, indexing="ij")
        for name, arr in (("marginal_efficiency", me), ("offset_w", fam.offset_w), ("accessory_w", fam.accessory_w)):
            values[name].append(arr[mask])
        values["regen_fraction"].append(rf[mask])
        weights.append(np.full(mask.sum(), math.exp(e_city + e_hwy)))
    w = np.concatenate(weights)
    tolerance = {"marginal_efficiency": 0.003, "offset_w": 30.0, "accessory_w": 25.0, "regen_fraction": 0.008}
    for name, tol in tolerance.items():
        x = np.concatenate(values[name])
        order = np.argsort(x)
        cw = np.cumsum(w[order]) / w.sum()
        ref = (x[order][np.searchsorted(cw, 0.05)], x[order][np.searchsorted(cw, 0.95)])
        got = bmw_unc.intervals[name]
        assert got[0] == pytest.approx(ref[0], abs=tol), name
        assert got[1] == pytest.approx(ref[1], abs=tol), name


def test_more_spread_wider_intervals(bmw, bmw_unc):
    wide = fit_uncertainty(bmw, spread=Spread(city_pct=4.6, highway_pct=2.9, correlation=0.58))
    # Twice the spread widens the net line's intervals, though by less than twice: the plausible ranges
    # (the prior) cut off the draws that would need an implausible offset or accessory load.
    for name in ("marginal_efficiency_net", "offset_net_kw"):
        assert 1.2 * bmw_unc.width(name) < wide.width(name) < 2.0 * bmw_unc.width(name)


def test_higher_level_wider_intervals(bmw, bmw_unc):
    wide = fit_uncertainty(bmw, level=0.98)
    for name in QUANTITIES:
        assert wide.width(name) > bmw_unc.width(name)


def test_catalogue_vehicles_carry_the_charging_efficiency_band():
    vehicle = load_vehicle(thesis_vehicle_ids_in_catalogue()["bmw-i3-2017"])  # the BMW's EPA row at η 0.88
    assert charge_efficiency_band(vehicle) == pytest.approx((0.85, 0.92))  # docs/METHOD.md §4 band at the default 0.88
    with_band = fit_uncertainty(vehicle)
    without = fit_uncertainty(vehicle, charge_efficiency_band=None)
    assert with_band.identified and without.identified
    # η scales both EPA points alike (±4 % about 0.88): the net line's offset widens, and ME, which trades
    # against the overall energy level along the family, widens most.
    assert with_band.width("offset_net_kw") > without.width("offset_net_kw")
    assert with_band.width("marginal_efficiency") > 1.2 * without.width("marginal_efficiency")
    assert with_band.to_dict()["charge_efficiency_band"] == pytest.approx([0.85, 0.92])


def test_thesis_vehicles_keep_their_charging_efficiency(bmw, bmw_unc):
    assert charge_efficiency_band(bmw) is None and bmw_unc.charge_efficiency_band is None
    assert np.all(bmw_unc.draws["charge_efficiency_factor"] == 1.0)


def test_to_dict_is_plain_json(bmw_unc):
    out = json.loads(json.dumps(bmw_unc.to_dict(), allow_nan=False))
    assert out["level"] == 0.9 and set(out["intervals"]) == set(QUANTITIES)
    assert out["spread_pct"]["udds"] == pytest.approx(2.3088, abs=1e-4)
    assert set(out["correlation"]["marginal_efficiency"]) == set(QUANTITIES)


def test_prediction_interval_holds_the_fitted_cycles(bmw, bmw_unc):
    for cycle in ("udds", "hwfet"):
        p = predict_interval(bmw_unc, cycle)
        assert p.interval[0] < p.median_wh_per_mi < p.interval[1]
        assert p.measurement_interval[0] < p.interval[0] and p.interval[1] < p.measurement_interval[1]
        assert p.measured_within  # the fitted EPA value itself
    other = predict_interval(bmw_unc, "wltc3b")
    assert other.measured_wh_per_mi is None and other.measured_within is None


def test_model_x_us06_prediction_against_table_4_7(tesla, tesla_three):
    """Thesis Table 4.7: US06 City 353, US06 Highway 304 DC Wh/mi measured (the asset's values: 351.9 and 303.6)."""
    two = tesla_three.two_point
    city = predict_interval(two, "us06-city")
    hwy = predict_interval(two, "us06-highway")
    assert city.measured_wh_per_mi == pytest.approx(353, rel=0.01)
    assert hwy.measured_wh_per_mi == pytest.approx(304, rel=0.01)
    # City's part is the uncertain one (regen and accessory both matter there): a wider interval than Highway's.
    assert (city.interval[1] - city.interval[0]) > 2 * (hwy.interval[1] - hwy.interval[0])
    assert city.measured_within


def test_three_point_case_narrows_me_for_the_model_x(tesla_three):
    ratio = tesla_three.narrowing
    assert tesla_three.three_point.extra_cycles == ("us06",)
    assert ratio["marginal_efficiency"] < 0.95  # the third point pins ME down further
    assert tesla_three.three_point.effective_samples < tesla_three.two_point.effective_samples
    json.dumps(tesla_three.to_dict(), allow_nan=False)


def test_no_third_point_for_a_vehicle_without_us06(bmw):
    assert three_point_comparison(bmw) is None
    with pytest.raises(UnknownIdError, match="us06"):
        fit_uncertainty(bmw, extra_cycles=("us06",))


def test_fleet_matches_single_vehicle_within_monte_carlo_error(vehicles):
    fleet = fleet_uncertainty(vehicles, samples=40_000)
    assert fleet.identified.all()
    for i, v in enumerate(vehicles):
        single = fit_uncertainty(v)
        for j, name in enumerate(QUANTITIES):
            width = single.width(name)
            assert fleet.low[i, j] == pytest.approx(single.intervals[name][0], abs=0.15 * width), (v.vehicle_id, name)
            assert fleet.high[i, j] == pytest.approx(single.intervals[name][1], abs=0.15 * width), (v.vehicle_id, name)
    rows = fleet.rows()
    assert rows[0]["vehicle_id"] == vehicles[0].vehicle_id and "regen_fraction_low" in rows[0]
    assert len(fleet_uncertainty([]).rows()) == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"level": 1.5}, "level"),
        ({"level": 90}, "not percent"),
        ({"samples": 10}, "samples"),
        ({"extra_cycles": ("udds",)}, "already fitted"),
        ({"charge_efficiency_band": "wide"}, "charge_efficiency_band"),
    ],
)
def test_bad_arguments_are_refused(bmw, kwargs, match):
    with pytest.raises((ParameterError, FitError), match=match):
        fit_uncertainty(bmw, **kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"city_pct": -1.0, "highway_pct": 1.0},
        {"city_pct": 1.0, "highway_pct": 25.0},
        {"city_pct": 1.0, "highway_pct": 1.0, "correlation": 1.0},
    ],
)
def test_bad_spread_is_refused(kwargs):
    with pytest.raises(ParameterError, match="spread"):
        Spread(**kwargs)
