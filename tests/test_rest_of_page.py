"""A session's first page draws its first chart first (ui.components.rest_of_page), under Streamlit's AppTest.

A browser sends its locale with every run; AppTest sends one when ``at.context`` names it. With one, the first
run of a session stops right after the page's first chart and the browser asks for the rest (tested in a real
browser in tests/test_browser_charts.py); the next run draws the whole page. Without one (a session that no
browser drives), every run draws the whole page. The static tables above first charts are checked here too.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import components  # noqa: E402

TIMEOUT = 120
BROWSER = {"locale": "en-US", "timezone": "UTC"}
#: Every page that defers its rest, and a heading only that rest draws.
PAGES = {
    "pages/0_Learn.py": "2. The net Willans line of a real car",
    "pages/1_Vehicle_and_cycle.py": None,  # its rest is a second chart and notes, no heading
    "pages/3_Plots.py": "Sensitivity (each input swept, the others held)",
    "pages/4_Validate.py": None,
    "pages/5_Compare.py": None,
    "pages/7_Fleet.py": "Browse a make",
    "pages/8_Label_and_range.py": "Cold weather: the EPA's 20 °F FTP tests",
}


def _run(page: str, context: dict | None) -> AppTest:
    at = AppTest.from_file(str(ROOT / page), default_timeout=TIMEOUT)
    if context:
        at.context = dict(context)
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    return at


def _headings(at: AppTest) -> list[str]:
    return [h.value for h in at.subheader] + [h.value for h in at.header]


GATE = "Drawing the rest of the page…"


def _gated(at: AppTest) -> bool:
    return any(c.value == GATE for c in at.caption)


def _element_count(at: AppTest) -> int:
    """Elements in the main column, the stand-in for the rest (a container, its caption, the component) not counted."""
    return sum(1 for _ in at.main) - (3 if _gated(at) else 0)


@pytest.mark.parametrize("page", list(PAGES), ids=lambda p: Path(p).stem)
def test_a_browsers_first_run_stops_after_the_first_chart_and_the_next_draws_the_rest(page):
    at = _run(page, BROWSER)
    first_charts = len(at.get("plotly_chart"))
    first_elements = _element_count(at)
    assert first_charts == 1, f"{page}: the first run draws the first chart and no other ({first_charts})"
    assert _gated(at), f"{page}: a stand-in says the rest is coming"
    heading = PAGES[page]
    if heading is not None:
        assert heading not in _headings(at), f"{page}: {heading!r} waits for the first chart"
    at.run()  # what the browser's request for the rest does
    assert not at.exception, [e.message for e in at.exception]
    assert _element_count(at) > first_elements, f"{page}: the second run draws the rest"
    assert not _gated(at), page
    if heading is not None:
        assert heading in _headings(at), page


@pytest.mark.parametrize("page", ["pages/3_Plots.py", "pages/8_Label_and_range.py"], ids=lambda p: Path(p).stem)
def test_without_a_browser_the_first_run_draws_the_whole_page(page):
    at = _run(page, None)
    assert len(at.get("plotly_chart")) > 1, page
    assert PAGES[page] in _headings(at), page


def test_the_first_run_of_a_session_is_its_only_stopped_one():
    """The session's first page (Home here) takes the first run; a page opened next draws all of itself."""
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.run()
    assert not at.exception
    at.switch_page("pages/3_Plots.py").run()
    assert not at.exception, [e.message for e in at.exception]
    assert len(at.get("plotly_chart")) > 1
    assert PAGES["pages/3_Plots.py"] in _headings(at)


#: Controls that sit under the chart they drive: a session's first run leaves them to the rest of the page.
CONTROLS_UNDER_CHART = [
    ("pages/0_Learn.py", "slider", "learn_slope"),
    ("pages/7_Fleet.py", "slider", "w_fleet_years"),
    ("pages/7_Fleet.py", "multiselect", "w_fleet_makes"),
    ("pages/5_Compare.py", "multiselect", "w_compare_vehicles"),
    ("pages/5_Compare.py", "toggle", "w_compare_norm"),
]


@pytest.mark.parametrize(("page", "kind", "key"), CONTROLS_UNDER_CHART, ids=lambda v: Path(str(v)).stem)
def test_a_charts_controls_come_with_the_rest_of_the_page(page, kind, key):
    at = _run(page, BROWSER)
    assert key not in [w.key for w in at.get(kind)], f"{page}: {key} waits for the first chart"
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    assert key in [w.key for w in at.get(kind)], f"{page}: the rest draws {key}"


