"""Tests for willans_core.label: label MPGe, wall-plug kWh/100 mi and range.

Sources cited below: docs/METHOD.md "Label values and range" gives the derived 5-cycle coefficients, the 0.7 cap,
the 55/45 combination and the BMW i3 worked example (184.4 / 151.8 unadjusted -> 129 / 106 label, 118 combined);
docs/METHOD.md §9 restates the thesis's Table 4.1 (usable kWh, label range) and Table 4.2 (DC Wh/mi).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from willans_core import load_vehicle
from willans_core.errors import ParameterError
from willans_core.label import (
    METHOD_CAP,
    METHOD_DERIVED,
    adjusted_mpge,
    combined_mpge,
    derived_5cycle_mpge,
    kwh_per_100mi_from_mpge,
    label_from_dc,
    label_from_unadjusted,
    model_dc_wh_per_mi,
    vehicle_label,
)

# ---- hand-worked cases ------------------------------------------------------------------------------------------


def test_bmw_i3_worked_example():
    """docs/METHOD.md "Label values and range": 2017 BMW i3 94 Ah, 184.4 / 151.8 unadjusted -> 129 / 106 label, 118 combined (rounded)."""
    result = label_from_unadjusted(184.4, 151.8, charge_efficiency=29.3 / 32.3)
    assert result.city.label_mpge == pytest.approx(129.08, abs=1e-9)  # 0.7 × 184.4, by hand
    assert result.highway.label_mpge == pytest.approx(0.7 * 151.8, abs=1e-9)  # 106.26
    assert round(result.city.label_mpge) == 129
    assert round(result.highway.label_mpge) == 106
    # by hand: 1 / (0.55/129.08 + 0.45/106.26) = 117.705
    assert result.combined.label_mpge == pytest.approx(117.705, abs=0.001)
    assert round(result.combined.label_mpge) == 118
    assert result.method == METHOD_CAP
    assert result.range_mi is None  # no usable energy given


def test_derived_formula_by_hand():
    """1 / (a + b/FE) with the reference specification's 2017+ coefficients, worked by hand at FE = 184.4 and 50."""
    # City 184.4: 1 / (0.004091 + 1.1601/184.4) = 1 / 0.0103823 = 96.318
    assert derived_5cycle_mpge(184.4, "city") == pytest.approx(96.318, abs=0.001)
    # Highway 151.8: 1 / (0.003191 + 1.2945/151.8) = 1 / 0.0117187 = 85.334
    assert derived_5cycle_mpge(151.8, "highway") == pytest.approx(85.334, abs=0.001)
    # City 50: 1 / (0.004091 + 0.023202) = 36.639, above 0.7 x 50 = 35, so the derived formula applies
    value, method = adjusted_mpge(50.0, "city")
    assert value == pytest.approx(36.639, abs=0.001)
    assert method == METHOD_DERIVED


def test_cap_and_derived_cross_where_by_hand():
    """The cap binds above FE = (1 - 0.7·b) / (0.7·a): City 65.6, Highway 42.0 MPGe (algebra on §10's numbers)."""
    city_cross = (1 - 0.7 * 1.1601) / (0.7 * 0.004091)  # 65.62
    hwy_cross = (1 - 0.7 * 1.2945) / (0.7 * 0.003191)  # 42.02
    assert city_cross == pytest.approx(65.62, abs=0.01)
    assert hwy_cross == pytest.approx(42.02, abs=0.01)
    assert adjusted_mpge(city_cross + 0.5, "city")[1] == METHOD_CAP
    assert adjusted_mpge(city_cross - 0.5, "city")[1] == METHOD_DERIVED
    assert adjusted_mpge(hwy_cross + 0.5, "highway")[1] == METHOD_CAP
    assert adjusted_mpge(hwy_cross - 0.5, "highway")[1] == METHOD_DERIVED
    # the rule is the larger of the two, everywhere
    fe = np.linspace(20.0, 250.0, 47)
    label, _ = adjusted_mpge(fe, "city")
    np.testing.assert_allclose(label, np.maximum(0.7 * fe, derived_5cycle_mpge(fe, "city")), rtol=1e-12)


def test_forced_methods_and_mixed_method_text():
    capped = label_from_unadjusted(60.0, 40.0, charge_efficiency=0.9, method=METHOD_CAP)
    assert capped.city.label_mpge == pytest.approx(42.0, abs=1e-9)
    assert capped.method == METHOD_CAP
    auto = label_from_unadjusted(100.0, 40.0, charge_efficiency=0.9)  # City capped, Highway derived
    assert auto.city.method == METHOD_CAP and auto.highway.method == METHOD_DERIVED
    assert auto.method == "0.7 cap (City), derived 5-cycle (Highway)"


