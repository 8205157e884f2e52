"""A fit and its interval tell one story: the reported Auto-fit lies inside every interval shown with it.

Auto-fit picks one member of the exact-fit family (willans_core.fitting, the thesis's rule: RF nearest 94 %, then
nearest the middle of the plausible ranges), often at a plausible bound; the equal-tailed interval of the
posterior left it out (2020 Bolt: ME 98.0 % against 95.0-97.9 %; 10 of 48 fitted values of the eight thesis cars
outside). Intervals reported with a fit are now the shortest holding the level that contain the fit
(docs/METHOD.md "The fit and its interval"). Checked here through the CLI's ``fit --uncertainty --json`` for the
eight thesis vehicles, and on the core for 30 catalogue vehicles spread over the catalogue (every tenth id in
sorted order, those with intervals).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import run_cli

from willans_core import autofit, load_vehicle, vehicle_ids
from willans_core.catalogue import catalogue_ids
from willans_core.uncertainty import QUANTITIES, fit_uncertainty, interval_containing

#: Fewer draws than the default keep the test lean; the rule holds for any number of draws.
SAMPLES = 6_000
ROOT = Path(__file__).resolve().parents[1]


def _inside(point: float, interval) -> bool:
    low, high = interval
    return low <= point <= high


@pytest.mark.parametrize("vehicle_id", vehicle_ids())
def test_the_cli_fit_lies_inside_its_intervals_for_the_thesis_vehicles(capsys, vehicle_id):
    code, out, err = run_cli(capsys, "fit", "--vehicle", vehicle_id, "--uncertainty", "--json")
    assert code == 0, err
    data = json.loads(out)
    params = data["params"]
    for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"):
        assert _inside(params[name], data["intervals"][name]), (name, params[name], data["intervals"][name])


def test_the_fit_lies_inside_its_intervals_for_30_catalogue_vehicles():
    checked = 0
    for vehicle_id in sorted(catalogue_ids())[::10]:
        vehicle = load_vehicle(vehicle_id)
        fit = autofit(vehicle, with_family=False)
        u = fit_uncertainty(vehicle, point=fit.params, samples=SAMPLES)
        if not u.identified:
            continue
        for name in QUANTITIES:
            assert _inside(u.point[name], u.intervals[name]), (vehicle_id, name, u.point[name], u.intervals[name])
        for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"):
            assert u.point[name] == getattr(fit.params, name)
        checked += 1
        if checked == 30:
            break
    assert checked == 30


def test_the_interval_holds_the_level_and_is_the_equal_tailed_one_for_a_central_point():
    """The rule on known draws: 1000 equally weighted values 0..999 at 90 %."""
    values = np.arange(1000.0)
    weights = np.ones(1000)
    low, high = interval_containing(values, weights, 500.0, 0.9)
    assert high - low == pytest.approx(899.0)  # 900 draws: the narrowest any 90 % interval can be
    assert low <= 500.0 <= high
    # A point at the top: the interval reaches it and still holds 90 % of the weight.
    assert interval_containing(values, weights, 999.0, 0.9) == (100.0, 999.0)
    # A point outside every draw: the interval reaches out to it from the nearest 90 %.
    assert interval_containing(values, weights, -50.0, 0.9) == (-50.0, 899.0)


def test_tune_shows_the_autofit_inside_each_interval_and_says_how_they_relate(tmp_path, monkeypatch):
    """The Bolt opens at its thesis values; Auto-fit, then the uncertainty block: the Auto-fit column sits inside
    every interval of the table, and the caption states the rule."""
    from streamlit.testing.v1 import AppTest

    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))
    at = AppTest.from_file(str(ROOT / "pages/2_Tune.py"), default_timeout=60)
    at.query_params["vehicle"] = "chevrolet-bolt-2020"
    at.run()
    at.button(key="w_autofit").click().run()
    at.toggle(key="w_unc_show").set_value(True).run()
    assert not at.exception and not at.error
    table = next(d.value for d in at.dataframe if "Auto-fit" in d.value.columns)
    interval = next(c for c in table.columns if c.endswith("interval"))
    for _, row in table.iterrows():
        low, high = (float(x) for x in row[interval].split(" to "))
        value = float(str(row["Auto-fit"]).split()[0])
        assert low <= value <= high, (row["quantity"], value, row[interval])
        assert row["current"] == row["Auto-fit"], "the page shows the Auto-fit it fitted"
    captions = " ".join(c.value for c in at.caption)
    assert "shortest that holds 90 % of the posterior and contains the Auto-fit value" in captions
