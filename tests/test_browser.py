"""The running app in a real browser, used as a person would: the Tune page's slider and number input
redraw the chart, downloads give files that parse, a copied URL reproduces the view,
and the Report page's exports download (a bad link's notice is checked with hostile links in
tests/test_security_browser.py). The tour of every page from the sidebar menu, and a deep link
on a fresh server's first session, are tests/test_security_browser.py's (its tour carries hostile names).

The session fixture ``server`` (tests/conftest.py) starts ``streamlit run app.py`` on a free port with a temporary saved-tunings
database, shared with the other browser modules; the browser is the system chromium through Playwright. Every wait is on the page's own state
(Streamlit's script-run state, stale elements, drawn charts, the awaited text), never a fixed sleep, and
nothing is retried. Tests take no screenshots: ``python scripts/screenshots.py`` is the only writer of
docs/screenshots.

Every test opens its own page, i.e. its own Streamlit session (a session is one websocket, one page
load); the pages share one browser context, so the app's JavaScript is fetched and compiled once.
"""

from __future__ import annotations

import csv
import json
import re
import zipfile

import pytest
from browser_support import (
    RUNNING_RECORDER,
    WAIT_MS,
    assert_healthy,
    open_page,
    query,
    require_browser,
    shared_context,
    sidebar,
    tune_panel,
    wait_for_app,
    wait_for_charts,
)

from ui.services import DISPLAY

pytestmark = pytest.mark.browser

#: The Tune panel's box for the offset, named as the parameter registry names it.
OFFSET_BOX = "{} exact [{}]".format(*DISPLAY["offset_w"][:2])

sync_api = require_browser()
expect = sync_api.expect
# Assertions wait until their condition holds, up to this bound (Playwright's 5 s default is too short for a page
# that redraws its charts on a loaded 2-core machine).
expect.set_options(timeout=WAIT_MS)

SIDEBAR = '[data-testid="stSidebar"]'


@pytest.fixture
def page(browser):
    """A new page (a new Streamlit session) in the browser modules' shared context; JS errors are collected."""
    pg = shared_context(browser).new_page()
    pg.js_errors = []
    pg.on("pageerror", lambda exc: pg.js_errors.append(str(exc)))
    yield pg
    pg.close()


def panel_text(page, element_id: str) -> str:
    return tune_panel(page).locator(f"#{element_id}").inner_text()


def exact_label(name: str) -> str:
    """The Tune page's exact-value input of a tuned parameter: its registry label and display unit."""
    from willans_core.params import PARAMS

    return f"{PARAMS[name].display_label} exact [{PARAMS[name].display_unit}]"


# ---- Tune ---------------------------------------------------------------------------------------------------------


def test_the_me_slider_moves_the_model_line_and_not_the_epa_line(page, server, paths):
    open_page(page, server, paths["tune"])
    frame = tune_panel(page)
    equations = frame.locator("#net-equations")
    before = equations.inner_text()
    epa_before = before.splitlines()[0]
    city_before = frame.locator('[data-metric="City residual"] .value').inner_text()
    assert "ME 92.00 %" in sidebar(page)

    # Step 0.1 % per key press: evaluated in the browser at once, and the server learns each value.
    slider = frame.get_by_role("slider", name="marginal efficiency ME [%]")
    for step in range(1, 4):
        wait_for_app(page)
        slider.focus()
        page.keyboard.press("ArrowRight")
        expect(page.locator(SIDEBAR)).to_contain_text(f"ME {92 + step / 10:.2f} %")
    expect(equations).not_to_have_text(before)
    assert equations.inner_text().splitlines()[0] == epa_before, "the EPA line comes from EPA data alone"
    assert frame.locator('[data-metric="City residual"] .value').inner_text() != city_before
    page.wait_for_url(re.compile(r"[?&]me=0\.923(&|$)"))
    assert frame.get_by_label("marginal efficiency ME exact [%]").input_value() == "92.30"
    assert_healthy(page)

    # Auto-fit: the model line meets EPA's.
    wait_for_app(page)
    page.get_by_role("button", name="Auto-fit").click()
    expect(page.locator('[data-testid="stAlertContentSuccess"]')).to_contain_text("Auto-fit")
    wait_for_charts(page)
    for label in ("City residual", "Highway residual"):
        expect(frame.locator(f'[data-metric="{label}"] .value')).to_have_text(re.compile(r"^[+-]0\.00 %$"))
    assert equations.inner_text().splitlines()[0] == epa_before
    assert_healthy(page)


