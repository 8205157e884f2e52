"""Tests for willans_core.cold: the 20 °F FTP results, their unit check and the fitted heating load.

Data: assets/vehicles/epa_cold_ftp_rows.csv (38 Test Car List rows, docs/METHOD.md "Cold weather (20 °F FTP)": 33 Tesla MY2019-2023,
2 Hyundai, 2 VinFast, 1 Fisker). The heating fit is checked on synthetic data with a known load.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from willans_core import load_cycle, load_vehicle, simulate
from willans_core.cold import (
    COLD_CYCLE,
    READING_KWH,
    READING_MPGE,
    cold_fit,
    cold_fits,
    cold_test_for,
    cold_tests,
    cold_vehicle_ids,
    confirm_reading,
    heating_load_w,
)
from willans_core.errors import UnknownIdError
from willans_core.label import constant_load_wh_per_mi


@pytest.fixture(scope="module")
def ftp75():
    return load_cycle(COLD_CYCLE)


@pytest.mark.parametrize("known_w", [0.0, 350.0, 1234.5, 2500.0])
def test_cold_fit_recovers_a_known_heating_load(bmw, ftp75, known_w):
    """Synthetic cold result: the BMW i3 on FTP-75 with its Table 4.6 accessory load plus a known extra load;
    the fit, keeping the warm parameters, must return that load."""
    params = bmw.preset
    cold = replace(params, accessory_w=params.accessory_w + known_w)
    cold_dc = float(simulate(bmw, ftp75, cold).energies.battery_net_wh_per_mi)
    assert heating_load_w(bmw, params, cold_dc) == pytest.approx(known_w, abs=1e-6)


def test_heating_fit_on_another_vehicle_with_a_regen_limit(ftp75):
    """Same recovery on the Taycan (regen power limit 290 kW, ME 0.89): the load enters linearly whatever else."""
    v = load_vehicle("porsche-taycan-turbo-2020")
    cold = replace(v.preset, accessory_w=v.preset.accessory_w + 1800.0)
    cold_dc = float(simulate(v, ftp75, cold).energies.battery_net_wh_per_mi)
    assert heating_load_w(v, v.preset, cold_dc) == pytest.approx(1800.0, abs=1e-6)


def test_unit_reading_by_hand():
    """2019 Model X LR: cold 30.8, warm City 132.1 MPGe (255.1 Wh/mi AC). As kWh/100 mi: 308 / 255.1 = 1.207×;
    as MPGe: 132.1 / 30.8 = 4.29×. Only the first lies in 1-2×."""
    ratio_kwh, ratio_mpge, reading = confirm_reading(30.8, 132.1)
    assert ratio_kwh == pytest.approx(1.2073, abs=1e-4)
    assert ratio_mpge == pytest.approx(4.2890, abs=1e-4)
    assert reading == READING_KWH
    # VinFast VF 8 Eco: cold 83.1, warm 102.937 -> as MPGe 1.24× (agrees), as kWh/100 mi 2.54× (does not)
    assert confirm_reading(83.1, 102.937)[2] == READING_MPGE
    # both readings agree (warm 85, cold 56.67: 1.43× and 1.50×): ambiguous, not confirmed
    assert confirm_reading(56.67, 85.0)[2] is None
    # neither (Ioniq 6 20": 4.5 against 178.3 MPGe)
    assert confirm_reading(4.5, 178.307)[2] is None


def test_cold_rows_counts_and_exclusions():
    tests = cold_tests()
    assert sum(len(t.listings) for t in tests) == 38  # docs/METHOD.md "Cold weather (20 °F FTP)": 38 rows
    assert len(tests) == 23  # distinct test numbers; the rest are carry-over listings
    used = [t for t in tests if t.used]
    assert {t.make for t in used} == {"Tesla", "VinFast"}
    assert all(t.reading == READING_KWH for t in used if t.make == "Tesla")
    assert all(t.reading == READING_MPGE for t in used if t.make == "VinFast")
    excluded = {t.name: t.reason for t in tests if not t.used}
    assert set(excluded) == {
        "2023 Fisker Ocean",
        "2023 Hyundai Ioniq 6 Long range RWD (18'' Wheels)",
        "2023 Hyundai Ioniq 6 Long range RWD (20'' Wheels)",
    }
    assert "neither reading" in excluded["2023 Hyundai Ioniq 6 Long range RWD (20'' Wheels)"]
    assert "no catalogue configuration" in excluded["2023 Fisker Ocean"]
    assert len(cold_vehicle_ids()) == len(used) == 20


def test_every_fit_reproduces_its_cold_result(ftp75):
    """With the fitted load added, the model's FTP-75 energy equals the measured cold energy (round trip)."""
    fits = cold_fits()
    assert len(fits) == 20
    for f in fits:
        v = load_vehicle(f.vehicle_id)
        model = float(simulate(v, ftp75, f.params).energies.battery_net_wh_per_mi)
        with_heat = model + constant_load_wh_per_mi(f.heating_w, ftp75.duration_s, ftp75.distance_mi)
        assert with_heat == pytest.approx(f.cold_dc_wh_per_mi, rel=1e-9)
        # cold uses more than the warm model; the fitted load is what a cabin heater draws (0-3 kW)
        assert 0.0 < f.heating_w < 3000.0, (f.name, f.heating_w)
        assert f.cold_kwh_per_100mi == pytest.approx(f.test.cold_kwh_per_100mi, rel=1e-12)


def test_thesis_model_x_keeps_its_own_values():
    """The 2019 Model X LR (thesis vehicle): its own η_chrg 98/115 and usable 98 kWh (Table 4.1) give a range."""
    f = cold_fit("tesla-model-x-lr-2019")
    assert f.test.catalogue_id == "epa-2019-tsl-xd219-126944-0"
    assert f.charge_efficiency == pytest.approx(98.0 / 115.0)
    assert f.cold_dc_wh_per_mi == pytest.approx(308.0 * 98.0 / 115.0)
    assert f.cold_range_mi == pytest.approx(98_000.0 / f.cold_dc_wh_per_mi)
    assert f.cold_range_mi < f.warm_ftp_range_mi
    assert cold_fit("epa-2019-tsl-xd219-126944-0").cold_range_mi is None  # catalogue: usable energy unknown
    assert cold_fit("epa-2019-tsl-xd219-126944-0", usable_kwh=98.0).cold_range_mi > 0


def test_no_or_excluded_cold_result_is_a_clear_error():
    with pytest.raises(UnknownIdError, match="no 20 °F FTP result; vehicles with one"):
        cold_test_for("bmw-i3-2017")
    with pytest.raises(UnknownIdError, match="excluded"):
        cold_test_for("epa-2023-hyx-ce1u467ea114r-1")


def test_cold_range_with_the_label_implied_usable_energy():
    """Where fueleconomy.gov's label implies a usable energy, the cold fits carry a cold range, shorter than the
    warm model's on the same cycle (cold uses 15-37 % more energy per mile: 13-27 % less range)."""
    fits = cold_fits()
    with_range = [f for f in fits if f.cold_range_mi is not None]
    assert len(with_range) >= 15
    for f in with_range:
        assert f.usable_source == "implied by the fueleconomy.gov label"
        loss = 1.0 - f.cold_range_mi / f.warm_ftp_range_mi
        assert 0.10 < loss < 0.30, (f.name, loss)
