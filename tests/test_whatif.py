"""Tests for willans_core.whatif: design what-ifs in label MPGe, kWh/100 mi and range.

Invariants the physics fixes (more mass or more load -> less range; less offset -> more range), hand-worked
conversions, and the identities the model's linearity gives (docs/METHOD.md §7, Eq. 4.3: dP/dP_accy = 1).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from willans_core import load_vehicle
from willans_core.errors import ParameterError
from willans_core.label import vehicle_label
from willans_core.whatif import (
    TORNADO_INPUTS,
    WhatIf,
    accessory_curve,
    apply_whatif,
    c_delta_lbf_per_mph2,
    tornado,
    whatif_label,
)

PARTS = ("city", "highway", "combined")


def test_no_change_gives_zero_deltas(bmw):
    d = whatif_label(bmw).deltas()
    for part in PARTS:
        assert d[part]["label_mpge"] == pytest.approx(0.0, abs=1e-9)
        assert d[part]["range_mi"] == pytest.approx(0.0, abs=1e-9)


def test_cda_to_c_by_hand():
    """ΔC = ½·1.204·0.1 = 0.0602 N/(m/s)² = 0.0602 × 0.44704² / 4.4482216 = 0.0027046 lbf/mph²."""
    assert c_delta_lbf_per_mph2(0.1) == pytest.approx(0.0027046, rel=1e-4)


def test_apply_whatif_by_hand(bmw):
    v, p = apply_whatif(bmw, bmw.preset, WhatIf(mass_delta_kg=147.4, scale_b=2.0, cda_delta_m2=0.1, offset_w=50.0))
    assert v.test_mass_kg == pytest.approx(bmw.test_mass_kg + 147.4)
    assert v.a_lbf == pytest.approx(31.0 * (bmw.test_mass_kg + 147.4) / bmw.test_mass_kg)  # A scales with mass
    assert v.b_lbf_per_mph == pytest.approx(2 * 0.229)
    assert v.c_lbf_per_mph2 == pytest.approx(0.01717 + 0.0027046, rel=1e-4)
    assert p.offset_w == 50.0 and p.marginal_efficiency == bmw.preset.marginal_efficiency
    v2, _ = apply_whatif(bmw, bmw.preset, WhatIf(mass_delta_kg=100.0, rolling_with_mass=False))
    assert v2.a_lbf == bmw.a_lbf


@pytest.mark.parametrize("vehicle_id", ["bmw-i3-2017", "tesla-model-x-lr-2019", "porsche-taycan-turbo-2020"])
def test_monotonic_where_physics_says_so(vehicle_id):
    """More mass, more accessory load, more Cd·A, an extra heating load -> less range (every part);
    less offset, higher ME -> more range."""
    v = load_vehicle(vehicle_id)
    less = [
        WhatIf(mass_delta_kg=100.0),
        WhatIf(mass_delta_kg=100.0, rolling_with_mass=False),
        WhatIf(accessory_w=v.preset.accessory_w + 200.0),
        WhatIf(cda_delta_m2=0.05),
        WhatIf(extra_load_w=1500.0),
        WhatIf(scale_a=1.1),
    ]
    more = [
        WhatIf(offset_w=max(v.preset.offset_w - 100.0, 0.0)),
        WhatIf(marginal_efficiency=min(v.preset.marginal_efficiency + 0.01, 1.0)),
        WhatIf(mass_delta_kg=-100.0),
    ]
    for w in less:
        d = whatif_label(v, whatif=w).deltas()
        for part in PARTS:
            assert d[part]["range_mi"] < 0 and d[part]["label_mpge"] < 0 and d[part]["label_kwh_per_100mi"] > 0, w
    for w in more:
        d = whatif_label(v, whatif=w).deltas()
        for part in PARTS:
            assert d[part]["range_mi"] > 0 and d[part]["label_mpge"] > 0, w


@settings(max_examples=25, deadline=None)
@given(m1=st.floats(-300.0, 600.0), m2=st.floats(-300.0, 600.0))
def test_range_decreases_with_mass_property(m1, m2):
    v = load_vehicle("bmw-i3-2017")
    if abs(m1 - m2) < 1.0:
        return
    lo, hi = sorted((m1, m2))
    r_lo = whatif_label(v, whatif=WhatIf(mass_delta_kg=lo)).changed.range_mi
    r_hi = whatif_label(v, whatif=WhatIf(mass_delta_kg=hi)).changed.range_mi
    assert r_hi < r_lo


def test_extra_load_equals_accessory_change(bmw):
    """A constant extra load is the same as that much more accessory load (both always on, Eq. 3.13-3.17)."""
    a = whatif_label(bmw, whatif=WhatIf(extra_load_w=400.0)).changed
    b = whatif_label(bmw, whatif=WhatIf(accessory_w=bmw.preset.accessory_w + 400.0)).changed
    for part in PARTS:
        assert getattr(a, part).label_mpge == pytest.approx(getattr(b, part).label_mpge, rel=1e-10)


def test_range_pct_without_usable_energy():
    v = load_vehicle("epa-2019-tsl-xd219-126944-0")  # catalogue: no usable energy
    d = whatif_label(v, whatif=WhatIf(mass_delta_kg=100.0)).deltas()
    assert d["combined"]["range_mi"] is None
    assert d["combined"]["range_pct"] < 0
    with_usable = whatif_label(v, whatif=WhatIf(mass_delta_kg=100.0), usable_kwh=98.0).deltas()["combined"]
    base = vehicle_label(v, usable_kwh=98.0).range_mi
    assert with_usable["range_mi"] / base * 100.0 == pytest.approx(d["combined"]["range_pct"], rel=1e-9)


def test_tornado_signs_order_and_clipping(bmw):
    rows = tornado(bmw)
    assert {r.name for r in rows} == set(TORNADO_INPUTS)
    swings = [r.swing_pct for r in rows]
    assert swings == sorted(swings, reverse=True)
    by = {r.name: r for r in rows}
    for name in ("mass", "a", "b", "c", "accessory_w", "offset_w"):  # more of a load -> less range
        assert by[name].delta_range_mi_high < 0 < by[name].delta_range_mi_low, name
    assert by["marginal_efficiency"].delta_range_mi_high > 0 > by["marginal_efficiency"].delta_range_mi_low
    # ME 0.92 × 1.1 = 1.012 is past the hard limit 1.0: clipped and said so
    assert by["marginal_efficiency"].clipped and by["marginal_efficiency"].high_value == 1.0
    assert by["mass"].high_value == pytest.approx(1.1 * bmw.test_mass_kg)
    # ME dominates the BMW's range (the transfer function's largest derivative, docs/METHOD.md §7)
    assert rows[0].name == "marginal_efficiency"


def test_accessory_curve_and_range_per_100w(bmw, udds):
    curve = accessory_curve(bmw)
    assert np.all(np.diff(curve.range_mi["combined"]) < 0)  # more accessory -> less range
    # at the current load the curve passes through the baseline
    i = int(np.argmin(np.abs(curve.accessory_w - 300.0)))
    base = vehicle_label(bmw).range_mi
    r300 = vehicle_label(bmw, replace(bmw.preset, accessory_w=300.0)).range_mi
    assert curve.range_mi["combined"][i] == pytest.approx(r300, rel=1e-9)
    assert curve.per_100w_mi["combined"] < 0 and curve.per_100w_mi["city"] < curve.per_100w_mi["highway"]
    # hand check on City: +100 W adds 100·t/d/3600 Wh/mi unadjusted, /0.7 adjusted
    dc_adj = vehicle_label(bmw).city.adjusted_dc_wh_per_mi
    extra = 100.0 * udds.duration_s / 3600.0 / udds.distance_mi / 0.7
    expected = bmw.usable_kwh * 1000.0 * (1.0 / (dc_adj + extra) - 1.0 / dc_adj)
    assert curve.per_100w_mi["city"] == pytest.approx(expected, rel=1e-9)
    assert base > 0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"mass_delta_kg": 1e6},
        {"scale_a": 0.0},
        {"scale_c": float("nan")},
        {"cda_delta_m2": 5.0},
        {"extra_load_w": -10.0},
        {"max_regen_kw": 0.0},
        {"offset_w": "lots"},
    ],
)
def test_bad_whatif_is_a_parameter_error(kwargs):
    with pytest.raises(ParameterError, match="allowed|must be"):
        WhatIf(**kwargs)


def test_whatif_outside_the_params_hard_limits(bmw):
    with pytest.raises(ParameterError, match="allowed"):
        whatif_label(bmw, whatif=WhatIf(marginal_efficiency=1.2))
    with pytest.raises(ParameterError, match="allowed 300 to 10,000 kg"):
        whatif_label(bmw, whatif=WhatIf(mass_delta_kg=-1400.0))


def test_whatif_from_changes_adds_to_the_current_values(bmw):
    from willans_core.whatif import whatif_from_changes

    p = bmw.preset
    w = whatif_from_changes(p, offset_delta_w=-43.0, marginal_efficiency_delta=0.01, cutoff_delta_mph=1.0)
    assert w.offset_w == pytest.approx(100.0) and w.marginal_efficiency == pytest.approx(0.93)
    assert w.cutoff_mph == pytest.approx(6.0) and w.accessory_w is None and w.regen_fraction is None
    assert whatif_from_changes(p) == WhatIf()
