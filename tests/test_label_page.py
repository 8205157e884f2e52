"""The Label & range page under Streamlit's AppTest: it runs clean for thesis, catalogue and cold-weather
vehicles, shows the label and range, and its what-if controls move the numbers the way physics says.

Reference: docs/METHOD.md "Label values and range", the 2017 BMW i3's label 129 / 106 City / Highway and 118 combined.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import components  # noqa: E402

PAGE = "pages/8_Label_and_range.py"
TIMEOUT = 90


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def run(vehicle_id: str) -> AppTest:
    at = AppTest.from_file(str(ROOT / PAGE), default_timeout=TIMEOUT)
    at.query_params["vehicle"] = vehicle_id
    at.run()
    assert_clean(at)
    return at


def assert_clean(at: AppTest) -> None:
    found = [f"exception: {e.message}" for e in at.exception] + [f"st.error: {e.value}" for e in at.error]
    assert not found, "\n".join(found)


def metric(at: AppTest, label: str) -> str:
    matches = [m for m in at.metric if m.label == label]
    assert len(matches) == 1, [m.label for m in at.metric]
    return matches[0]


def number(at: AppTest, key: str):
    return next(w for w in at.number_input if w.key == key)


def test_the_page_is_in_the_menu():
    assert (PAGE, "Label & range") in [(p, label) for p, label, _ in components.NAVIGATION]


def test_bmw_label_and_range():
    at = run("bmw-i3-2017")
    assert at.title[0].value == "Label & range"
    assert metric(at, "City label").value == "129 MPGe"
    assert metric(at, "Highway label").value == "106 MPGe"
    assert metric(at, "Combined label").value == "118 MPGe"
    assert metric(at, "Range").value == "113 mi"  # Table 4.1: 114 mi (docs/METHOD.md: −1.1 %)
    assert any("has no confirmed 20 °F result" in i.value for i in at.info)


def test_more_mass_lowers_range_and_a_heating_load_is_labelled_a_what_if():
    at = run("bmw-i3-2017")
    number(at, "w_pi_wi_mass").set_value(200.0).run()
    assert_clean(at)
    delta = metric(at, "what-if range").delta
    assert delta.startswith("-") and delta.endswith("mi")
    number(at, "w_pi_wi_mass").set_value(0.0)
    number(at, "w_pi_wi_extra").set_value(1500.0).run()
    assert_clean(at)
    assert any("what-if on the model, not a measurement" in i.value for i in at.info)
    assert metric(at, "what-if range").delta.startswith("-")


def test_a_what_if_past_a_hard_limit_is_a_clear_error():
    at = run("bmw-i3-2017")
    number(at, "w_pi_wi_me").set_value(20.0).run()  # 92 % + 20 points > 100 %
    assert [e.value for e in at.error] and "cannot be computed" in at.error[0].value
    assert not at.exception


def test_a_catalogue_vehicle_with_a_cold_result_without_usable_energy():
    at = run("epa-2019-tsl-xd219-126944-0")
    assert metric(at, "Range").value == "unknown"
    assert metric(at, "fitted heating load").value.endswith(" W")
    assert any("fueleconomy.gov label implies about" in c.value for c in at.caption)
    number(at, "w_pi_usable_kwh").set_value(98.0).run()
    assert_clean(at)
    assert (
        metric(at, "Range").value.endswith(" mi") and metric(at, "cold range (FTP-75, unadjusted)").value != "unknown"
    )


@pytest.mark.parametrize("vehicle_id", ["bmw-i3-2017", "tesla-model-x-lr-2019", "epa-2021-tsl-yr121-033006-0"])
def test_the_html_report_has_a_label_section(vehicle_id):
    from ui import export, report
    from willans_core import load_cycle, load_vehicle

    vehicle = load_vehicle(vehicle_id)
    items = report.label_items(vehicle, vehicle.preset)
    html = export.html_report("t", [("Label values and range", items)])
    assert "<h2>Label values and range</h2>" in html and "label MPGe" in html
    assert ("20 °F FTP" in html) == (vehicle_id != "bmw-i3-2017")  # the BMW has no cold result
    figs = report.all_figures(vehicle, load_cycle("udds"), vehicle.preset)
    assert {"tornado", "accessory_range"} <= set(figs)
    assert "label_values" in report.tables(vehicle, load_cycle("udds"), vehicle.preset)


def test_parameters_that_miss_epa_warn_and_give_epas_own_label():
    at = AppTest.from_file(str(ROOT / PAGE), default_timeout=TIMEOUT)
    at.query_params["vehicle"] = "bmw-i3-2017"
    at.query_params["me"] = "0.8"  # far from the Table 4.6 value 0.92: the model misses EPA by several %
    at.run()
    assert_clean(at)
    texts = [w.value for w in at.warning]
    assert any("Auto-fit on the Tune page first" in t for t in texts), texts
    # EPA's own unadjusted 184.4 / 151.8 × 0.7 = 129 / 106, combined 118 (docs/METHOD.md "Label values and range")
    assert any("129 / 106 / 118 MPGe" in t for t in texts), texts
    assert not [w for w in warnings_of(run("bmw-i3-2017")) if "Auto-fit" in w]  # the thesis values hit EPA


def warnings_of(at: AppTest) -> list[str]:
    return [w.value for w in at.warning]
