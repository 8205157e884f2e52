"""No input is lost: page inputs survive a visit to another page and travel in a copied link; a refused value stays
in its box with what is wrong and what is allowed next to it; locks kept on a vehicle change are said and undoable.

Found by a walk-through of c061ce6: Label & range's usable energy 88 kWh and what-if +100 kg were 0 again after a
visit to Tune, and Compare's Mach-E + Ioniq 5 were the eight thesis vehicles again; neither was in the URL. A custom
vehicle of mass -500 kg and a what-if mass of -3000 kg did nothing and said nothing (the boxes' min_value refused
them in the browser); locks carried over to the next vehicle in silence.

The whole app (app.py with st.navigation) under AppTest, so that a test moves between pages in one session; a
"copied link" is a new AppTest session given the first one's query parameters.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import state  # noqa: E402
from willans_core import TUNED_PARAMETERS  # noqa: E402

LABEL = "pages/8_Label_and_range.py"
COMPARE = "pages/5_Compare.py"
TUNE = "pages/2_Tune.py"
VEHICLE = "pages/1_Vehicle_and_cycle.py"
MACH_E = "epa-2021-fmx-mma00030-0"
IONIQ_5 = "epa-2022-hyx-ne-u168ea135r-0"  # 2022 Hyundai Ioniq 5 RWD
USABLE = "usable battery energy [kWh] (0 = unknown: no range in miles)"
MASS = "mass change [kg]"


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def app(query: dict | None = None, page: str | None = None) -> AppTest:
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=60)
    for key, value in (query or {}).items():
        at.query_params[key] = value
    at.run()
    if page:
        at.switch_page(page).run()
    assert not at.exception, [e.message for e in at.exception]
    return at


def box(at: AppTest, label: str):
    [found] = [w for w in at.number_input if w.label == label]
    return found


def link(at: AppTest) -> dict:
    return {
        k: at.query_params[k][0] if isinstance(at.query_params[k], list) else at.query_params[k]
        for k in at.query_params
    }


def test_label_inputs_survive_a_visit_to_tune_and_a_copied_link():
    at = app({"vehicle": MACH_E}, LABEL)
    box(at, USABLE).set_value(88.0).run()
    box(at, MASS).set_value(100.0).run()
    at.switch_page(TUNE).run()
    at.switch_page(LABEL).run()
    assert box(at, USABLE).value == 88.0 and box(at, MASS).value == 100.0
    assert "unknown" not in [m.value for m in at.metric if m.label == "Range"]
    url = link(at)
    assert url["usable_kwh"] == "88" and url["wi_mass"] == "100", url
    copied = app(url, LABEL)
    assert box(copied, USABLE).value == 88.0 and box(copied, MASS).value == 100.0
    assert [m.value for m in copied.metric if m.label == "Range"] == [m.value for m in at.metric if m.label == "Range"]


def test_the_compare_list_survives_a_visit_to_tune_and_a_copied_link():
    at = app(page=COMPARE)
    at.multiselect(key="w_compare_vehicles").set_value([MACH_E, IONIQ_5]).run()
    at.switch_page(TUNE).run()
    at.switch_page(COMPARE).run()
    assert at.multiselect(key="w_compare_vehicles").value == [MACH_E, IONIQ_5]
    url = link(at)
    assert url["compare"] == f"{MACH_E},{IONIQ_5}"
    copied = app(url, COMPARE)
    assert copied.multiselect(key="w_compare_vehicles").value == [MACH_E, IONIQ_5]


def test_a_refused_what_if_says_why_next_to_the_box_and_keeps_the_value():
    at = app(page=LABEL)
    box(at, MASS).set_value(-3000.0).run()
    assert box(at, MASS).value == -3000.0, "the typed value stays for correction"
    errors = [e.value.replace("\\", "") for e in at.error]  # the markdown source: escapes out
    assert (
        "mass change [kg]: -3,000 kg is out of range: allowed from -1,000 to 2,000 kg. Not applied; correct the value."
        in errors
    )
    assert any(w.value.startswith("No what-if computed") for w in at.warning)
    at.switch_page(TUNE).run()
    at.switch_page(LABEL).run()
    assert box(at, MASS).value == -3000.0
    assert "wi_mass" not in link(at), "a refused value never goes into the link"


def test_a_refused_custom_mass_says_why_next_to_the_box_and_keeps_the_value():
    at = app(page=VEHICLE)
    box(at, "test mass (EPA ETW) [kg]").set_value(-500.0)
    at.button[0].click().run()  # "Use this vehicle" (the custom-vehicle form's submit)
    errors = [e.value.replace("\\", "") for e in at.error]  # the markdown source: escapes out
    assert "test mass (EPA ETW) [kg]: -500 kg is out of range: allowed from 300 to 10,000 kg." in errors, errors
    assert box(at, "test mass (EPA ETW) [kg]").value == -500.0
    assert at.session_state[state.VEHICLE] == "bmw-i3-2017"


def test_locks_kept_on_a_vehicle_change_are_said_and_can_be_released():
    at = app(page=TUNE)
    p = at.session_state[state.PARAMS]
    at.session_state[state.TUNE_WIDGET] = {
        "seq": "t:1",
        "params": {n: p[n] for n in TUNED_PARAMETERS},
        "locks": ["offset_w"],
    }
    at.run()
    at.switch_page(VEHICLE).run()
    at.selectbox(key="w_vehicle").set_value(MACH_E).run()
    at.switch_page(TUNE).run()
    notes = [i.value for i in at.info]
    assert any(n.startswith("Locks kept from 2017 BMW i3") and "offset" in n for n in notes), notes
    at.button(key="w_lock_release").click().run()
    assert at.session_state[state.LOCKS] == set()
    assert not any(i.value.startswith("Locks kept") for i in at.info)
