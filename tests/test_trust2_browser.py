"""Trust, round two, in a real browser: what the server sets is what the Tune panel shows.

Defect 1: the panel kept showing the values it had last drawn whenever the server set values equal to the ones
it had last been sent (Auto-fit back to the opening fit, Reset twice, a saved tuning loaded at the values it was
sent before). The server now bumps a revision at every write of parameters or locks (``ui.state.revision``) and
the panel redraws on a new revision, whatever the values.

The browser modules' shared server (tests/conftest.py). Every wait is on the page's own state (the address bar,
Streamlit's script state, the panel's last drawn values), never a sleep.
"""

from __future__ import annotations

import uuid

import pytest
from browser_support import (
    TUNE_PANEL,
    WAIT_MS,
    page_url,
    query,
    require_browser,
    shared_context,
    sidebar,
    wait_for_app,
)

from willans_core import TUNED_PARAMETERS
from willans_core.catalogue import catalogue_vehicle
from willans_core.params import PARAMS

pytestmark = pytest.mark.browser

sync_api = require_browser()
expect = sync_api.expect
expect.set_options(timeout=WAIT_MS)

MACH_E = "epa-2021-fmx-mma00030-0"  # 2021 Mustang Mach-E RWD: opens at its Auto-fit
ME_SLIDER = "{} [{}]".format(PARAMS["marginal_efficiency"].display_label, PARAMS["marginal_efficiency"].display_unit)
ME_BOX = "{} exact [{}]".format(PARAMS["marginal_efficiency"].display_label, PARAMS["marginal_efficiency"].display_unit)
OFFSET_BOX = "{} exact [{}]".format(PARAMS["offset_w"].display_label, PARAMS["offset_w"].display_unit)
#: True when the panel's last drawn parameters are ``want`` (SI; to the URL's six significant digits).
PANEL_SHOWS = """(want) => {
  const r = window.willansTune && window.willansTune.lastRender;
  if (!r) return false;
  return Object.keys(want).every((k) => Math.abs(r.params[k] - want[k]) <= 1e-5 * Math.max(1, Math.abs(want[k])));
}"""
#: The bound on the panel's redraw once the server's run is over and drawn: its arguments are already in the page.
PANEL_MS = 30_000


@pytest.fixture
def context(browser):
    """The browser modules' shared context (``browser_support.shared_context``: the app's JavaScript is compiled once);
    each page a test opens is a Streamlit session of its own and closes after the test."""
    shared = shared_context(browser)
    yield shared
    for page in shared.pages:
        page.close()


def frame_of(page):
    page.wait_for_selector(TUNE_PANEL)
    frame = next(f for f in page.frames if "willans_tune" in f.url)
    frame.wait_for_function("() => window.willansTune && window.willansTune.lastRender")
    return frame


def url_params(page) -> dict[str, float]:
    q = query(page)
    return {name: float(q[PARAMS[name].url_key]) / PARAMS[name].public_factor for name in TUNED_PARAMETERS}


def assert_panel_is_the_state(page, frame, what: str) -> None:
    """Panel = URL = sidebar, after the server's run is over."""
    wait_for_app(page)
    want = url_params(page)
    try:
        frame.wait_for_function(PANEL_SHOWS, arg=want, timeout=PANEL_MS)
    except sync_api.TimeoutError:
        shown = frame.evaluate("() => window.willansTune.lastRender.params")
        raise AssertionError(f"after {what} the panel shows {shown}, the URL says {want}") from None
    me = PARAMS["marginal_efficiency"].format_display(want["marginal_efficiency"])
    assert frame.get_by_label(ME_BOX).input_value() == me.split()[0], what
    assert f"ME {me}" in sidebar(page), (what, sidebar(page))


def slider_to_minimum(page, frame) -> None:
    """ME's slider to its lowest value (60 %) by the keyboard, and wait for the server to have it."""
    frame.get_by_role("slider", name=ME_SLIDER).press("Home")
    page.wait_for_function("() => new URLSearchParams(location.search).get('me') === '0.6'")
    wait_for_app(page)