def test_wall_plug_energy_and_range_by_hand():
    """DC 166 / 201 Wh/mi, η 0.9, 30 kWh usable: adjusted DC = DC/0.7; AC = adjusted DC/η; range = usable/comb."""
    r = label_from_dc(166.0, 201.0, charge_efficiency=0.9, usable_kwh=30.0)
    assert r.city.adjusted_dc_wh_per_mi == pytest.approx(166.0 / 0.7, rel=1e-12)  # 237.14
    assert r.city.label_kwh_per_100mi == pytest.approx(166.0 / 0.7 / 0.9 / 10.0, rel=1e-12)  # 26.35
    comb = 0.55 * 166.0 / 0.7 + 0.45 * 201.0 / 0.7  # 259.64 Wh/mi
    assert r.combined.adjusted_dc_wh_per_mi == pytest.approx(comb, rel=1e-12)
    assert r.range_mi == pytest.approx(30_000.0 / comb, rel=1e-12)  # 115.5 mi
    assert r.city.range_mi == pytest.approx(30_000.0 / (166.0 / 0.7), rel=1e-12)
    # label MPGe and label kWh/100 mi are the same number in two units (33.7 kWh per gallon equivalent)
    for part in (r.city, r.highway, r.combined):
        assert part.label_kwh_per_100mi == pytest.approx(kwh_per_100mi_from_mpge(part.label_mpge), rel=1e-12)
    assert r.combined.label_mpge == pytest.approx(combined_mpge(r.city.label_mpge, r.highway.label_mpge), rel=1e-12)


def test_to_dict_is_plain_json():
    import json

    r = label_from_dc(166.0, 201.0, charge_efficiency=0.9, usable_kwh=30.0).to_dict()
    text = json.dumps(r, allow_nan=False)
    assert set(r["city"]) >= {"unadjusted_mpge", "label_mpge", "label_kwh_per_100mi"}
    assert json.loads(text)["method"] == METHOD_CAP


@pytest.mark.parametrize(
    "kwargs",
    [
        {"city_dc_wh_per_mi": -1.0, "highway_dc_wh_per_mi": 200.0, "charge_efficiency": 0.9},
        {"city_dc_wh_per_mi": 150.0, "highway_dc_wh_per_mi": math.nan, "charge_efficiency": 0.9},
        {"city_dc_wh_per_mi": 150.0, "highway_dc_wh_per_mi": 200.0, "charge_efficiency": 90.0},
        {"city_dc_wh_per_mi": 150.0, "highway_dc_wh_per_mi": 200.0, "charge_efficiency": 0.9, "usable_kwh": 0.0},
        {"city_dc_wh_per_mi": 150.0, "highway_dc_wh_per_mi": 200.0, "charge_efficiency": 0.9, "method": "5-cycle"},
    ],
)
def test_bad_input_names_the_value(kwargs):
    with pytest.raises(ParameterError, match="allowed|positive|must be"):
        label_from_dc(**kwargs)


# ---- the eight thesis vehicles against Table 4.1 ----------------------------------------------------------------

#: docs/METHOD.md "Label values and range": with the thesis's own DC values and 0.7, the label range comes out within -6 % to +1 % of
#: Table 4.1 (rounded to whole percent, so the band below is -6.5 % to +1.5 %).
THESIS_DC_BAND_PCT = (-6.5, 1.5)
#: The model's City/Highway DC energy with the Table 4.6 parameters is within 1 % of the thesis values (docs/METHOD.md §9
#: tolerances), which moves the range by up to 1 % more.
MODEL_BAND_PCT = (-7.5, 2.5)


def test_thesis_dc_values_give_table_4_1_range(vehicles):
    """Range from the thesis's Table 4.2 DC Wh/mi, 0.7 and Table 4.1 usable kWh, against Table 4.1's label range."""
    errors = {}
    for v in vehicles:
        t = dict(v.thesis_values)
        r = label_from_dc(
            t["thesis_city_dc_wh_per_mi"],
            t["thesis_highway_dc_wh_per_mi"],
            charge_efficiency=v.charge_efficiency,
            usable_kwh=v.usable_kwh,
        )
        assert r.method == METHOD_CAP
        errors[v.vehicle_id] = 100.0 * (r.range_mi / v.label_range_mi - 1.0)
    low, high = THESIS_DC_BAND_PCT
    assert all(low <= e <= high for e in errors.values()), errors
    # docs/METHOD.md "Label values and range": the Model X is the worst (Tesla's label factor is above 0.7)
    assert min(errors, key=errors.get) == "tesla-model-x-lr-2019"


