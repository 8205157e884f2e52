"""The Tune page's in-browser panel in a real browser: every chart follows a slider, no step is lost, boxes show their step.

The browser modules' shared ``server`` (tests/conftest.py) runs ``streamlit run app.py`` on a free port with a temporary
saved-tunings database; the browser is the system chromium through Playwright. Every wait is for a state of the page
(the panel's render counter, the URL, Streamlit's script state), never a fixed sleep.
"""

from __future__ import annotations

import math
import urllib.parse

import numpy as np
import pytest
from browser_support import (
    MENU_LINKS,
    WAIT_MS,
    page_url,
    require_browser,
    shared_context,
    wait_for_app,
    wait_for_param,
)

from ui.services import DISPLAY
from willans_core import PowertrainParams, load_cycle, load_vehicle, model_net_line, simulate
from willans_core.closed_form import tune_sums
from willans_core.efficiency import efficiency_curves

pytestmark = pytest.mark.browser

#: The Tune panel's box for the offset, named as the parameter registry names it.
OFFSET_BOX = "{} exact [{}]".format(*DISPLAY["offset_w"][:2])

require_browser()

LAPTOP = {"width": 1366, "height": 768}  # the window every page of this module opens in
ME = "marginal efficiency ME [%]"
ME_BOX = "marginal efficiency ME exact [%]"
RENDERED = "(n) => window.willansTune && window.willansTune.lastRender && window.willansTune.lastRender.n > n"
IDLE = """() => {
  const app = document.querySelector('[data-testid="stApp"]');
  const state = app && app.getAttribute('data-test-script-state');
  return state !== 'running' && !document.querySelector('[data-stale="true"]');
}"""
#: What each chart of the panel shows, as one string per chart (data of the Plotly charts, the tables' text).
SNAPSHOT = """() => {
  const plot = (id) => JSON.stringify(document.getElementById(id).data.map((t) => [t.x, t.y, t.name]));
  const star = document.getElementById('family-star');
  return {
    net_line: plot('chart-net'),
    equations: document.getElementById('net-equations').innerText,
    residuals: document.getElementById('metrics').innerText,
    bidirectional: plot('chart-bidirectional'),
    efficiency: plot('chart-efficiency') + JSON.stringify(document.getElementById('chart-efficiency').layout.shapes),
    energy_table: document.getElementById('energy-table').innerText,
    family_point: star.style.left + ',' + star.style.top,
  };
}"""


@pytest.fixture
def context(browser):
    """The browser modules' shared context (``browser_support.shared_context``: the app's JavaScript is compiled once);
    each page a test opens is a Streamlit session of its own, 1366 x 768, and closes after the test."""
    shared = shared_context(browser)
    yield shared
    for page in shared.pages:
        page.close()


def panel(page):
    """The panel's frame, once it has drawn every chart."""
    page.wait_for_selector('iframe[src*="willans_tune"]', timeout=WAIT_MS)
    frame = next(f for f in page.frames if "willans_tune" in f.url)
    frame.wait_for_function(RENDERED, arg=0, timeout=WAIT_MS)
    return frame


def open_tune(context, server, query: str = ""):
    page = context.new_page()
    page.set_viewport_size(LAPTOP)
    page.js_errors = []
    page.on("pageerror", lambda exc: page.js_errors.append(str(exc)))
    page.goto(page_url(server, "Tune", query), wait_until="domcontentloaded")
    frame = panel(page)
    page.wait_for_function(IDLE, timeout=WAIT_MS)
    return page, frame


def renders(frame) -> int:
    return frame.evaluate("() => window.willansTune.renders")


def shown_me(frame) -> str:
    return frame.get_by_label(ME_BOX).input_value()


def url_param(page, key: str) -> str | None:
    return urllib.parse.parse_qs(urllib.parse.urlparse(page.url).query).get(key, [None])[0]


def wait_url(page, key: str, value: str) -> None:
    wait_for_param(page, key, value)
    page.wait_for_function(IDLE, timeout=WAIT_MS)


