"""The Real-world logs page under AppTest: upload, predict, a bad file beside good ones, fit, use the fit on Tune.

What the importer and the fit compute is tested with the core (willans_core.logs, logfit); here each path
through the page runs once, on small shipped trips (assets/real_world/tum_bmw_i3/1hz, DOI 10.21227/6jr9-5235):
TripB13 (355 s, winter) and TripA24 (533 s, summer). Two trips keep the fit fast (no bootstrap below three).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import logs_view, state  # noqa: E402
from willans_core.logfit import LogParams, fit_logs, predict_trip  # noqa: E402
from willans_core.logs import read_log  # noqa: E402
from willans_core.vehicles import load_vehicle  # noqa: E402

PAGE = "pages/9_Real_world_logs.py"
TUNE = "pages/2_Tune.py"
TIMEOUT = 120
TRIPS = ROOT / "assets" / "real_world" / "tum_bmw_i3" / "1hz"
GOOD = ("TripB13.csv", "TripA24.csv")
#: A log without a speed column: willans_core.logs names the file and says what is expected.
NO_SPEED = b"time_s,battery_voltage_v,battery_current_a\n0,380,-10\n1,380,-12\n2,380,-11\n"


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def problems(at: AppTest) -> list[str]:
    return [f"exception: {e.message}" for e in at.exception] + [f"st.error: {e.value}" for e in at.error]


def upload(at: AppTest, files: list[tuple[str, bytes]]) -> AppTest:
    uploader = at.get("file_uploader")[0]
    return uploader.set_value([(name, data, "text/csv") for name, data in files]).run()


def trips_table(at: AppTest):
    """The per-trip table (the first data frame whose first column is "file")."""
    return next(df.value for df in at.dataframe if list(df.value.columns[:2]) == ["file", "distance [km]"])


def good_files() -> list[tuple[str, bytes]]:
    return [(name, (TRIPS / name).read_bytes()) for name in GOOD]


def test_the_page_without_trips_says_what_to_do():
    at = AppTest.from_file(str(ROOT / PAGE), default_timeout=TIMEOUT)
    at.run()
    assert not problems(at)
    assert any("No trips loaded yet" in i.value for i in at.info)
    # One chart: the chosen vehicle's preset Willans line, the line a trip's seconds are drawn against. Its slopes are
    # the preset's 1/ME above zero and ME·RF below (Eq. 3.12-3.16), checked against the preset's own numbers.
    [chart] = at.get("plotly_chart")
    fig = json.loads(chart.proto.spec)
    assert fig["layout"]["title"]["text"] == "The line each second of a trip is drawn against"
    assert fig["layout"]["title"]["subtitle"]["text"].lower().startswith("2014 bmw i3")
    pt = load_vehicle(logs_view.DEFAULT_VEHICLE).preset
    slopes = {}
    for trace in fig["data"]:
        x, y = (_values(trace[k]) for k in ("x", "y"))
        slopes[trace["name"].split(": ")[1].split(",")[0]] = (y[1] - y[0]) / (x[1] - x[0])
    assert slopes["propel"] == pytest.approx(1 / pt.marginal_efficiency, rel=1e-9)
    assert slopes["brake"] == pytest.approx(pt.marginal_efficiency * pt.regen_fraction, rel=1e-9)


def _values(data) -> list[float]:
    """A Plotly JSON array: a list, or plotly.py's typed array ({"dtype", "bdata"} in base64)."""
    if isinstance(data, dict):
        import base64

        import numpy as np

        return np.frombuffer(base64.b64decode(data["bdata"]), dtype=data["dtype"]).tolist()
    return list(data)