def test_model_label_range_of_thesis_vehicles(vehicles):
    """The model (simulated City and Highway, Table 4.6 parameters) against Table 4.1's label range."""
    low, high = MODEL_BAND_PCT
    for v in vehicles:
        r = vehicle_label(v)
        assert r.usable_kwh == pytest.approx(v.usable_kwh)
        err = 100.0 * (r.range_mi / v.label_range_mi - 1.0)
        assert low <= err <= high, (v.vehicle_id, err)


def test_model_label_uses_the_public_simulate(bmw, udds, hwfet):
    """vehicle_label's DC values are simulate()'s net battery energy per mile (Table 4.4: BMW City 166, Hwy 201)."""
    from willans_core import simulate

    dc = model_dc_wh_per_mi(bmw)
    assert dc["city"] == pytest.approx(float(simulate(bmw, udds).energies.battery_net_wh_per_mi), rel=1e-12)
    assert dc["highway"] == pytest.approx(float(simulate(bmw, hwfet).energies.battery_net_wh_per_mi), rel=1e-12)
    assert dc["city"] == pytest.approx(166.0, rel=0.01)  # docs/METHOD.md §9, Table 4.4
    r = vehicle_label(bmw)
    assert (
        round(r.city.label_mpge) == 129 and round(r.highway.label_mpge) == 106
    )  # docs/METHOD.md "Label values and range" (within rounding)


def test_extra_constant_load_adds_energy_linearly(bmw, udds):
    """A constant load P over the cycle adds P·t_cyc/d_cyc: 1000 W on UDDS (1369 s, 7.45 mi) = 51.0 Wh/mi."""
    base = model_dc_wh_per_mi(bmw)
    more = model_dc_wh_per_mi(bmw, extra_load_w=1000.0)
    assert more["city"] - base["city"] == pytest.approx(1000.0 * udds.duration_s / 3600.0 / udds.distance_mi, rel=1e-9)
    assert more["city"] - base["city"] == pytest.approx(51.0, abs=0.2)
    from dataclasses import replace

    via_accessory = model_dc_wh_per_mi(bmw, replace(bmw.preset, accessory_w=bmw.preset.accessory_w + 1000.0))
    assert via_accessory["city"] == pytest.approx(more["city"], rel=1e-9)


def test_usable_energy_unknown_gives_none():
    v = load_vehicle("epa-2019-tsl-xd219-126944-0")
    r = vehicle_label(v)
    assert r.range_mi is None and r.city.range_mi is None and r.to_dict()["range_mi"] is None
    assert vehicle_label(v, usable_kwh=98.0).range_mi > 0


def test_the_30_percent_cap_binds_where_docs_method_says():
    """docs/METHOD.md "Label values and range": the adjustment may not exceed 30 %, and the cap binds above
    65.6 MPGe City and 42.0 MPGe Highway (where 0.7 × FE meets the derived formula). By hand at 184.4 MPGe City
    (the BMW i3): 0.7 × 184.4 = 129.08 MPGe."""
    assert adjusted_mpge(65.0, "city")[1] == "derived 5-cycle" and adjusted_mpge(66.2, "city")[1] == "0.7 cap"
    assert adjusted_mpge(41.5, "highway")[1] == "derived 5-cycle" and adjusted_mpge(42.5, "highway")[1] == "0.7 cap"
    value, method = adjusted_mpge(184.4, "city")
    assert method == "0.7 cap" and value == pytest.approx(129.08, abs=1e-9)


# ---- against fueleconomy.gov's label values ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def checked():
    from willans_core.label_check import label_check

    return label_check()


def test_matching_finds_the_documented_fueleconomy_ids(checked):
    """assets/vehicles/PROVENANCE.md §2: the i3, Bolt, Taycan Turbo and Model X LR rows agree exactly with
    fueleconomy.gov ids 38001, 42191, 42383 and 41514."""
    ids = {r.vehicle_id: r.fueleconomy_gov_id for r in checked}
    assert ids["epa-2017-bmx-v547803-0"] == "38001"
    assert ids["epa-2020-gmx-0050n002ea-0"] == "42191"
    assert ids["epa-2020-prx-fe-y1at-20-0"] == "42383"
    assert ids["epa-2019-tsl-xd219-126944-0"] == "41514"
    assert len(checked) >= 250  # 280 of the 442 catalogue vehicles match (docs/METHOD.md)


