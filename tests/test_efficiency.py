"""Tests for willans_core.efficiency: efficiency of a Willans line, Eq. (4.1).

Source: docs/METHOD.md §6, including the thesis's generic example
(its Figures 1.1 and 1.2): slope 2.5 and offset 1 kW, marginal efficiency 1/2.5 = 40 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from willans_core.efficiency import (
    efficiency_curves,
    propel_efficiency,
    regen_efficiency,
    willans_efficiency,
    willans_input_w,
)
from willans_core.powertrain import PowertrainParams
from willans_core.vehicles import all_vehicles

#: docs/METHOD.md §6 generic example: slope 2.5, offset 1 kW.
SLOPE, OFFSET_W = 2.5, 1000.0


def test_generic_example_input_power():
    # Eq. (4.1): P_in = P_out·2.5 + 1000 W; 0 → 1000 W, 1000 W → 3500 W, 10 kW → 26 kW.
    np.testing.assert_allclose(willans_input_w([0.0, 1000.0, 10_000.0], SLOPE, OFFSET_W), [1000.0, 3500.0, 26_000.0])


def test_generic_example_efficiency_by_hand():
    # η = P_out/P_in: 0 at no output, 1000/3500 = 0.2857 at 1 kW, 10/26 = 0.3846 at 10 kW.
    eta = willans_efficiency([0.0, 1000.0, 10_000.0], SLOPE, OFFSET_W)
    np.testing.assert_allclose(eta, [0.0, 1000.0 / 3500.0, 10_000.0 / 26_000.0], rtol=1e-15)


def test_generic_example_approaches_40_percent_from_below():
    # docs/METHOD.md §6: the efficiency "starts at zero (all offset, no output), rises with load and approaches
    # the marginal efficiency 1/slope from below without reaching it" (the thesis's Figures 1.1 and 1.2).
    p_out = np.geomspace(1.0, 1e9, 400)
    eta = willans_efficiency(p_out, SLOPE, OFFSET_W)
    assert np.all(np.diff(eta) > 0.0)
    assert np.all(eta < 0.4)
    assert eta[-1] == pytest.approx(0.4, abs=1e-6)
    # Half of the marginal efficiency is reached where the offset equals P_out·slope: P_out = 400 W.
    assert float(willans_efficiency(400.0, SLOPE, OFFSET_W)) == pytest.approx(0.2, rel=1e-14)


@settings(max_examples=50, deadline=None)
@given(
    p_out=st.floats(min_value=0.0, max_value=1e7),
    me=st.floats(min_value=0.6, max_value=1.0),
    offset_w=st.floats(min_value=0.0, max_value=2000.0),
)
def test_propel_efficiency_never_exceeds_me(p_out, me, offset_w):
    eta = float(propel_efficiency(p_out, me, offset_w))
    assert 0.0 <= eta <= me * (1 + 1e-15)
    # docs/METHOD.md §6 written out: η = P_out / (P_out/ME + offset), and 0 at no output.
    expected = p_out / (p_out / me + offset_w) if p_out > 0 else 0.0
    assert eta == pytest.approx(expected, rel=1e-12, abs=1e-300)


def test_propel_efficiency_rises_toward_me():
    p = np.linspace(0.0, 200e3, 201)
    eta = propel_efficiency(p, 0.92, 143.0)
    assert eta[0] == 0.0
    assert np.all(np.diff(eta) > 0.0)
    assert eta[-1] == pytest.approx(200e3 / (200e3 / 0.92 + 143.0), rel=1e-15)
    # With no offset the efficiency is ME at every load above zero.
    np.testing.assert_allclose(propel_efficiency(p[1:], 0.92, 0.0), 0.92, rtol=1e-15)


def test_regen_efficiency_formula():
    # docs/METHOD.md §6: (P_in·ME − offset)/P_in. ME 0.9, offset 200 W: at 2 kW (1800 − 200)/2000 = 0.8;
    # zero at offset/ME = 222.2 W, negative below (the offset eats the regen), approaching ME above.
    assert float(regen_efficiency(2000.0, 0.9, 200.0)) == pytest.approx(0.8, rel=1e-15)
    assert float(regen_efficiency(200.0 / 0.9, 0.9, 200.0)) == pytest.approx(0.0, abs=1e-15)
    assert float(regen_efficiency(100.0, 0.9, 200.0)) == pytest.approx(-1.1, rel=1e-14)
    assert float(regen_efficiency(1e9, 0.9, 200.0)) == pytest.approx(0.9, abs=1e-6)
    p = np.linspace(1.0, 1e5, 300)
    eta = regen_efficiency(p, 0.9, 200.0)
    assert np.all(np.diff(eta) > 0.0) and np.all(eta < 0.9)
    # No regen power, no efficiency.
    assert np.isnan(regen_efficiency(0.0, 0.9, 200.0))


@pytest.mark.parametrize("vehicle", all_vehicles(), ids=lambda v: v.vehicle_id)
def test_efficiency_curves_of_the_thesis_vehicles(vehicle):
    curves = efficiency_curves(vehicle, points=50)
    assert set(curves) == {"propel_power_w", "propel_efficiency", "regen_power_w", "regen_efficiency"}
    assert curves["propel_power_w"].shape == (50,)
    assert curves["regen_power_w"].shape == (49,)  # the zero regen power is left out
    me = vehicle.preset.marginal_efficiency
    assert np.all(curves["propel_efficiency"] <= me)
    assert np.all(curves["regen_efficiency"] <= me)
    assert np.all(np.isfinite(curves["regen_efficiency"]))
    assert np.all(curves["regen_power_w"] > 0.0)
    # The curves span the power the cycles use: the propel maximum is several kW for every vehicle.
    assert curves["propel_power_w"][-1] > 10e3


def test_efficiency_curves_follow_the_parameters(bmw):
    # docs/METHOD.md §6 written out, not the module's own helpers: propel η = P/(P/ME + offset), regen
    # η = (P·ME − offset)/P. ME 0.8, offset 500 W: at 2 kW propel 2000/3000 = 0.667, regen 1100/2000 = 0.55.
    params = PowertrainParams(marginal_efficiency=0.8, offset_w=500.0, accessory_w=300.0, regen_fraction=0.9)
    curves = efficiency_curves(bmw, params, points=20)
    p, eta = curves["propel_power_w"], curves["propel_efficiency"]
    np.testing.assert_allclose(eta[p > 0], p[p > 0] / (p[p > 0] / 0.8 + 500.0), rtol=1e-12)
    r = curves["regen_power_w"]
    np.testing.assert_allclose(curves["regen_efficiency"], (r * 0.8 - 500.0) / r, rtol=1e-12)
    assert float(propel_efficiency(2000.0, 0.8, 500.0)) == pytest.approx(2000.0 / 3000.0, rel=1e-15)
    assert float(regen_efficiency(2000.0, 0.8, 500.0)) == pytest.approx(0.55, rel=1e-15)