def test_a_slider_step_and_a_box_step_redraw_and_the_panels_arithmetic_equals_the_core(context, server):
    """Three checks on one Tune page (one page load):

    - Moving a slider updates every chart of the panel (each of its seven views changes), with ASCII signs.
    - A box shows what it steps: the offset box once stepped 0.1 W but showed no decimals (URL 143.1, box 143).
    - The browser evaluation equals the core: at least 200 random parameter sets, regen limits binding in many, the
      panel's arithmetic against simulate.
    """
    page, frame = open_tune(context, server)
    before = frame.evaluate(SNAPSHOT)
    n = renders(frame)
    frame.get_by_role("slider", name=ME).press("ArrowLeft")
    frame.wait_for_function(RENDERED, arg=n)
    after = frame.evaluate(SNAPSHOT)
    assert shown_me(frame) == "91.90"
    changed = {name for name in before if before[name] != after[name]}
    assert changed == set(before), f"not redrawn: {set(before) - changed}"
    assert "−" not in after["residuals"]  # signs are ASCII as in the rest of the app
    # The server has the step before the box is stepped (a move from the panel does not redraw the panel).
    wait_url(page, "me", "0.919")

    # A box shows what it steps.
    box = frame.get_by_label(OFFSET_BOX)
    assert box.input_value() == "143.0"
    n = renders(frame)
    box.press("ArrowUp")
    frame.wait_for_function(RENDERED, arg=n)
    assert box.input_value() == "143.1"
    box.press("Enter")
    wait_url(page, "offset_w", "143.1")
    assert not page.js_errors

    # The panel's arithmetic against the core (window.willansTune.evaluateWith takes its sums and parameters as
    # arguments: what the panel shows does not enter it).
    rng = np.random.default_rng(20_261_216)
    cases = 0
    binding = 0
    for vehicle_id, limit_w in (
        ("bmw-i3-2017", math.inf),
        ("bmw-i3-2017", 15_000.0),
        ("tesla-model-x-lr-2019", 30_000.0),
        ("nissan-leaf-2016", 20_000.0),
    ):
        vehicle = load_vehicle(vehicle_id)
        cycles = [load_cycle(c) for c in ("udds", "hwfet", "us06")]
        sums = tune_sums(vehicle, cycles, cutoff_mps=vehicle.preset.cutoff_mps, max_regen_w=limit_w)
        sets = [
            {
                "marginal_efficiency": float(rng.uniform(0.6, 1.0)),
                "offset_w": float(rng.uniform(0, 2000)),
                "accessory_w": float(rng.uniform(0, 3000)),
                "regen_fraction": float(rng.uniform(0.0, 1.0) if i % 3 else rng.uniform(0.9, 1.0)),
            }
            for i in range(60)
        ]
        got = frame.evaluate(
            "([sums, sets]) => sets.map((p) => window.willansTune.evaluateWith(sums, p))", [sums, sets]
        )
        for p, ev in zip(sets, got, strict=True):
            params = PowertrainParams(**p, cutoff_mps=vehicle.preset.cutoff_mps, max_regen_w=limit_w)
            for cycle in cycles:
                e = simulate(vehicle, cycle, params).energies
                js = ev["cycles"][cycle.cycle_id]
                for field in (
                    "tractive_regen_j",
                    "battery_propel_j",
                    "battery_brake_j",
                    "battery_idle_j",
                    "battery_net_j",
                ):
                    assert js[field] == pytest.approx(float(getattr(e, field)), rel=1e-9, abs=1e-9), (p, field)
                assert js["battery_net_wh_per_mi"] == pytest.approx(float(e.battery_net_wh_per_mi), rel=1e-9)
                binds = p["regen_fraction"] * sums["cycles"][cycles.index(cycle)]["regen_active_min_w"] < -limit_w
                binding += int(binds)
            line = model_net_line(vehicle, params)
            assert ev["model_line"]["slope"] == pytest.approx(line.slope, rel=1e-9)
            assert ev["model_line"]["offset_net_kw"] == pytest.approx(line.offset_net_kw, rel=1e-9)
            curves = efficiency_curves(vehicle, params)
            for key in ("propel_power_w", "regen_power_w", "propel_efficiency", "regen_efficiency"):
                assert np.allclose(ev["efficiency"][key], curves[key], rtol=1e-9, atol=1e-12), key
            cases += 1
    assert cases >= 200
    assert binding >= 60, f"only {binding} runs with a binding regen limit"