def test_uploaded_trips_are_predicted_and_a_bad_file_is_named_beside_the_good_ones():
    at = AppTest.from_file(str(ROOT / PAGE), default_timeout=TIMEOUT)
    at.run()
    at = upload(at, [*good_files(), ("no speed.csv", NO_SPEED)])
    assert not at.exception, [e.message for e in at.exception]
    [error] = at.error
    assert error.value.startswith("Not loaded: no speed.csv: no speed column")
    table = trips_table(at)
    assert list(table["file"]) == list(GOOD)
    # The table's numbers are the core's: predict_trip with the vehicle's preset (the page's default).
    vehicle = load_vehicle(logs_view.DEFAULT_VEHICLE)
    for name, data in good_files():
        expected = predict_trip(read_log(data, name=name), vehicle, LogParams(powertrain=vehicle.preset)).result
        row = table[table.file == name].iloc[0]
        assert row["measured [Wh]"] == pytest.approx(expected.measured_wh, abs=1e-3)
        assert row["predicted [Wh]"] == pytest.approx(expected.predicted_wh, abs=1e-3)
        assert row["error [%]"] == pytest.approx(expected.error_pct, abs=1e-3)
    assert len(at.get("plotly_chart")) == 2  # battery power over time and the Willans cloud (no fit yet)
    assert at.session_state[state.LOG_FILES].keys() == {*GOOD, "no speed.csv"}  # nothing the user gave is lost


def test_fit_compare_and_use_on_tune():
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=TIMEOUT)
    at.run()
    at.switch_page(PAGE).run()
    at = upload(at, good_files())
    at.button(key="w_logs_fit").click().run()
    assert not problems(at), problems(at)
    params = next(df.value for df in at.dataframe if "fit to the trips" in df.value.columns)
    assert {"EPA Auto-fit", "preset", "90 % low", "90 % high", "bound"} <= set(params.columns)
    assert len(params) == 5  # ME, offset, accessory, RF, cold
    loo = next(df.value for df in at.dataframe if "predicted without it [Wh]" in df.value.columns)
    assert sorted(loo["file"]) == sorted(GOOD)
    assert len(at.get("plotly_chart")) == 3  # the cold curve joins once there is a fit
    fitted = at.session_state[state.LOG_FIT]
    assert fitted is not None
    # Predict with the fit: the radio offers it now.
    at.radio(key="w_logs_source").set_value("fit").run()
    assert not problems(at)
    vehicle = load_vehicle(logs_view.DEFAULT_VEHICLE)
    expected = fit_logs([read_log(data, name=name) for name, data in good_files()], vehicle).fit.params.powertrain
    at.button(key="w_logs_use").click().run()
    assert not problems(at), problems(at)
    assert at.session_state[state.VEHICLE] == logs_view.DEFAULT_VEHICLE
    for name in ("marginal_efficiency", "offset_w", "accessory_w", "regen_fraction"):
        assert at.session_state[state.PARAMS][name] == pytest.approx(getattr(expected, name), rel=1e-9), name
    assert at.session_state[state.FIT_MESSAGE][1].startswith("Opened from the Real-world logs page")


def test_the_sample_button_loads_the_shipped_trips_and_cites_them():
    at = AppTest.from_file(str(ROOT / PAGE), default_timeout=TIMEOUT)
    at.run()
    at.button(key="w_logs_samples").click().run()
    assert not problems(at)
    assert list(trips_table(at)["file"]) == list(logs_view.SAMPLE_TRIPS)
    assert any("10.21227/6jr9-5235" in c.value for c in at.caption)


def test_the_report_page_shows_the_loaded_logs():
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=TIMEOUT)
    at.run()
    at.switch_page(PAGE).run()
    at = upload(at, good_files())
    at.button(key="w_logs_fit").click().run()
    at.switch_page("pages/6_Report.py").run()
    assert not problems(at), problems(at)
    assert any("Real" in h.value and "world logs" in h.value for h in at.subheader)
    assert list(trips_table(at)["file"]) == list(GOOD)
    assert any("predicted without it [Wh]" in df.value.columns for df in at.dataframe)