def test_matching_needs_the_base_model_words():
    """A Model X must not match a Model S row even when the unadjusted values agree (rule 3)."""
    from dataclasses import replace

    from willans_core.label_check import fueleconomy_rows, match_fueleconomy

    model_s = next(r for r in fueleconomy_rows() if r["year"] == 2020 and r["model"] == "Model S Long Range")
    fake = replace(
        load_vehicle("epa-2020-tsl-xd220-234408-0"),
        epa_mpge=(("udds", model_s["ucity_unadj_mpge"]), ("hwfet", model_s["uhighway_unadj_mpge"])),
    )
    match = match_fueleconomy(fake, "Model X Long Range Plus")
    assert match is None or "Model X" in match["model"]


def test_label_error_where_the_label_is_the_07_cap(checked):
    """Where fueleconomy.gov's label is 0.7 × unadjusted (both cycles within 0.01), the model must agree.

    Tolerance from the data: EPA prints whole MPGe (±0.5 MPGe, ±0.2-0.7 % at 70-250 MPGe) and the warm fit
    hits City and Highway within 0.01 % where it is exact (a few vehicles have no exact fit). So the median
    combined error must be within ±0.5 % and the 90th percentile of |error| within 1 %.
    """
    from willans_core.label_check import error_summary

    cap = [r for r in checked if r.fueleconomy_method == "0.7 cap"]
    assert len(cap) >= 60
    s = error_summary(cap, "combined_mpge")
    assert abs(s["median_pct"]) <= 0.5, s
    assert s["p90_abs_pct"] <= 1.0, s
    for key in ("city_mpge", "highway_mpge"):
        assert abs(error_summary(cap, key)["median_pct"]) <= 0.5


def test_label_error_over_every_match(checked):
    """Over all matches the median stays small; makers' 5-cycle labels (factor up to 0.80, docs/METHOD.md "Label values and range") make the
    model read up to 0.7/0.8 - 1 = -12.5 % low, and voluntarily lowered labels (factor down to 0.665) up to
    0.7/0.665 - 1 = +5.3 % high; each bound widened by 1 % for rounding and fit residuals."""
    from willans_core.label_check import error_summary

    s = error_summary(checked, "combined_mpge")
    assert abs(s["median_pct"]) <= 1.0, s
    assert s["p90_abs_pct"] <= 9.0, s
    errors = [r.error_pct["combined_mpge"] for r in checked]
    assert min(errors) >= -13.5 and max(errors) <= 6.3
    worst = min(checked, key=lambda r: r.error_pct["combined_mpge"])
    assert worst.fueleconomy_method.startswith("above 0.7") and worst.name.split()[1] == "Tesla"


def test_model_range_of_thesis_vehicles_against_fueleconomy_gov(checked):
    """Range needs the usable energy, known for the eight thesis vehicles only (Table 4.1). Their fueleconomy.gov
    range should sit in the same -7.5 % to +2.5 % band as Table 4.1 (same label, same rule)."""
    from willans_core.catalogue import thesis_vehicle_ids_in_catalogue

    by_id = {r.vehicle_id: r for r in checked}
    low, high = MODEL_BAND_PCT
    seen = 0
    for thesis_id, catalogue_id in thesis_vehicle_ids_in_catalogue().items():
        if catalogue_id not in by_id:
            continue
        seen += 1
        err = 100.0 * (vehicle_label(load_vehicle(thesis_id)).range_mi / by_id[catalogue_id].label_range_mi - 1.0)
        assert low <= err <= high, (thesis_id, err)
    assert seen >= 4


def test_label_implied_usable_energy_against_table_4_1():
    """range × kWh/100 mi / 100 × η_chrg from the printed label, against Table 4.1's usable energy (docs/METHOD.md §9).

    fueleconomy.gov rounds range to 1 mi and kWh/100 mi to 1 (up to ±2 % at 25-30 kWh/100 mi), so the estimate
    must land within 3 %; measured −1.0 % to +2.4 % for the six thesis vehicles with a match.
    """
    from willans_core.catalogue import catalogue_row, thesis_vehicle_ids_in_catalogue
    from willans_core.label_check import implied_usable_kwh, match_fueleconomy

    seen = 0
    for thesis_id, catalogue_id in thesis_vehicle_ids_in_catalogue().items():
        row = match_fueleconomy(load_vehicle(catalogue_id), catalogue_row(catalogue_id).get("epa_model", ""))
        if row is None:
            continue
        seen += 1
        v = load_vehicle(thesis_id)
        assert implied_usable_kwh(v, row) == pytest.approx(v.usable_kwh, rel=0.03), thesis_id
    assert seen >= 6