def test_fast_key_steps_reach_the_url_plots_a_saved_tuning_and_a_copied_link(context, server, browser):
    """Four checks on one Tune session (one page load, then Plots and Tune by the sidebar menu):

    - Streamlit's Plotly code loads once after the panel has drawn: the first Plotly chart of a session (Plots after
      Tune, whose panel has its own plotly.js) waited 1.3 s for Streamlit's Plotly chart code. It now loads once the
      page is idle and the panel has drawn (ui.components.PRELOAD_SCRIPT), and Plots draws with it instead of
      fetching it again.
    - No step is lost: 4 x ArrowLeft once lost steps; the URL said 0.92 while the thumb showed 91.9.
    - The URL, the Plots page and a saved tuning get the released value, and back on Tune the panel shows it.
    - A copied URL opened in a new tab (a new session) shows the same value.
    """
    page, frame = open_tune(context, server)
    page.wait_for_function("() => window.__willansPlotlyPreload === 'done'", timeout=WAIT_MS)
    # The browser's own record of when the chunk was requested (Tune draws no Streamlit Plotly chart, so only the
    # preload asks for it), against the panel's first frame with every chart drawn, on one clock.
    requested = page.evaluate(
        "() => { const e = performance.getEntriesByType('resource').find((r) => r.name.includes('/PlotlyChart.'));"
        " return e ? performance.timeOrigin + e.startTime : null; }"
    )
    drawn = frame.evaluate("() => window.willansTune.firstDrawnAt")
    assert requested is not None and drawn is not None, (requested, drawn)
    assert requested >= drawn, f"the chunk was requested {drawn - requested:.0f} ms before the panel drew"

    # No step is lost.
    slider = frame.get_by_role("slider", name=ME)
    slider.focus()
    for _ in range(4):
        page.keyboard.press("ArrowLeft")  # no waiting between presses
    frame.wait_for_function("() => document.querySelector('input[type=range]').value === '91.6'")
    assert shown_me(frame) == "91.60"
    wait_url(page, "me", "0.916")
    assert shown_me(frame) == "91.60", "the server's reruns did not move the view back"
    assert frame.get_by_role("slider", name=ME).input_value() == "91.6"
    assert "ME 91.60 %" in page.locator('[data-testid="stSidebar"]').inner_text()
    # A copied URL opened in a new tab (a new Streamlit session: the link alone carries the view) shows the same value.
    other = page.context.new_page()
    try:
        other.set_viewport_size(LAPTOP)
        other.goto(page.url, wait_until="domcontentloaded")
        assert shown_me(panel(other)) == "91.60"
    finally:
        other.close()

    # A saved tuning: the saved-tunings block stores the value the server learnt.
    page.locator('[data-testid="stExpander"] summary', has_text="Saved tunings").click()
    box = page.get_by_label("name for the current parameters")
    box.fill("released")
    box.press("Enter")  # the name reaches the server on its own run, not in the same message as the click
    wait_for_app(page)
    page.get_by_role("button", name="Save", exact=True).click()
    page.get_by_text("ME 91.60 %, offset").first.wait_for(timeout=WAIT_MS)  # other tests save tunings too
    # The Plots page: it has the released value, and draws with the preloaded Plotly code.
    page.locator(MENU_LINKS, has_text="Plots").first.click()
    page.wait_for_function("() => document.querySelector('[data-testid=\"stMain\"] h1')?.innerText === 'Plots'")
    wait_for_app(page)
    assert "ME 91.60 %" in page.locator('[data-testid="stSidebar"]').inner_text()
    assert url_param(page, "me") == "0.916"
    page.wait_for_selector('[data-testid="stPlotlyChart"] .js-plotly-plot svg.main-svg', timeout=WAIT_MS)
    names = page.evaluate("() => performance.getEntriesByType('resource').map((e) => e.name)")
    assert len(names) < 250, "the resource timing buffer (250 entries) is not full, so the count below is whole"
    chunks = [n for n in names if "/PlotlyChart." in n]
    assert len(chunks) == 1, chunks
    # Back on Tune the panel shows it (a new page visit gets the state, not the panel's old arguments).
    page.locator(MENU_LINKS, has_text="Tune").first.click()
    frame = panel(page)
    assert shown_me(frame) == "91.60"
    assert not page.js_errors


#: Every title and subtitle of the panel's charts: its text and its box, the chart's box and its toolbar's box.
TITLE_BOXES_JS = """() => [...document.querySelectorAll('.chart')].flatMap((gd) => {
  const box = (el) => { const r = el.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; };
  const bar = gd.querySelector('.modebar');
  return [...gd.querySelectorAll('.gtitle, .gtitle-subtitle')].map((t) => ({
    chart: gd.id, text: t.textContent, box: box(t), svg: box(gd.querySelector('svg.main-svg')), bar: bar ? box(bar) : null,
  }));
})"""


def test_at_1366x768_the_four_controls_and_the_net_line_show_without_scrolling(context, server):
    # The longest thesis vehicle name on the longest cycle name: every chart title shows whole.
    page, frame = open_tune(context, server, "vehicle=ford-mach-e-er-2021&cycle=us06")
    titles = frame.evaluate(TITLE_BOXES_JS)
    for t in titles:
        (x0, y0, x1, y1), (sx0, sy0, sx1, sy1) = t["box"], t["svg"]
        assert sx0 <= x0 and x1 <= sx1 and sy0 <= y0 and y1 <= sy1, t  # inside its chart: not cut off
        if t["bar"]:  # the toolbar (shown on hover) does not cover it
            bx0, by0, bx1, by1 = t["bar"]
            assert not (bx0 < x1 and x0 < bx1 and by0 < y1 and y0 < by1), t
    texts = {t["text"] for t in titles}
    assert f"2021 Ford Mach-E Extended Range on {load_cycle('us06').name}" in texts, texts
    top = page.locator('iframe[src*="willans_tune"]').bounding_box()["y"]
    bottoms = frame.evaluate(
        """() => [...document.querySelectorAll('.ctl'), document.getElementById('chart-net')]
                 .map((el) => el.getBoundingClientRect().bottom)"""
    )
    assert len(bottoms) == 5
    assert max(bottoms) + top <= 768, (top, bottoms)
    # Sliders long enough for 0.1-point steps of ME by drag: at least one pixel per step of the 60-100 % range.
    width = frame.get_by_role("slider", name=ME).bounding_box()["width"]
    assert width >= 400 + 16, width  # the thumb takes ~16 px of the track
    box = frame.get_by_role("slider", name=ME).bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 8, y)
    page.mouse.down()
    values = []
    for dx in range(1, 6):
        page.mouse.move(box["x"] + 8 + dx, y)
        values.append(float(frame.get_by_role("slider", name=ME).input_value()))
    page.mouse.up()
    steps = np.diff([60.0, *values])
    assert np.all(steps <= 0.1 + 1e-9) and values[-1] > 60.0, values
