"""Trust in a real browser: six failures once found by hand, which had AppTest tests only (running states none).

- Saved tunings: a save under an existing name overwrote it silently; Delete acted at once with no undo.
- Custom-vehicle edits: an invalid edit to the custom vehicle in use (usable 80 kWh > AC 70 kWh; City = 5 MPGe) switched
  the app to the BMW i3 (selectbox, sidebar, tables and charts disagreeing) and hid the error in a collapsed
  expander.
- Custom-vehicle links: a custom-vehicle link turned into the BMW i3 with the custom fit's parameters; locks were not in links.
- The regen limit: toggling "no regen power limit" on and off replaced the Model X's 398 kW limit with 100.
- The report: the report had slug headings and read "-0.000 %" after an exact fit.
- Running states: no sign that anything was happening: Streamlit's header stayed empty during reruns (with
  ``toolbarMode = "minimal"`` and no menu item Streamlit draws no header toolbar, and its running-status widget
  is part of that toolbar), Auto-fit ran in its button's callback with no feedback, the ZIP of figures rendered
  for up to half a minute in a deferred download with none, and the fleet fits showed only a delayed spinner.

Running states are checked without timing: a MutationObserver installed before the click records every status
line the page writes (a status is written before its work starts, so it is in the DOM while the work runs),
and the final "done" states stay on the page. The ZIP's running state is checked where the whole ZIP is
rendered and downloaded (tests/test_browser.py, the Report test), so its figures are rendered once per run.
Every other wait is on the page's own state, never a sleep.
The browser modules' shared server (tests/conftest.py); pages are batched so the file stays within its time budget.
"""

from __future__ import annotations

import json
import re
import uuid
from pathlib import Path

import pytest
from browser_support import (
    MENU_LINKS,
    TUNE_PANEL,
    WAIT_MS,
    exceptions,
    new_context,
    page_url,
    query,
    require_browser,
    shared_context,
    sidebar,
    wait_for_app,
)

pytestmark = pytest.mark.browser

sync_api = require_browser()
expect = sync_api.expect
expect.set_options(timeout=WAIT_MS)

SIDEBAR = '[data-testid="stSidebar"]'
MAIN = '[data-testid="stMain"]'
STATUS = '[data-testid="stExpander"]'  # st.status is an expander with a state icon
ERROR = '[data-testid="stAlertContentError"]'
CUSTOM_OPTION = "Custom vehicle (your own A, B, C and EPA results)"
ME_BOX = "marginal efficiency ME exact [%]"  # the Tune panel's box for ME

#: A button's label shows whole: not cut (ellipsis or overflow) and on one line.
WHOLE_LABEL = """(b) => {
  const t = b.querySelector('[data-testid="stMarkdownContainer"] p') || b;
  const lineHeight = parseFloat(getComputedStyle(t).lineHeight) || 1.6 * parseFloat(getComputedStyle(t).fontSize);
  return t.scrollWidth <= t.clientWidth + 1 && t.getBoundingClientRect().height < 1.5 * lineHeight;
}"""


@pytest.fixture
def context(browser):
    """The browser modules' shared context (``browser_support.shared_context``: the app's JavaScript is compiled once);
    each page a test opens is a Streamlit session of its own and closes after the test."""
    shared = shared_context(browser)
    yield shared
    for page in shared.pages:
        page.close()


def open_url(context, url: str):
    """A new page (a new Streamlit session) at ``url``, once the app has run; JS errors are collected."""
    page = context.new_page()
    page.js_errors = []
    page.on("pageerror", lambda exc: page.js_errors.append(str(exc)))
    page.goto(url, wait_until="domcontentloaded")
    wait_for_app(page)
    return page


def open_app(context, server, path: str, query: str = ""):
    return open_url(context, page_url(server, path, query))


