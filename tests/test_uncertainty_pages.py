"""The uncertainty sections on Tune, Validate and Report under Streamlit's AppTest (issue 13).

Sources: docs/METHOD.md §9 Table 4.7 (the Model X's measured US06 City 353 and Highway 304 DC Wh/mi).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import report, uncertainty_figures, uncertainty_view  # noqa: E402
from willans_core import load_vehicle  # noqa: E402
from willans_core.uncertainty import QUANTITIES, fit_uncertainty, three_point_comparison  # noqa: E402

TIMEOUT = 60
TESLA = "tesla-model-x-lr-2019"


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def run(script: str, vehicle_id: str) -> AppTest:
    at = AppTest.from_file(str(ROOT / script), default_timeout=TIMEOUT)
    at.query_params["vehicle"] = vehicle_id
    at.run()
    problems = [e.message for e in at.exception] + [e.value for e in at.error]
    assert not problems, problems
    return at


def test_tune_shows_the_uncertainty_block_for_the_model_x():
    at = run("pages/2_Tune.py", TESLA)
    assert "How sure are we?" in [s.value for s in at.subheader]
    assert not [r for r in at.radio if r.label == "interval level"]  # off by default: nothing drawn
    at.toggle(key=uncertainty_view.TOGGLE_KEY).set_value(True).run()
    assert not at.exception and not at.error
    text = "\n".join(m.value for m in at.markdown)
    assert "accessory load is the last knob" in text and "third cycle" in text
    assert "The third point" in text  # the Model X has a measured US06
    assert [r.label for r in at.radio if r.label == "interval level"]
    # Intervals, the three-point table; a different level recomputes without errors.
    assert len(at.dataframe) >= 2
    at.radio(key="w_unc_level").set_value(0.8).run()
    assert not at.exception and not at.error


def test_validate_shows_prediction_intervals_next_to_the_measured_us06():
    at = run("pages/4_Validate.py", TESLA)
    assert "Predictions with their uncertainty" in [s.value for s in at.subheader]
    text = "\n".join(m.value for m in at.markdown)
    assert "**us06-city** measured 352" in text and "**us06-highway** measured 304" in text


def test_report_has_the_interval_table_and_figures():
    vehicle = load_vehicle("bmw-i3-2017")
    from willans_core import load_cycle

    tables = report.tables(vehicle, load_cycle("udds"), vehicle.preset)
    assert "uncertainty_intervals" in tables
    df = tables["uncertainty_intervals"]
    assert len(df) == len(QUANTITIES) and "90 % interval" in df.columns
    figs = uncertainty_view.report_figures(vehicle, vehicle.preset)
    assert set(figs) == {"uncertainty_cloud", "uncertainty_net_line"}
    # The ZIP also holds the other uncertainty charts Tune and Validate draw.
    assert set(uncertainty_view.more_figures(vehicle, vehicle.preset)) == {
        "uncertainty_correlation",
        "prediction_intervals",
    }


def test_figure_builders_draw_what_the_core_computed():
    vehicle = load_vehicle(TESLA)
    result = fit_uncertainty(vehicle)
    from willans_core import exact_fit_family

    fig, df = uncertainty_figures.family_cloud(exact_fit_family(vehicle), result, vehicle.preset.as_dict())
    assert len(df) == min(result.accepted, uncertainty_figures.CLOUD_POINTS)
    box = [t for t in fig.data if t.name and "intervals of ME and RF" in t.name][0]
    low, high = result.intervals["marginal_efficiency"]
    assert min(box.x) == pytest.approx(100 * low) and max(box.x) == pytest.approx(100 * high)
    table = uncertainty_figures.interval_table(result)
    assert table.iloc[0]["90 % interval"] == f"{100 * low:.1f} to {100 * high:.1f}"
    comparison = three_point_comparison(vehicle)
    three = uncertainty_figures.three_point_table(comparison)
    assert list(three["quantity"])[0].startswith("ME") and "+ us06" in three.columns


def test_a_catalogue_vehicle_without_plausible_fits_gets_a_warning_not_an_error():
    """The 2012 Azure Dynamics Transit Connect: not one of 40,000 draws has a plausible exact fit."""
    vid = "epa-2012-azd-connect4-1"
    at = AppTest.from_file(str(ROOT / "pages/2_Tune.py"), default_timeout=TIMEOUT)
    at.query_params["vehicle"] = vid
    at.run()
    at.toggle(key=uncertainty_view.TOGGLE_KEY).set_value(True).run()
    assert not at.exception and not at.error
    assert any("too few plausible exact fits" in w.value for w in at.warning)
    at = run("pages/4_Validate.py", vid)
    assert any("too few plausible exact fits" in w.value for w in at.warning)


def test_a_users_spread_on_the_tune_page_widens_the_net_line_interval():
    at = run("pages/2_Tune.py", "bmw-i3-2017")
    at.toggle(key=uncertainty_view.TOGGLE_KEY).set_value(True).run()

    def offset_net_interval(at):
        table = [d.value for d in at.dataframe if "90 % interval" in d.value.columns][0]
        row = table[table["quantity"] == "offset_net [kW]"].iloc[0]
        low, high = (float(x) for x in row["90 % interval"].split(" to "))
        return high - low

    measured = offset_net_interval(at)
    at.number_input(key="w_unc_city").set_value(5.0).run()
    at.number_input(key="w_unc_highway").set_value(3.0).run()
    assert not at.exception and not at.error
    assert offset_net_interval(at) > measured
    assert any("spread City 5.00 %" in c.value for c in at.caption)
