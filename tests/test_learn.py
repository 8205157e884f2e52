"""The Learn page: a student's path, every number from willans_core, buttons that try an idea on Tune."""

from __future__ import annotations

import pytest
from streamlit.testing.v1 import AppTest

from tests.test_pages import ROOT, TIMEOUT, assert_clean
from ui import labels, state

LEARN = "pages/0_Learn.py"


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def learn(query: dict | None = None) -> AppTest:
    """The Learn page, reached from the home page (so its buttons can switch to other pages)."""
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=TIMEOUT)
    for key, value in (query or {}).items():
        at.query_params[key] = value
    at.run()
    at.switch_page(LEARN).run()
    assert_clean(at)
    assert [t.value for t in at.title][:1] == ["Learn"]
    return at


def text(at: AppTest) -> str:
    return "\n".join([m.value for m in at.markdown] + [c.value for c in at.caption])


#: The EPA net line's slope and ME_net as the page prints them, by hand from the line's two points [kW]
#: (P_TR, P_bat) = City, Highway. BMW i3: (2.2141, 3.2550), (8.3487, 9.7073): slope 6.4523 / 6.1346 = 1.052,
#: ME_net 1 / 1.0518 = 95.1 %. 2022 Hyundai Ioniq 5 (catalogue): (2.1476, 3.1551), (8.7773, 10.4913): slope
#: 7.3362 / 6.6297 = 1.107, ME_net 1 / 1.1066 = 90.4 %. test_netline.py checks the BMW's points against the thesis.
NET_LINES = {"bmw-i3-2017": ("1.052", "95.1"), "epa-2022-hyx-ne-u168ea135r-0": ("1.107", "90.4")}


@pytest.mark.parametrize("vehicle_id", NET_LINES)
def test_the_net_line_step_states_the_slope_as_rise_over_run_and_me_net_as_its_inverse(vehicle_id):
    """slope = ΔP_bat/ΔP_TR and ME_net = 1/slope (METHOD.md §4), with this vehicle's numbers."""
    at = learn({"vehicle": vehicle_id})
    slope, me_net = NET_LINES[vehicle_id]
    shown = text(at)
    assert "\\Delta P_{bat}/\\Delta P_{TR}$ = " + slope in shown
    assert "ME_{net} = 1/\\text{slope}$ = " + me_net + " %" in shown


def test_every_symbol_is_defined_in_words():
    at = learn()
    shown = text(at)
    for symbol, name in [("RF", "regen_fraction"), ("α", "alpha"), ("β", "beta"), ("f_i", "inertia_factor")]:
        assert f"**{symbol}**" in shown and labels.help_text(name) in shown
    assert labels.help_text("charge_efficiency") in shown
    assert "3. Why ME_net can exceed 100 %" in [h.value for h in at.header]
    assert "past 100 %" in shown


def test_the_me_net_table_shows_me_net_rising_as_regen_falls():
    """Less regen raises the City point more than the Highway point: the net line flattens, ME_net grows."""
    at = learn()
    table = at.dataframe[0].value
    me_net = list(table["model ME_net [%]"])
    assert me_net == sorted(me_net, reverse=True)
    assert me_net[0] > 100  # RF 0 %: above 100 %, which is not an efficiency


def test_a_try_this_button_sets_the_parameter_and_opens_tune():
    at = learn()
    button = next(b for b in at.button if b.label.startswith("Try this: no regen"))
    button.click().run()
    assert_clean(at)
    assert at.session_state[state.PARAMS]["regen_fraction"] == 0.0
    assert [t.value for t in at.title][:1] == ["Tune"]