def go(page, label: str) -> None:
    """Move to another page with the sidebar menu (the same session)."""
    page.locator(MENU_LINKS, has_text=label).first.click()
    page.wait_for_function(
        "(label) => document.querySelector('[data-testid=\"stMain\"] h1')?.innerText.startsWith(label)",
        arg=label.split()[0],
    )
    wait_for_app(page)


def tune_frame(page):
    page.wait_for_selector(TUNE_PANEL)
    frame = next(f for f in page.frames if "willans_tune" in f.url)
    frame.wait_for_function("() => window.willansTune && window.willansTune.lastRender")
    return frame


STATUS_LINES = """() => Array.from(document.querySelectorAll('[data-testid="stExpander"] summary'))
  .filter((s) => s.querySelector('[data-testid^="stExpanderIcon"]:not([data-testid="stExpanderIcon"])'))
  .map((s) => (s.querySelector('[data-testid="stMarkdownContainer"]') || s).innerText.replace(/\\s+/g, ' ').trim())"""


def status_lines(page) -> list[str]:
    """The labels of the status lines (st.status: an expander with a running, done or failed icon) on the page."""
    return page.evaluate(STATUS_LINES)


def chart_titles(page) -> list[str]:
    return page.evaluate(
        """() => Array.from(document.querySelectorAll('[data-testid="stMain"] .js-plotly-plot .gtitle'))
                 .map((t) => t.textContent)"""
    )


def healthy(page) -> None:
    assert not exceptions(page), exceptions(page)[0][:2000]
    assert not page.js_errors, page.js_errors


def in_view(page, locator) -> bool:
    """The element is drawn, not inside a closed expander, and inside the window (where the user is looking)."""
    if not locator.is_visible() or locator.evaluate("(el) => !!el.closest('details:not([open])')"):
        return False
    box = locator.bounding_box()
    height = page.viewport_size["height"]
    return box is not None and box["height"] > 0 and box["y"] >= 0 and box["y"] + box["height"] <= height


# ---- running states: long work shows that it runs --------------------------------------------------------------------


def test_autofit_shows_that_it_runs_and_the_header_can_show_streamlits_running_widget(context, server, browser):
    """Running states: Auto-fit ran in its callback with no feedback; the header had no toolbar to show a running state.
    (And the saved tunings' button labels, and the report after an exact fit, in the same session.)"""
    page = open_app(context, server, "Tune", "vehicle=nissan-leaf-2016&me=0.85")
    tune_frame(page)
    # Streamlit draws its running widget (the running figure and Stop) inside the header toolbar only; the
    # header's menu button is drawn with it, so its presence says the running widget can appear.
    expect(page.locator('[data-testid="stHeader"] [data-testid="stMainMenuButton"]')).to_be_visible()
    # The running status between the click and the drawn result is checked in tests/test_running_states.py: in a
    # browser whether it is ever painted depends on how fast the result follows it (this test once missed it).
    page.get_by_role("button", name="Auto-fit").click()
    expect(page.locator('[data-testid="stAlert"]', has_text="Auto-fit:")).to_be_visible()
    wait_for_app(page)
    assert query(page)["me"] != "0.85" and "ME 85.00 %" not in sidebar(page), "the fitted values are shown"
    assert not status_lines(page), "the running state goes when the result is shown"
    # Saved tunings (fixed before, guarded here): a saved tuning's Load and Delete rendered as "L." and "D" in
    # their narrow column. Each label shows whole, on one line.
    saved_block(page).locator("summary").click()
    save_tuning(page, "fitted")
    for label in ("Load", "Delete"):
        button = page.get_by_role("button", name=label, exact=True).first  # other tests save tunings too
        expect(button).to_be_visible()
        assert button.evaluate(WHOLE_LABEL), f"{label!r} is cut or wrapped"
    healthy(page)

    # The report (fixed before, guarded here): after an exact Auto-fit (residuals of ±1e-13 %) the report read
    # "-0.000 %" and had slugs such as "sensitivity offset w" as headings. The downloaded report, drawn in a page.
    go(page, "Report")
    page.get_by_role("button", name="HTML report (interactive figures)", exact=True).click()  # built on click
    with page.expect_download() as info:
        page.get_by_role("button", name="Save HTML report (interactive figures)").click()
    report = new_context(browser, java_script_enabled=False)  # its text, without drawing 20 figures
    try:
        shown = report.new_page()
        shown.set_content(Path(info.value.path()).read_text(encoding="utf-8"))
        headings = [h.strip() for h in shown.locator("h1, h2, h3").all_inner_texts()]
        body = shown.locator("body").inner_text()
    finally:
        report.close()
    assert "Sensitivity to the offset" in headings, headings
    assert all("_" not in h for h in headings) and "sensitivity offset w" not in " ".join(headings).lower(), headings
    assert "Nissan Leaf" in body and "+0.000 %" in body, "the exact fit's residuals read +0.000 %"
    assert not re.search(r"[-\u2212]0\.0+ %", body), re.findall(r".{40}[-\u2212]0\.0+ %", body)