def _html_report_script():
    """Loads two trips and a file with a hostile name, fits, and writes what the HTML report holds."""
    from html import escape
    from pathlib import Path

    import streamlit as st

    from ui import logs_view, report, state
    from willans_core import load_cycle, load_vehicle

    state.init()
    folder = Path(logs_view.SAMPLE_DIR) / "1hz"
    files = {name: (folder / name).read_bytes() for name in ("TripB13.csv", "TripA24.csv")}
    files["<img src=x onerror=alert(1)>.csv"] = (folder / "TripB13.csv").read_bytes().replace(b"Velocity", b"Veloc")
    state.set_log_files(files)
    logs, errors = logs_view.read_all(files, "auto")
    opts = logs_view.settings()
    logs_view.request_fit(logs_view.fit_inputs(files, errors, "auto", logs_view.vehicle_key(opts["vehicle"]), 0.0))
    content = logs_view.report_content()
    vehicle = load_vehicle("bmw-i3-2017")
    html = report.html(vehicle, load_cycle("udds"), vehicle.preset, content)
    st.text(" | ".join(sorted(content["tables"])) + " || " + " | ".join(sorted(content["figures"])))
    st.text(str(all(escape(report.heading(n)) in html for n in [*content["tables"], *content["figures"]])))
    st.text(str("TripB13.csv" in html and "TripA24.csv" in html))
    st.text(str("<img src=x" in html) + " " + str("&lt;img src=x onerror=alert(1)&gt;.csv" in html))


def test_the_html_report_holds_the_logs_tables_and_figures_with_names_escaped():
    at = AppTest.from_function(_html_report_script, default_timeout=TIMEOUT)
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    listed, headings, names, escaped = (t.value for t in at.text)
    assert listed == "logs_loo | logs_params | logs_trips || logs_cold | logs_power | logs_willans"
    assert headings == "True"
    assert names == "True"
    assert escaped == "False True"  # the bad file's name appears only escaped (in its "not loaded" line)


def test_a_held_parameter_and_a_fitted_regen_limit_reach_the_fit():
    """The CLI could hold parameters (--lock) and fit a regen limit (--regen-limit auto); the page could not. Held
    parameters keep the value the trips were predicted with, shown beside the control, and both choices are part of
    what the fit is remembered by (a change asks for a new fit)."""
    at = AppTest.from_file(str(ROOT / PAGE), default_timeout=TIMEOUT)
    at.run()
    at = upload(at, good_files())
    vehicle = load_vehicle(logs_view.DEFAULT_VEHICLE)
    preset = logs_view.preset_params(vehicle)
    at.multiselect(key="w_logs_locks").set_value(["marginal_efficiency", "cold_w_per_k"]).run()
    assert not problems(at), problems(at)
    held = [c.value for c in at.caption if c.value.startswith("Held fixed:")]
    assert held == [
        f"Held fixed: marginal efficiency ME {100 * preset.powertrain.marginal_efficiency:.4g} %, "
        f"cold loss k_cold {preset.cold_w_per_k:.4g} W/K."
    ], held
    at.radio(key="w_logs_regen_limit").set_value("auto").run()
    at.button(key="w_logs_fit").click().run()
    assert not problems(at), problems(at)
    logs = [read_log(data, name=name) for name, data in good_files()]
    locks = {"marginal_efficiency": preset.powertrain.marginal_efficiency, "cold_w_per_k": preset.cold_w_per_k}
    expected = fit_logs(logs, vehicle, locks=locks, regen_limit="auto").fit.params
    table = next(df.value for df in at.dataframe if "fit to the trips" in df.value.columns)
    me_row = table.iloc[0]
    assert me_row["fit to the trips"] == pytest.approx(100 * preset.powertrain.marginal_efficiency, rel=1e-9)
    assert "locked" in str(me_row["bound"]), table
    fitted = at.session_state[state.LOG_FIT]
    assert fitted[4] == tuple(sorted(locks.items())) and fitted[5] == "auto"
    at.radio(key="w_logs_source").set_value("fit").run()
    shown = next(c.value for c in at.caption if c.value.startswith(vehicle.name.split()[0]) and "offset" in c.value)
    assert f"offset {expected.powertrain.offset_w:.0f} W" in shown, shown
    # Another choice is another fit: the page says the shown fit is not for these settings.
    at.radio(key="w_logs_regen_limit").set_value("none").run()
    assert any("fit again" in i.value for i in at.info), [i.value for i in at.info]
