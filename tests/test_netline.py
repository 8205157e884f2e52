"""Tests for willans_core.netline (and the EPA cycle-average powers of willans_core.epa it uses).

Sources: docs/METHOD.md §4 (the EPA and model net Willans lines,
Eq. 3.21-3.25) and §9 (Table 4.7, the Tesla's measured US06 parts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from willans_core.cycles import load_cycle
from willans_core.epa import battery_kw_cycle_avg, cycles_with_epa_data, epa_dc_wh_per_mi
from willans_core.errors import FitError, UnknownIdError
from willans_core.netline import (
    CITY_HIGHWAY,
    NetLine,
    NetPoint,
    epa_net_line,
    epa_points,
    fit_line,
    line_through,
    model_net_line,
    model_points,
)
from willans_core.powertrain import PowertrainParams
from willans_core.simulation import simulate


def pts(*xy):
    return [NetPoint(cycle=f"c{i}", tractive_kw=x, battery_kw=y) for i, (x, y) in enumerate(xy)]


# --------------------------------------------------------------------------------------
# fit_line: hand-worked cases
# --------------------------------------------------------------------------------------


def test_two_points_are_exact():
    # (1, 2) and (3, 5): slope 1.5, offset 0.5 kW, R² = 1, ME_net = 1/1.5.
    line = fit_line(pts((1.0, 2.0), (3.0, 5.0)))
    assert isinstance(line, NetLine)
    assert line.slope == pytest.approx(1.5, rel=1e-15)
    assert line.offset_net_kw == pytest.approx(0.5, rel=1e-15)
    assert line.r2 == pytest.approx(1.0, abs=1e-12)
    assert line.marginal_efficiency_net == pytest.approx(1.0 / 1.5, rel=1e-15)
    np.testing.assert_allclose(line.battery_kw([1.0, 3.0]), [2.0, 5.0], rtol=1e-15)


def test_three_points_least_squares():
    # (0, 1), (1, 2), (2, 4): slope 1.5, offset 5/6; residuals 1/6, -1/3, 1/6 → SS_res = 1/6,
    # SS_tot = 14/3, R² = 1 - 1/28 = 27/28.
    line = fit_line(pts((0.0, 1.0), (1.0, 2.0), (2.0, 4.0)))
    assert line.slope == pytest.approx(1.5, rel=1e-14)
    assert line.offset_net_kw == pytest.approx(5.0 / 6.0, rel=1e-14)
    assert line.r2 == pytest.approx(27.0 / 28.0, rel=1e-14)
    assert 0.0 < line.r2 <= 1.0
    assert line.marginal_efficiency_net == pytest.approx(1.0 / line.slope, rel=1e-15)


def test_me_net_above_one_is_allowed():
    # docs/METHOD.md §4: "`ME_net` can exceed 100 % ... that is a property of the line and not an error".
    line = fit_line(pts((2.0, 3.0), (8.0, 8.0)))
    assert line.marginal_efficiency_net == pytest.approx(6.0 / 5.0, rel=1e-14)


@pytest.mark.parametrize("points", [[], pts((1.0, 2.0))])
def test_fewer_than_two_points_is_a_fit_error(points):
    with pytest.raises(FitError, match="at least 2"):
        fit_line(points)


def test_same_tractive_power_is_a_fit_error():
    with pytest.raises(FitError, match="same net tractive power"):
        fit_line(pts((2.0, 3.0), (2.0, 4.0)))
    # FitError is a RuntimeError (HOUSE_STYLE.md "Errors").
    assert issubclass(FitError, RuntimeError)


def test_as_dict_layout():
    d = fit_line(pts((1.0, 2.0), (3.0, 5.0))).to_dict()
    assert set(d) == {"points", "slope", "marginal_efficiency_net", "offset_net_kw", "r2"}
    assert d["points"][0] == {"cycle": "c0", "tractive_kw": 1.0, "battery_kw": 2.0}


def test_line_through_is_batched():
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 10, size=(5, 4))
    y = 1.1 * x + rng.normal(size=(5, 4))
    slope, offset = line_through(x, y)
    for i in range(5):
        s, o = np.polyfit(x[i], y[i], 1)
        assert slope[i] == pytest.approx(s, rel=1e-10)
        assert offset[i] == pytest.approx(o, rel=1e-10, abs=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    xy=st.lists(
        st.tuples(st.floats(min_value=-50, max_value=50), st.floats(min_value=-50, max_value=50)),
        min_size=2,
        max_size=6,
    )
)
def test_fit_properties(xy):
    x = np.array([p[0] for p in xy])
    assume(np.ptp(x) > 1e-3)  # equal tractive powers are a FitError (test_same_tractive_power_is_a_fit_error)
    y = np.array([p[1] for p in xy])
    try:
        line = fit_line(pts(*xy))
    except (
        FitError
    ) as exc:  # battery power that ignores tractive power: slope 0, ME_net undefined: a FitError, not a number
        assert "battery power must change with tractive power" in str(exc)
        assert np.polyfit(x, y, 1)[0] == pytest.approx(0.0, abs=1e-9 * (1 + np.abs(y).max()))
        return
    assert line.r2 <= 1.0 + 1e-12
    assert math.isfinite(line.slope) and math.isfinite(line.offset_net_kw)
    # The least-squares line passes through the centroid.
    assert float(line.battery_kw(x.mean())) == pytest.approx(y.mean(), abs=1e-9 * (1 + np.abs(y).max()))
    if len(xy) == 2:
        assert line.r2 == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(line.battery_kw(x), y, atol=1e-9 * (1 + np.abs(y).max()))


# --------------------------------------------------------------------------------------
# EPA and model net lines of the thesis vehicles
# --------------------------------------------------------------------------------------


def test_epa_cycle_average_power_eq_3_24(bmw, udds):
    # Eq. (3.24): P_bat,cyc [kW] = E_DC [Wh/mi] · d [mi] · 3.6 / t [s]; 166 Wh/mi on UDDS (7.4504 mi, 1369 s).
    assert battery_kw_cycle_avg(166.0, udds) == pytest.approx(166.0 * udds.distance_mi * 3.6 / 1369.0, rel=1e-15)
    assert battery_kw_cycle_avg(166.0, udds) == pytest.approx(3.252, abs=0.001)


#: Thesis Table 4.2 via docs/METHOD.md §9: the BMW i3's EPA DC energy, City / Highway [Wh/mi] (3 significant figures).
BMW_EPA_DC = {"udds": 166.0, "hwfet": 201.0}


def test_epa_line_of_the_bmw_uses_epa_points(bmw):
    line = epa_net_line(bmw)
    assert [p.cycle for p in line.points] == list(CITY_HIGHWAY)
    for point in line.points:
        cycle = load_cycle(point.cycle)
        # Battery power from EPA's energy (Eq. 3.21-3.24), here from the published Table 4.2 values: within
        # 0.5 % (their 3-figure rounding); tractive power from the model (Eq. 3.25).
        published = BMW_EPA_DC[point.cycle] * cycle.distance_mi * 3.6 / cycle.duration_s
        assert point.battery_kw == pytest.approx(published, rel=0.005)
        energies = simulate(bmw, cycle).energies
        assert point.tractive_kw == pytest.approx(float(energies.tractive_kw_cycle_avg), rel=1e-15)
        # ... and not the model's battery power.
        assert point.battery_kw != pytest.approx(float(energies.battery_kw_cycle_avg), rel=1e-4)
    assert line.r2 == pytest.approx(1.0, abs=1e-12)
    assert line.points == tuple(epa_points(bmw))


def test_model_line_goes_through_the_model_points(bmw):
    line = model_net_line(bmw)
    for point, cycle_id in zip(line.points, CITY_HIGHWAY, strict=True):
        energies = simulate(bmw, load_cycle(cycle_id)).energies
        assert point.battery_kw == pytest.approx(float(energies.battery_kw_cycle_avg), rel=1e-15)
        assert float(line.battery_kw(point.tractive_kw)) == pytest.approx(point.battery_kw, rel=1e-12)
    # The tuned preset puts the model line within about 1 % of the EPA line at both points (Table 4.2).
    epa = epa_net_line(bmw)
    for m, e in zip(line.points, epa.points, strict=True):
        assert m.tractive_kw == e.tractive_kw
        assert m.battery_kw == pytest.approx(e.battery_kw, rel=0.01)


def test_model_line_with_other_parameters(bmw):
    params = PowertrainParams(marginal_efficiency=0.85, offset_w=500.0, accessory_w=700.0, regen_fraction=0.8)
    points = model_points(bmw, params)
    line = model_net_line(bmw, params)
    assert line.points == tuple(points)
    assert line.offset_net_kw > model_net_line(bmw).offset_net_kw


def test_bmw_has_no_measured_us06(bmw):
    assert cycles_with_epa_data(bmw) == ["udds", "hwfet"]
    assert epa_dc_wh_per_mi(bmw, "us06") is None
    with pytest.raises(UnknownIdError, match="no measured EPA energy on cycle 'us06'"):
        epa_net_line(bmw, ("udds", "hwfet", "us06"))
    # The model line can use any cycle: three points, least squares, R² in (0, 1].
    line = model_net_line(bmw, cycles=("udds", "hwfet", "us06"))
    assert len(line.points) == 3
    assert 0.0 < line.r2 <= 1.0


def test_tesla_three_point_epa_line(tesla):
    # docs/METHOD.md §8: the whole US06 is combined from its two measured parts by distance (Table 4.7).
    city, hwy = load_cycle("us06-city"), load_cycle("us06-highway")
    combined = epa_dc_wh_per_mi(tesla, "us06")
    expected = (
        tesla.dc_wh_per_mi("us06-city") * city.distance_mi + tesla.dc_wh_per_mi("us06-highway") * hwy.distance_mi
    ) / (city.distance_mi + hwy.distance_mi)
    assert combined == pytest.approx(expected, rel=1e-14)
    # Table 4.7 by distance: (353·1.772 + 304·6.236)/8.008 = 314.8 Wh/mi, within 1 %.
    assert combined == pytest.approx((353 * 1.772 + 304 * 6.236) / 8.008, rel=0.01)
    line = epa_net_line(tesla, ("udds", "hwfet", "us06"))
    assert [p.cycle for p in line.points] == ["udds", "hwfet", "us06"]
    assert 0.0 < line.r2 <= 1.0
    assert line.marginal_efficiency_net == pytest.approx(1.0 / line.slope, rel=1e-15)
    assert "us06" in cycles_with_epa_data(tesla)