def test_autofit_reset_and_load_show_in_the_panel_and_a_refused_box_says_why(context, server):
    """Two checks on one Tune page of the Mach-E RWD (one page load):

    - Defect 1: after a slider move, Auto-fit back to the opening fit, Reset twice and a saved tuning loaded at the
      values the panel was sent before all show in the panel (panel = URL = sidebar).
    - A refused box says why beside it and keeps the entry: ME 105 and offset -50 snapped back with no word; now
      each stays in its box with the reason beside it, nothing refused reaches the server, and a correction applies.
    """
    preset = catalogue_vehicle(MACH_E).preset
    page = context.new_page()
    page.set_viewport_size({"width": 1366, "height": 768})
    page.goto(page_url(server, "Tune", f"vehicle={MACH_E}"), wait_until="domcontentloaded")
    wait_for_app(page)
    frame = frame_of(page)
    assert_panel_is_the_state(page, frame, "opening at Auto-fit")
    opening = url_params(page)

    # Auto-fit after a slider move, back to the values the panel was opened with.
    slider_to_minimum(page, frame)
    page.get_by_role("button", name="Auto-fit").click()
    expect(page.get_by_text("Auto-fit:").first).to_be_visible()
    assert_panel_is_the_state(page, frame, "Auto-fit")
    assert url_params(page) == pytest.approx(opening, rel=1e-5), "the fit from 60 % is the opening fit"

    # Reset, a move, Reset again (the second sets what the first set).
    for attempt in ("first", "second"):
        slider_to_minimum(page, frame)
        page.get_by_role("button", name="Reset to the preset").click()
        page.wait_for_function(
            "(me) => new URLSearchParams(location.search).get('me') === me", arg=f"{preset.marginal_efficiency:.6g}"
        )
        assert_panel_is_the_state(page, frame, f"the {attempt} Reset")

    # A saved tuning loaded after a move.
    name = f"panel {uuid.uuid4().hex[:6]}"
    block = page.locator('[data-testid="stExpander"]', has=page.locator("summary", has_text="Saved tunings"))
    block.locator("summary").click()
    box = page.get_by_label("name for the current parameters")
    box.fill(name)
    box.press("Enter")
    wait_for_app(page)
    page.get_by_role("button", name="Save", exact=True).click()
    expect(page.get_by_text(f"Saved '{name}'.")).to_be_visible()
    slider_to_minimum(page, frame)
    names = [t.split(":")[0].strip() for t in block.locator("strong").all_inner_texts()]
    block.get_by_role("button", name="Load").nth(names.index(name)).click()
    page.wait_for_function(
        "(me) => new URLSearchParams(location.search).get('me') === me", arg=f"{preset.marginal_efficiency:.6g}"
    )
    assert_panel_is_the_state(page, frame, "Load")

    # A refused box, on the same page.
    wait_for_app(page)
    me_url = query(page)["me"]
    for label, typed, why in (
        (ME_BOX, "105", "105 % is out of range: allowed 60 to 100 %. Not applied."),
        (OFFSET_BOX, "-50", "-50 W is out of range: allowed 0 to 2000 W. Not applied."),
    ):
        field = frame.get_by_label(label)
        field.fill(typed)
        field.press("Enter")
        field.blur()
        control = frame.locator(".ctl", has=field)
        expect(control.get_by_role("alert")).to_have_text(why)
        assert field.input_value() == typed, "the entry stays for correction"
        assert field.get_attribute("aria-invalid") == "true"
    wait_for_app(page)
    assert query(page)["me"] == me_url, "nothing refused reached the server"
    # A correction clears the reason and applies.
    field = frame.get_by_label(ME_BOX)
    field.fill("90")
    field.press("Enter")
    page.wait_for_function("() => new URLSearchParams(location.search).get('me') === '0.9'")
    expect(frame.locator(".ctl", has=field).get_by_role("alert")).to_be_hidden()