def test_chart_csv_and_parameters_json_downloads_parse(page, server, paths):
    open_page(page, server, paths["tune"], "me=0.93")

    # CSV data of the first chart (the net Willans line), among the downloads (built when clicked).
    page.get_by_text("Downloads: chart data").click()
    with page.expect_download() as info:
        page.get_by_role("button", name="CSV data").first.click()
    download = info.value
    assert download.suggested_filename.endswith(".csv")
    assert "2017-BMW-i3" in download.suggested_filename  # export file names carry the car's name, not its id
    with open(download.path(), newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    assert len(header) >= 2 and all(h.strip() for h in header)
    assert "tractive_kw" in header and "battery_kw" in header
    assert len(data) >= 2 and all(len(r) == len(header) for r in data)
    float(data[0][header.index("battery_kw")])

    # The parameters as JSON, inside their expander.
    wait_for_app(page)
    page.get_by_text("Parameters as JSON").first.click()
    button = page.get_by_role("button", name="Download parameters (JSON)")
    expect(button).to_be_visible()
    with page.expect_download() as info:
        button.click()
    download = info.value
    assert download.suggested_filename.endswith(".json")
    with open(download.path(), encoding="utf-8") as f:
        params = json.load(f)
    assert params["marginal_efficiency"] == pytest.approx(0.93)
    assert params["vehicle"] == "bmw-i3-2017"
    assert {"offset_w", "accessory_w", "regen_fraction", "cutoff_mph", "max_regen_kw"} <= set(params)
    assert_healthy(page)


def test_typing_an_exact_value_redraws_and_a_copied_url_reproduces_it(page, browser, server, paths):
    open_page(page, server, paths["tune"])
    frame = tune_panel(page)
    equations = frame.locator("#net-equations")
    before = equations.inner_text()
    for label, typed, shown in (
        (OFFSET_BOX, "250", "offset 250 W"),
        ("marginal efficiency ME exact [%]", "93.37", "ME 93.37 %"),
    ):
        box = frame.get_by_label(label)
        box.fill(typed)
        box.press("Enter")
        expect(page.locator(SIDEBAR)).to_contain_text(shown)
    expect(equations).not_to_have_text(before)
    page.wait_for_url(re.compile(r"[?&]me=0\.9337(&|$)"))
    assert query(page)["offset_w"] == "250"
    assert_healthy(page)
    link = page.url  # what a person copies from the address bar

    pg = page.context.new_page()  # a new tab: a new Streamlit session, which only the link tells the view
    try:
        pg.js_errors = []
        pg.on("pageerror", lambda exc: pg.js_errors.append(str(exc)))
        pg.goto(link, wait_until="domcontentloaded")
        wait_for_charts(pg)
        text = sidebar(pg)
        assert "ME 93.37 %" in text and "offset 250 W" in text
        assert tune_panel(pg).get_by_label("marginal efficiency ME exact [%]").input_value() == "93.37"
        assert tune_panel(pg).locator("#net-equations").inner_text() == equations.inner_text()
        assert_healthy(pg)
    finally:
        pg.close()


def test_report_downloads_an_html_report_and_a_zip_of_svg_figures(page, server, paths):
    open_page(page, server, paths["report"], "vehicle=tesla-model-x-lr-2019&cycle=us06", charts=False)

    page.get_by_role("button", name="HTML report (interactive figures)", exact=True).click()  # built on click
    with page.expect_download(timeout=WAIT_MS) as info:
        page.get_by_role("button", name="Save HTML report (interactive figures)").click()
    html = open(info.value.path(), encoding="utf-8").read()
    assert "2019 Tesla Model X Long Range" in html and html.count("plotly-graph-div") >= 10

    # Rendered on the server with kaleido once asked, with a running state (long work always shows that it runs). The
    # "Prepare" click writes a running status before the work starts, a progress bar counts the images, Streamlit's
    # header shows its running widget; then the download is offered. SVG only: every figure once (tests/test_escaping.py
    # renders PNG and SVG for real, tests/test_running_states.py checks the formats reach the renderer).
    page.get_by_text("SVG only", exact=True).click()
    wait_for_app(page)
    assert page.get_by_role("button", name="Download the ZIP of all figures (SVG only)").count() == 0
    page.evaluate(RUNNING_RECORDER)
    page.get_by_role("button", name="Prepare a ZIP of all figures (SVG only)").click()
    expect(page.locator('[data-testid="stExpander"] summary', has_text="ZIP ready:")).to_be_visible(timeout=2 * WAIT_MS)
    seen = page.evaluate("() => window.__seen")
    assert "running: Preparing the ZIP of all figures…" in seen["statuses"], seen["statuses"]
    assert seen["header"], "Streamlit's running widget showed in the header while the ZIP rendered"
    totals = {int(m[1]) for m in (re.match(r"\d+ of (\d+) images rendered", t) for t in seen["progress"]) if m}
    assert len(totals) == 1 and totals.pop() >= 20, seen["progress"]  # every figure
    with page.expect_download(timeout=WAIT_MS) as info:
        page.get_by_role("button", name="Download the ZIP of all figures (SVG only)").click()
    download = info.value
    assert (
        download.suggested_filename.endswith(".zip")
        and "2019-Tesla-Model-X-Long-Range_us06" in download.suggested_filename
    )
    with zipfile.ZipFile(download.path()) as zf:
        names = zf.namelist()
        assert len(names) >= 20 and all(n.endswith(".svg") for n in names), names
        assert b"<svg" in zf.read(names[0])[:2000]
    assert_healthy(page)
