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


# ---- trust, round two: every claim true in every state of its widgets; a glossary; the thesis cited --------------


def test_the_willans_line_caption_is_true_with_and_without_an_offset():
    """With offset 0 the page said the efficiency (40.0 %) was below the marginal efficiency (40.0 %)."""
    at = learn()
    assert "below the marginal efficiency" in text(at)
    at.slider(key="learn_offset").set_value(0.0).run()
    shown = text(at)
    assert "below the marginal efficiency" not in shown
    assert "With no offset the efficiency equals the marginal efficiency 1/2.5 = 40.0 % at every output" in shown


def test_the_autofit_try_this_runs_auto_fit():
    """ "match ... with Auto-fit" opened Tune without fitting."""
    at = learn({"vehicle": "nissan-leaf-2016"})
    next(b for b in at.button if b.key == "learn_try_fit").click().run()
    assert_clean(at)
    assert [t.value for t in at.title][:1] == ["Tune"]
    assert any(m.value.startswith("Auto-fit: exact fit") for m in at.success), [m.value for m in at.success]


def test_the_glossary_explains_the_jargon_and_the_thesis_is_cited():
    from ui import glossary

    at = learn()
    headers = [h.value for h in at.header]
    assert "Glossary" in headers and "The thesis" in headers
    subheaders = [s.value.replace("\\", "") for s in at.subheader]  # the markdown source: escapes out
    for term in (
        "MPGe",
        "UDDS / City",
        "HWFET / Highway",
        "road load A, B, C",
        "prior",
        "posterior",
        "Monte Carlo",
        "0.7 cap",
    ):
        assert term in subheaders, term
    shown = text(at)
    assert "Dan Raymond Harvey" in shown and "Virginia Tech" in shown and "2021" in shown
    assert "Each button sets one parameter" not in shown, "one button sets two"
    assert glossary.TERMS["MPGe"][0] == "mpge"


#: Every page but Learn itself (which holds the glossary) and Report (tables and downloads, no new words).
JARGON_PAGES = [
    "pages/1_Vehicle_and_cycle.py",
    "pages/2_Tune.py",
    "pages/3_Plots.py",
    "pages/4_Validate.py",
    "pages/5_Compare.py",
    "pages/7_Fleet.py",
    "pages/8_Label_and_range.py",
    "pages/9_Real_world_logs.py",
]


@pytest.mark.parametrize("path", JARGON_PAGES)
def test_every_page_links_its_jargon_to_the_glossary(path):
    """Words such as MPGe, UDDS, net Willans line or plausible range were explained on Learn only: each page's own
    text now links them to their glossary entry, and every link points at an entry that exists."""
    import re

    from ui import glossary

    at = AppTest.from_file(str(ROOT / path), default_timeout=TIMEOUT).run()
    assert_clean(at)
    body = "\n".join(str(getattr(e, "value", "")) for e in (*at.caption, *at.markdown))
    anchors = re.findall(rf"\]\({re.escape(glossary.LEARN_PATH)}#([a-z0-9-]+)\)", body)
    entries = {anchor for anchor, _words in glossary.TERMS.values()}
    term_links = [a for a in anchors if a != glossary.GLOSSARY_ANCHOR]
    assert term_links, f"{path}: no word on the page links to its glossary entry"
    assert set(term_links) <= entries, f"{path}: links to entries that do not exist: {set(term_links) - entries}"
