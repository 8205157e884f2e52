"""Links and state: a link reproduces the view, custom vehicles and locks
included; an invalid custom-vehicle edit keeps the vehicle in use and every typed value.

Each test failed on the build before this change (custom links turned into the BMW i3 with the
custom fit's parameters, locks were not in links, an invalid edit switched the app to the BMW i3).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest
from support import run_page

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import state  # noqa: E402

VEHICLE_PAGE = str(ROOT / "pages/1_Vehicle_and_cycle.py")
TUNE = str(ROOT / "pages/2_Tune.py")
STUDENT_EV = {**state.CUSTOM_DEFAULTS, "name": "Student EV", "a_lbf": 35.5, "city": 140.0, "highway": 120.0}


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def run(script: str, query: dict | None = None) -> AppTest:
    return run_page(script, query, timeout=60)


def by_label(widgets, label):
    [widget] = [w for w in widgets if w.label == label]
    return widget


def use_student_ev(at: AppTest) -> AppTest:
    by_label(at.text_input, "name").set_value("Student EV")
    by_label(at.number_input, "A [lbf]").set_value(35.5)
    by_label(at.number_input, "City (UDDS) [MPGe]").set_value(140.0)
    by_label(at.number_input, "Highway (HWFET) [MPGe]").set_value(120.0)
    at.button[0].click().run()  # "Use this vehicle"
    assert at.session_state[state.VEHICLE] == state.CUSTOM_ID
    return at


def test_a_custom_vehicle_travels_in_its_link():
    at = use_student_ev(run(VEHICLE_PAGE))
    link = {
        k: at.query_params[k][0] if isinstance(at.query_params[k], list) else at.query_params[k]
        for k in at.query_params
    }
    assert link["vehicle"] == state.CUSTOM_ID
    assert json.loads(link["custom"])["name"] == "Student EV"
    fresh = run(TUNE, link)  # the copied link in a new session
    assert fresh.session_state[state.VEHICLE] == state.CUSTOM_ID
    assert fresh.session_state[state.CUSTOM]["a_lbf"] == 35.5
    assert not fresh.warning, [w.value for w in fresh.warning]
    assert any("Student EV" in m.value for m in fresh.markdown)


def test_a_custom_link_without_its_data_applies_none_of_its_parameters():
    at = run(TUNE, {"vehicle": "custom", "me": "0.81", "offset_w": "900"})
    assert at.session_state[state.VEHICLE] == state.DEFAULT_VEHICLE
    params = at.session_state[state.PARAMS]
    bmw_preset = state.load_vehicle(state.DEFAULT_VEHICLE).preset
    assert params["marginal_efficiency"] == bmw_preset.marginal_efficiency  # not the link's 0.81
    assert params["offset_w"] == bmw_preset.offset_w
    [notice] = [w.value for w in at.warning]
    assert "custom vehicle" in notice and "none of the link's parameters" in notice


def test_an_invalid_custom_link_is_refused_with_the_reason():
    bad = {**STUDENT_EV, "city": 5.0}  # below the 10 MPGe limit
    at = run(TUNE, {"vehicle": "custom", "custom": json.dumps(bad)})
    assert at.session_state[state.VEHICLE] == state.DEFAULT_VEHICLE
    [notice] = [w.value for w in at.warning]
    assert "not valid" in notice and "City" in notice


def test_locks_travel_in_links():
    at = run(TUNE, {"vehicle": "nissan-leaf-2016", "locks": "rf,accessory_w"})
    assert at.session_state[state.LOCKS] == {"regen_fraction", "accessory_w"}
    assert at.query_params["locks"] in ("accessory_w,rf", ["accessory_w,rf"])
    bad = run(TUNE, {"locks": "rf,cutoff_mph,<b>x</b>"})
    assert bad.session_state[state.LOCKS] == {"regen_fraction"}
    assert any("cannot be locked" in w.value for w in bad.warning)


@pytest.mark.parametrize(
    ("field", "value", "why"),
    [("City (UDDS) [MPGe]", 5.0, "City"), ("AC recharge [kWh]", 50.0, "above 100 %")],
)
def test_an_invalid_edit_of_the_custom_vehicle_in_use_keeps_it(field, value, why):
    at = use_student_ev(run(VEHICLE_PAGE))
    if field == "AC recharge [kWh]":
        by_label(at.radio, "charging efficiency from").set_value("energies")
        by_label(at.number_input, "usable battery [kWh]").set_value(80.0)
    by_label(at.number_input, field).set_value(value)
    at.button[0].click().run()
    assert not at.exception
    # The summary below the form; an out-of-range value also has its reason below its box.
    errors = [e.value.replace("\\", "") for e in at.error]
    [error] = [e for e in errors if e.startswith("Custom vehicle not used:")]
    assert why in " ".join(errors)
    assert "Still using Student EV" in error
    # The vehicle in use is still the custom one, everywhere: state, selection box, tables and charts.
    assert at.session_state[state.VEHICLE] == state.CUSTOM_ID
    assert at.session_state[state.CUSTOM]["city"] == 140.0
    assert at.selectbox[0].value == state.CUSTOM_ID
    assert by_label(at.number_input, field).value == value  # what was typed stays in the form
    assert not any("BMW" in m.value for m in at.markdown)


def test_a_catalogue_vehicle_opens_auto_fitted():
    # Defaults start near the truth: before the opening auto-fit, the Ioniq 5 and Model 3 opened 24 % from EPA.
    from willans_core.search import search_rows

    [row] = search_rows("ioniq 5 2022", limit=1)
    at = run(TUNE, {"vehicle": row["id"]})
    from test_pages import panel_readout  # the residuals the Tune panel shows, from the state and the core

    readout = panel_readout(at)
    residuals = [float(readout[k].rstrip(" %")) for k in ("City residual", "Highway residual")]
    assert len(residuals) == 2 and all(abs(r) < 1.0 for r in residuals), residuals  # the preset was +23.7 %
    [message] = [m.value for m in (*at.info, *at.warning)]
    assert message.startswith(("Opened at Auto-fit", "Opened at the closest fit"))
    assert "charging efficiency 88.0 %" in message