# ---- the custom vehicle: an invalid edit keeps the one in use, a link reproduces it ----------------------------------


def fill_custom(page, values: dict[str, str]) -> None:
    for label, value in values.items():
        page.get_by_label(label, exact=True).fill(value)
    page.get_by_role("button", name="Use this vehicle").click()
    wait_for_app(page)


def assert_student_ev_everywhere(page) -> None:
    """Selectbox, sidebar, the vehicle's heading and the charts all name the custom vehicle; none the BMW."""
    expect(page.get_by_role("combobox", name=re.compile(r"^vehicle: "))).to_have_value(CUSTOM_OPTION)
    assert "Vehicle: Student EV" in sidebar(page), sidebar(page)
    expect(page.locator(f"{MAIN} h3", has_text="Student EV")).to_have_count(1)
    main = page.locator(MAIN).inner_text()
    titles = chart_titles(page)
    assert titles and "BMW" not in main and not any("BMW" in t for t in titles), titles


def test_an_invalid_edit_of_the_custom_vehicle_in_use_keeps_it_and_shows_the_error_in_view(context, server, browser):
    """Custom-vehicle edits (fixed before this file, guarded here in a browser): after usable 80 kWh > AC 70 kWh the selectbox
    said "Custom vehicle", the sidebar "Student EV" and tables and charts "2017 BMW i3"; after City = 5 MPGe the
    selectbox flipped to the BMW and the error hid in a collapsed expander.

    Then custom-vehicle links (fixed before, guarded here): the custom vehicle's link, with a lock, opened in a fresh browser
    context reproduces the custom vehicle, its parameters and the lock, with no notice.
    """
    page = open_app(context, server, "Vehicle_and_cycle")
    page.locator(f"{STATUS} summary", has_text="Custom vehicle").click()
    fill_custom(
        page,
        {"name": "Student EV", "A [lbf]": "35.5", "City (UDDS) [MPGe]": "140", "Highway (HWFET) [MPGe]": "120"},
    )
    assert_student_ev_everywhere(page)
    used = sidebar(page)

    # Usable 80 kWh with 70 kWh from the wall: a charging efficiency above 100 %.
    page.get_by_text("usable and AC recharge energy").click()
    fill_custom(page, {"usable battery [kWh]": "80", "AC recharge [kWh]": "70"})
    error = page.locator(ERROR, has_text="Custom vehicle not used:")  # below the form (a refused box: below it too)
    expect(error).to_contain_text("Custom vehicle not used:")
    expect(error).to_contain_text("Still using Student EV")
    error.scroll_into_view_if_needed()
    assert in_view(page, error), "the error shows where the user is looking"
    assert_student_ev_everywhere(page)
    assert sidebar(page) == used, "nothing in use changed"
    assert page.get_by_label("usable battery [kWh]", exact=True).input_value() == "80.00"
    assert page.get_by_label("AC recharge [kWh]", exact=True).input_value() == "70.00"

    # City = 5 MPGe (below the 10 MPGe the model allows), from a value again.
    page.get_by_text("a value", exact=True).click()
    fill_custom(page, {"City (UDDS) [MPGe]": "5"})
    beside = page.locator(ERROR, has_text="City (UDDS) [MPGe]: 5 MPGe is out of range: allowed from 10 to 500 MPGe.")
    expect(beside).to_be_visible()  # next to the box
    expect(error).to_contain_text("marked above")
    assert in_view(page, beside)
    assert_student_ev_everywhere(page)
    assert page.get_by_label("City (UDDS) [MPGe]", exact=True).input_value() == "5.00"
    assert page.get_by_label("A [lbf]", exact=True).input_value() == "35.500"
    assert page.get_by_label("name", exact=True).input_value() == "Student EV"

    # Custom-vehicle links: lock the offset on Tune, then open the link in a fresh browser context.
    go(page, "Tune")
    frame = tune_frame(page)
    offset_before = frame.get_by_label("offset exact [W]").input_value()
    frame.get_by_label("lock offset").check()
    page.wait_for_function("() => new URLSearchParams(location.search).get('locks') === 'offset_w'")
    wait_for_app(page)
    link = page.url
    assert query(page)["vehicle"] == "custom" and json.loads(query(page)["custom"])["name"] == "Student EV"
    shown = sidebar(page)
    other = open_url(context, link)  # a new tab: a new Streamlit session, which only the link tells the view
    try:
        other_frame = tune_frame(other)
        wait_for_app(other)
        assert sidebar(other) == shown, "the same vehicle, parameters and lock"
        assert "Student EV" in sidebar(other) and "Locked: offset" in sidebar(other)
        assert not other.locator('[data-testid="stAlertContentWarning"]').all_inner_texts()
        assert other_frame.get_by_label("lock offset").is_checked()
        assert other_frame.get_by_label("offset exact [W]").input_value() == offset_before
        assert query(other) == query(page)
        healthy(other)
    finally:
        other.close()
    healthy(page)


