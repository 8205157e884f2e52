"""Tests for willans_core.prediction: prediction beyond City and Highway (docs/METHOD.md §8).

Source: docs/METHOD.md §9, Table 4.7 (measured US06 data of the
2019 Tesla Model X Long Range: US06 City 353 DC Wh/mi, US06 Highway 304 DC Wh/mi).
"""

from __future__ import annotations

import pytest

from willans_core.cycles import cycle_from_csv, load_cycle
from willans_core.epa import epa_dc_wh_per_mi
from willans_core.errors import ParameterError
from willans_core.powertrain import PowertrainParams
from willans_core.prediction import Prediction, predict
from willans_core.simulation import simulate

# Thesis Table 4.7 (docs/METHOD.md §9): measured DC Wh/mi of the Tesla Model X LR.
TABLE_4_7 = {"us06-city": 353, "us06-highway": 304}


@pytest.mark.parametrize("cycle_id", list(TABLE_4_7))
def test_tesla_us06_prediction_table_4_7(tesla, cycle_id):
    # Thesis Table 4.7 (docs/METHOD.md §9): parameters tuned on City/Highway (Table 4.6 preset) predict the
    # measured US06 City 353 / US06 Highway 304 DC Wh/mi within 5 %.
    prediction = predict(tesla, load_cycle(cycle_id))
    assert isinstance(prediction, Prediction)
    assert prediction.battery_wh_per_mi == pytest.approx(TABLE_4_7[cycle_id], rel=0.05)
    # The measured value the product compares with is EPA's MPGe with Eq. (3.23)'s η (within 1 % of Table 4.7).
    assert prediction.measured_wh_per_mi == pytest.approx(TABLE_4_7[cycle_id], rel=0.01)
    expected_pct = (prediction.battery_wh_per_mi - prediction.measured_wh_per_mi) / prediction.measured_wh_per_mi * 100
    assert prediction.pct_diff == pytest.approx(expected_pct, rel=1e-12)
    assert abs(prediction.pct_diff) < 5.0


def test_tesla_whole_us06_prediction(tesla):
    # docs/METHOD.md §8: the whole US06 combined from its parts by distance; Table 4.7 by distance is 314.8 Wh/mi.
    prediction = predict(tesla, load_cycle("us06"))
    assert prediction.measured_wh_per_mi == pytest.approx(epa_dc_wh_per_mi(tesla, "us06"), rel=1e-15)
    assert prediction.battery_wh_per_mi == pytest.approx((353 * 1.772 + 304 * 6.236) / 8.008, rel=0.05)


def test_prediction_is_the_simulation(tesla):
    params = PowertrainParams(marginal_efficiency=0.9, offset_w=300.0, accessory_w=500.0, regen_fraction=0.8)
    cycle = load_cycle("us06-highway")
    prediction = predict(tesla, cycle, params)
    simulated = float(simulate(tesla, cycle, params).energies.battery_net_wh_per_mi)
    assert prediction.battery_wh_per_mi == pytest.approx(simulated, rel=1e-15)
    assert prediction.vehicle == tesla.vehicle_id
    assert prediction.cycle == "us06-highway"


def test_no_measurement_gives_none(bmw):
    prediction = predict(bmw, load_cycle("us06-city"))
    assert prediction.measured_wh_per_mi is None
    assert prediction.pct_diff is None
    assert prediction.battery_wh_per_mi > 0.0


def test_user_cycle_never_has_a_measurement(tesla):
    # A user's file is not an EPA test even if it is named like one.
    udds = load_cycle("udds")
    rows = "\n".join(f"{t:g},{v:.6f}" for t, v in zip(udds.time_s, udds.speed_mps, strict=True))
    user = cycle_from_csv("time_s,speed_mps\n" + rows + "\n", name="udds")
    prediction = predict(tesla, user)
    assert prediction.measured_wh_per_mi is None
    assert prediction.pct_diff is None
    # ... but its prediction is that of the same trace.
    assert prediction.battery_wh_per_mi == pytest.approx(predict(tesla, load_cycle("udds")).battery_wh_per_mi, rel=1e-6)


def test_grade_drops_the_measurement(tesla):
    # EPA measured on the flat; a graded prediction is not comparable.
    prediction = predict(tesla, load_cycle("us06-city"), grade_pct=1.0)
    assert prediction.measured_wh_per_mi is None
    assert prediction.battery_wh_per_mi > predict(tesla, load_cycle("us06-city")).battery_wh_per_mi


def test_city_highway_prediction_matches_epa(tesla):
    # On the tuning cycles the preset reproduces EPA within 1 % (Table 4.2: 218 / 231 DC Wh/mi).
    for cycle_id, table in (("udds", 218), ("hwfet", 231)):
        prediction = predict(tesla, load_cycle(cycle_id))
        assert prediction.battery_wh_per_mi == pytest.approx(table, rel=0.01)
        assert abs(prediction.pct_diff) < 1.0


def test_cycle_without_distance_is_refused(tesla):
    # Energy per mile of a cycle that never moves is undefined: a ParameterError naming the cycle.
    parked = cycle_from_csv("time_s,speed_mph\n" + "".join(f"{t},0\n" for t in range(11)), name="parked.csv")
    with pytest.raises(ParameterError, match="no distance"):
        predict(tesla, parked)


def test_as_dict_layout(tesla):
    d = predict(tesla, load_cycle("us06-city")).to_dict()
    assert set(d) == {"vehicle", "cycle", "battery_wh_per_mi", "measured_wh_per_mi", "pct_diff"}