def test_the_first_chart_follows_a_control_set_before_it_is_drawn():
    """Learn's primer chart reads its sliders from the session: a value set there (as a moved slider leaves it)
    shows in the chart's subtitle on a first run, before the slider itself is drawn."""
    at = AppTest.from_file(str(ROOT / "pages/0_Learn.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.session_state["learn_slope"] = 3.0
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    [chart] = at.get("plotly_chart")
    assert "slope 3, offset 1 kW" in chart.proto.spec
    at.run()
    assert at.slider(key="learn_slope").value == 3.0


def test_fleet_with_no_vehicle_left_shows_its_filters_to_widen():
    """The filters sit under the first chart; with none to draw, they come under the notice, and widening them
    brings the chart back. (Coda made EVs for 2012 only, Test Car List.)"""
    at = AppTest.from_file(str(ROOT / "pages/7_Fleet.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.session_state["w_fleet_years"] = (2024, 2024)
    at.session_state["w_fleet_makes"] = ["Coda"]
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    assert any("No vehicle matches these filters" in i.value for i in at.info)
    assert not at.get("plotly_chart")
    assert [w.key for w in at.slider] == ["w_fleet_years"]
    at.multiselect(key="w_fleet_makes").set_value([]).run()
    assert not at.exception, [e.message for e in at.exception]
    assert len(at.get("plotly_chart")) == 2


def test_compare_with_no_vehicle_shows_its_list_to_pick_from():
    """A link naming only unknown vehicles leaves the list empty: the page says so and draws the list, and a pick
    brings the chart."""
    at = AppTest.from_file(str(ROOT / "pages/5_Compare.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.query_params["compare"] = "no-such-car"
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    assert any("Pick at least one vehicle" in i.value for i in at.info)
    assert not at.get("plotly_chart")
    at.multiselect(key="w_compare_vehicles").set_value(["bmw-i3-2017"]).run()
    assert not at.exception, [e.message for e in at.exception]
    assert len(at.get("plotly_chart")) == 1


CUSTOM_FORM_BOX = "A [lbf]"  # the custom-vehicle form's first number box (pages/1_Vehicle_and_cycle.py)


def _number_labels(at: AppTest) -> list[str]:
    return [box.label for box in at.number_input]


def test_a_collapsed_custom_vehicle_form_waits_for_the_rest_and_an_open_one_does_not():
    """Vehicle & cycle's first run leaves the collapsed custom-vehicle form out (ui.components.hidden_until_rest):
    its expander is there, empty; the rest fills it. A link to a custom vehicle opens the expander, and then the
    first run draws the form with the link's values."""
    at = _run("pages/1_Vehicle_and_cycle.py", BROWSER)
    assert [e.label for e in at.expander] == ["Custom vehicle"]
    assert CUSTOM_FORM_BOX not in _number_labels(at)
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    assert CUSTOM_FORM_BOX in _number_labels(at)

    from ui import state

    inputs = dict(state.CUSTOM_DEFAULTS, name="Link car", a_lbf=31.5)
    at = AppTest.from_file(str(ROOT / "pages/1_Vehicle_and_cycle.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.query_params["vehicle"] = state.CUSTOM_ID
    at.query_params["custom"] = state.custom_link_value(inputs)
    at.run()
    assert not at.exception, [e.message for e in at.exception]
    assert _gated(at), "still a first run: the page stops after its chart"
    assert at.number_input(key="w_custom_a_lbf").value == 31.5


def test_a_static_table_shows_every_cell_literally(monkeypatch):
    """Markup in a cell (a pipe would split the row, an asterisk make italics) is shown as typed; NaN is empty,
    floats have ``decimals`` places and number columns are aligned right. (A backslash before punctuation is
    Markdown's escape: "1\\.25" shows as 1.25.)"""
    drawn = []
    monkeypatch.setattr(components.st, "markdown", lambda body, **_kw: drawn.append(body))
    components.static_table(
        pd.DataFrame({"quantity": ["a|b", "*x*", "range"], "value [kWh]": [1.25, 12.5, float("nan")]}), 2
    )
    [table] = drawn
    lines = table.split("\n")
    assert lines[0] == "| quantity | value \\[kWh\\] |"
    assert lines[1] == "| --- | ---: |"
    assert lines[2] == "| a\\|b | 1\\.25 |"
    assert lines[3] == "| \\*x\\* | 12\\.50 |"
    assert lines[4] == "| range |  |"
    assert len(lines) == 5


def _warnings(at: AppTest) -> list[str]:
    return [w.value for w in at.warning]


def test_a_links_notice_stays_on_the_page_when_its_rest_is_drawn():
    """A bad link's notice is shown on the session's first run; the run that draws the rest of the page shows it
    again (it would vanish a second after it appeared), and it is forgotten after that, as before."""
    at = AppTest.from_file(str(ROOT / "pages/3_Plots.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.query_params["vehicle"] = "no-such-car"
    at.run()
    assert not at.exception
    first = [w for w in _warnings(at) if "no-such-car" in w]
    assert first, _warnings(at)
    at.run()  # the rest
    assert [w for w in _warnings(at) if "no-such-car" in w] == first
    at.run()  # the user's next step
    assert not [w for w in _warnings(at) if "no-such-car" in w]


def test_compares_left_out_warning_stays_when_its_rest_is_drawn():
    at = AppTest.from_file(str(ROOT / "pages/5_Compare.py"), default_timeout=TIMEOUT)
    at.context = dict(BROWSER)
    at.query_params["compare"] = "bmw-i3-2017,no-such-car"
    at.run()
    assert not at.exception
    assert any("Left out of the comparison" in w and "no-such-car" in w for w in _warnings(at)), _warnings(at)
    at.run()  # the rest
    assert not at.exception
    assert any("Left out of the comparison" in w and "no-such-car" in w for w in _warnings(at)), _warnings(at)
