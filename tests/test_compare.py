"""The Compare page takes any vehicles: thesis, EPA catalogue and the custom one."""

from __future__ import annotations

import pytest
from streamlit.testing.v1 import AppTest

from tests.test_pages import ROOT, TIMEOUT, assert_clean, by_label
from ui import state
from willans_core import epa_net_line, load_vehicle, vehicle_ids

COMPARE = "pages/5_Compare.py"
IONIQ = "epa-2022-hyx-ne-u168ea135r-0"


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def compare(query: dict | None = None) -> AppTest:
    at = AppTest.from_file(str(ROOT / COMPARE), default_timeout=TIMEOUT)
    for key, value in (query or {}).items():
        at.query_params[key] = value
    at.run()
    assert_clean(at)
    return at


def table(at: AppTest):
    return at.dataframe[0].value


def test_the_thesis_vehicles_come_first_and_a_catalogue_vehicle_can_be_added():
    at = compare()
    assert list(table(at)["vehicle"]) == [load_vehicle(v).name for v in vehicle_ids()]
    at.multiselect(key="w_compare_vehicles").select(IONIQ).run()
    assert_clean(at)
    row = table(at).iloc[-1]
    assert row["vehicle"] == "2022 Hyundai Ioniq 5" and row["source"] == "EPA catalogue"
    # The EPA net line of the core, to the table's 2 decimals (METHOD.md §4).
    assert row["ME_net [%]"] == pytest.approx(100 * epa_net_line(load_vehicle(IONIQ)).marginal_efficiency_net, abs=0.01)


def test_the_current_catalogue_vehicle_is_compared_by_default():
    at = compare({"vehicle": IONIQ})
    assert "2022 Hyundai Ioniq 5" in list(table(at)["vehicle"])


def test_the_custom_vehicle_in_use_is_compared():
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=TIMEOUT)
    at.run()
    at.switch_page("pages/1_Vehicle_and_cycle.py").run()
    by_label(at.text_input, "name").input("Lab EV")
    at.button[0].click().run()
    assert at.session_state[state.VEHICLE] == state.CUSTOM_ID
    at.switch_page(COMPARE).run()
    assert_clean(at)
    df = table(at)
    assert list(df["source"]).count("custom") == 1
    assert "Lab EV" in list(df["vehicle"])
    assert len(df) == len(vehicle_ids()) + 1


def test_removing_every_vehicle_says_what_to_do():
    at = compare()
    at.multiselect(key="w_compare_vehicles").set_value([]).run()
    assert_clean(at)
    assert any("at least one vehicle" in i.value for i in at.info)


def test_the_table_fits_the_main_column_at_1920_with_every_name_and_unit_kept():
    """Short headers (the full name with its unit in the tooltip and the CSV) and widths that add up to the
    main column at 1920 × 1080 (1460 px, measured in Chromium), so the table needs no horizontal scroll."""
    import json

    at = compare()
    config = {k: v for k, v in json.loads(at.dataframe[0].proto.columns).items() if not k.startswith("_")}
    shown = table(at)
    assert "fitted accessory load [W]" in shown.columns  # the data keep the full names (and the CSV)
    widths = {column: entry.get("width") for column, entry in config.items()}
    assert set(widths) == set(shown.columns) and all(isinstance(w, int) for w in widths.values()), widths
    assert sum(widths.values()) <= 1450, sum(widths.values())  # and 10 px for the border
    for column, entry in config.items():
        if "[" in column:  # a unit: the short header drops it, the tooltip keeps the full name
            assert entry["label"] != column and entry["help"] == column, (column, entry)
    assert config["fitted accessory load [W]"]["label"] == "fit acc."
