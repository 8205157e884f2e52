"""Browser checks of the chart pages at a laptop's 1366 × 768: the toolbar-PNG toast, a first visit and Learn.

Run against the real ``streamlit run app.py`` (tests/browser_support.py) in the system chromium.
"""

from __future__ import annotations

import pytest
from browser_support import (
    MENU_LINKS,
    WAIT_MS,
    exceptions,
    new_context,
    open_page,
    page_paths,
    page_url,
    wait_for_app,
    wait_for_charts,
)

pytestmark = pytest.mark.browser
pytest.importorskip("playwright.sync_api", reason="playwright is not installed (requirements-dev.txt)")

LAPTOP = {"width": 1366, "height": 768}

#: Boxes of the visible text of the page's main column (title, paragraphs, captions, buttons, headings).
MAIN_TEXT_BOXES_JS = """() => Array.from(document.querySelectorAll(
    '[data-testid="stMain"] h1, [data-testid="stMain"] h2, [data-testid="stMain"] h3, [data-testid="stMain"] p,'
    + ' [data-testid="stMain"] button, [data-testid="stMain"] [data-testid="stCaptionContainer"]'))
  .map(e => { const r = e.getBoundingClientRect(); return {text: e.innerText.slice(0, 60), x0: r.left, x1: r.right,
                                                           y0: r.top, y1: r.bottom}; })
  .filter(b => b.text.trim() && b.x1 > b.x0 && b.y1 > b.y0 && b.y1 > 0 && b.y0 < window.innerHeight)"""


@pytest.fixture(scope="module")
def app(server, browser):
    context = new_context(browser, viewport=LAPTOP)
    page = context.new_page()
    yield server, page, page_paths(page, server)
    context.close()


def test_a_toolbar_png_toast_does_not_cover_the_report_pages_text(app):
    """Plotly's "Taking snapshot…" toast outlives a move to another page; it sat over the Report page's text."""
    server, page, paths = app
    open_page(page, server, paths["plots"])
    chart = page.locator('[data-testid="stPlotlyChart"] .js-plotly-plot').first
    chart.hover()
    page.locator('.modebar-btn[data-title*="png" i]').first.click()
    note = page.locator(".plotly-notifier .notifier-note").first
    note.wait_for(state="visible", timeout=WAIT_MS)
    toast_html = page.evaluate("() => document.querySelector('.plotly-notifier').outerHTML")
    page.locator(MENU_LINKS, has_text="Report").first.click()
    page.wait_for_selector('[data-testid="stMain"] h1:has-text("Report")', timeout=WAIT_MS)
    wait_for_app(page)
    # The toast lasts a few seconds; if it has gone, put the same toast back to see where it would be. One script
    # does both, so Plotly cannot remove the toast between the look and the measurement.
    toast = page.evaluate(
        "(html) => { if (!document.querySelector('.plotly-notifier .notifier-note'))"
        " document.body.insertAdjacentHTML('beforeend', html);"
        " const r = document.querySelector('.plotly-notifier .notifier-note').getBoundingClientRect();"
        " return {x0: r.left, x1: r.right, y0: r.top, y1: r.bottom}; }",
        toast_html,
    )
    assert toast["x1"] > toast["x0"] and toast["y1"] > toast["y0"], toast
    covered = [
        b["text"]
        for b in page.evaluate(MAIN_TEXT_BOXES_JS)
        if b["x0"] < toast["x1"] and toast["x0"] < b["x1"] and b["y0"] < toast["y1"] and toast["y0"] < b["y1"]
    ]
    assert not covered, f"the toast at {toast} covers {covered}"
    assert not exceptions(page)


def test_a_new_visitors_first_page_draws_its_first_chart_then_all_the_rest(server, browser, paths):
    """A new session's first page stops after its first chart, and the browser asks for the rest once that chart
    is drawn (ui.components.rest_of_page). In the end every chart and heading of the page is there, no stand-in
    for the rest is left, and the browser asked because the chart was drawn, not because it gave up waiting."""
    context = new_context(browser, viewport=LAPTOP)
    try:
        page = context.new_page()
        page.goto(page_url(server, paths["plots"]), wait_until="domcontentloaded")
        # Plots: the power trace, cumulative energy, the Sankey, the efficiency curve and one sensitivity sweep.
        assert wait_for_charts(page, minimum=5) == 5
        assert page.evaluate("() => document.documentElement.dataset.willansRest") == "chart"
        assert page.locator(".st-key-willans_rest_pending").count() == 0
        assert page.get_by_text("Sensitivity (each input swept, the others held)").count() == 1
        assert not exceptions(page)
    finally:
        context.close()


def test_the_idle_time_imports_wait_while_the_page_in_view_is_still_drawing(server, browser, paths):
    """Home loads Streamlit's chart and table code once it is idle (ui.components.PRELOAD_SCRIPT), but not while a
    first page's rest is still to come: a stand-in for it (put on the page here before Home's own code runs)
    holds the imports, and none of the table code is fetched, until it is gone. Without that wait the table code
    (1.2 MB) was fetched while Fleet's first chart was still being drawn."""
    context = new_context(browser, viewport=LAPTOP)
    try:
        page = context.new_page()
        page.add_init_script(
            "document.addEventListener('DOMContentLoaded', () => { const d = document.createElement('div');"
            " d.className = 'st-key-willans_rest_pending'; d.id = 'stand-in'; document.body.appendChild(d); });"
        )
        page.goto(page_url(server, paths["home"]), wait_until="domcontentloaded")
        # The status names what held the imports at their last look: every element of Home drawn, only the stand-in.
        page.wait_for_function(
            "() => window.__willansPlotlyPreload === 'waiting for the rest of the page'", timeout=WAIT_MS
        )
        fetched = page.evaluate("() => performance.getEntriesByType('resource').map((e) => e.name)")
        assert not [name for name in fetched if "/DataFrame." in name or "/PlotlyChart." in name], "the imports wait"
        page.evaluate("() => document.getElementById('stand-in').remove()")
        page.wait_for_function("() => window.__willansPlotlyPreload === 'done'", timeout=WAIT_MS)
        assert not exceptions(page)
    finally:
        context.close()