# ---- nothing a user made is lost -------------------------------------------------------------------------------------


def save_tuning(page, name: str) -> None:
    box = page.get_by_label("name for the current parameters")
    box.fill(name)
    box.press("Enter")  # the name reaches the server on its own run, not in the same message as the click
    wait_for_app(page)
    page.get_by_role("button", name="Save", exact=True).click()
    wait_for_app(page)


def saved_block(page):
    """The Tune page's "Saved tunings" expander."""
    return page.locator(STATUS, has=page.locator("summary", has_text="Saved tunings"))


def saved_names(page) -> list[str]:
    """The names of the saved tunings listed for this vehicle (each is a bold line "name: summary")."""
    return [t.split(":")[0].strip() for t in saved_block(page).locator("strong").all_inner_texts()]


def test_a_taken_name_asks_a_delete_undoes_the_regen_limit_comes_back_and_the_fleet_fit_shows_it_ran(context, server):
    """Three checks in one session (one page load: Tune of the Model X, then Fleet by the sidebar menu):

    - Saved tunings: saving under an existing name overwrote it silently, and Delete acted at once with no undo.
    - The regen limit: toggling "no regen power limit" on and off replaced the Model X's 398 kW limit with 100.
    - Running states: the fleet fit showed only a spinner that appears after a delay, and nothing once done. It now
      writes a status before its work and keeps what it did (Label & range's fleet-wide fits do the same:
      tests/test_running_states.py).
    """
    name = f"class run {uuid.uuid4().hex[:6]}"  # the worker's server keeps its tunings for the whole run
    page = open_app(context, server, "Tune", "vehicle=tesla-model-x-lr-2019&me=0.9")
    tune_frame(page)
    saved_block(page).locator("summary").click()
    expect(page.get_by_text("Saved tunings are shared")).to_be_visible()
    save_tuning(page, name)
    expect(page.get_by_text(f"Saved '{name}'.")).to_be_visible()
    assert saved_names(page).count(name) == 1

    def block() -> str:
        return saved_block(page).inner_text()

    # The same name again, with other parameters (ME 95 % typed into the panel's box; the saved-tunings block stays
    # open): the page asks, and nothing is stored until the user says.
    me_box = tune_frame(page).get_by_label(ME_BOX)
    me_box.fill("95")
    me_box.press("Enter")
    page.wait_for_function("() => new URLSearchParams(location.search).get('me') === '0.95'")
    wait_for_app(page)
    assert "ME 95.00 %" in sidebar(page), sidebar(page)
    expect(page.get_by_label("name for the current parameters")).to_be_visible()
    save_tuning(page, name)
    asked = f"A tuning named '{name}' exists for this vehicle. Replace it, or keep both?"
    expect(page.get_by_text(asked)).to_be_visible()
    assert f"{name}: ME 90.00 %" in block(), "the first one is untouched while the page asks"
    page.get_by_role("button", name="Keep both").click()
    wait_for_app(page)
    expect(page.get_by_text(f"Saved '{name} (2)'.")).to_be_visible()
    names = saved_names(page)
    assert name in names and f"{name} (2)" in names, names
    assert f"{name}: ME 90.00 %" in block() and f"{name} (2): ME 95.00 %" in block(), block()

    # Asked again, "Replace it" replaces the one of that name and says so.
    save_tuning(page, name)
    expect(page.get_by_text(asked)).to_be_visible()
    page.get_by_role("button", name="Replace it").click()
    wait_for_app(page)
    expect(page.get_by_text(f"Saved '{name}' (replacing the earlier one).")).to_be_visible()
    assert f"{name}: ME 95.00 %" in block() and saved_names(page).count(name) == 1, block()

    # Delete it, then undo: it comes back under its name with its parameters.
    page.get_by_role("button", name="Delete", exact=True).nth(saved_names(page).index(name)).click()
    wait_for_app(page)
    expect(page.get_by_text(f"Deleted '{name}'.")).to_be_visible()
    assert name not in saved_names(page)
    page.get_by_role("button", name="Undo delete").click()
    wait_for_app(page)
    expect(page.get_by_text(f"Restored '{name}'.")).to_be_visible()
    assert f"{name}: ME 95.00 %" in block()
    healthy(page)

    # The regen limit, on the same page: off and on again gives back the 398 kW it replaced.
    advanced = page.get_by_role("button", name=re.compile(r"^Regen cutoff .* limit 398\.0 kW"))
    advanced.click()
    limit_box = page.get_by_role("spinbutton", name="maximum regen power [kW]")
    expect(limit_box).to_have_value("398.0")
    page.get_by_text("no regen power limit", exact=True).click()
    expect(page.get_by_role("button", name=re.compile(r"no regen power limit$"))).to_be_visible()
    wait_for_app(page)
    assert query(page).get("max_regen_kw") == "none", query(page)
    expect(limit_box).to_be_disabled()
    expect(limit_box).to_have_value("398.0")  # the box keeps showing the limit that comes back
    page.get_by_text("no regen power limit", exact=True).click()
    expect(page.get_by_role("button", name=re.compile(r"limit 398\.0 kW$"))).to_be_visible()
    wait_for_app(page)
    expect(limit_box).to_be_enabled()
    expect(limit_box).to_have_value("398.0")
    assert query(page)["max_regen_kw"] == "398", query(page)
    healthy(page)

    # The fleet fit (at the default charging efficiency: nothing above changed it) shows that it ran and what it did.
    go(page, "Fleet")
    lines = status_lines(page)
    assert any(re.fullmatch(r"\d{3} vehicles fitted at charging efficiency 0\.880", s) for s in lines), lines
    expect(page.locator(f"{STATUS} [data-testid='stExpanderIconCheck']")).to_have_count(1)
    healthy(page)
