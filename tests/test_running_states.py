"""Running states of long work (long work always shows that it runs), through Streamlit's AppTest: what each page writes.

The browser tests (tests/test_trust_browser.py) watch the states as they pass; here the page logic that
needs no browser: the Label & range page's fleet-wide fits keep what they did, and the Report page builds
its ZIP and its HTML report only on the run that asks for them and never offers one made for another view.
"""

from __future__ import annotations

import contextlib
import re
import sys
from pathlib import Path

import pytest
import streamlit
from streamlit.testing.v1 import AppTest
from support import run_page

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import export, renderer, report, state  # noqa: E402

REPORT = str(ROOT / "pages/6_Report.py")
LABEL = str(ROOT / "pages/8_Label_and_range.py")


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def run(script: str, query: dict | None = None) -> AppTest:
    return run_page(script, query, timeout=120)


def test_the_label_pages_fleet_wide_fits_keep_what_they_did():
    at = run(LABEL)
    labels = {s.label: s.state for s in at.status}
    heating = [k for k in labels if re.fullmatch(r"Heating load fitted for \d+ vehicles with a 20 °F result", k)]
    check = [
        k for k in labels if re.fullmatch(r"Label checked for \d{3} catalogue vehicles against fueleconomy.gov", k)
    ]
    assert heating and check, labels
    assert labels[heating[0]] == labels[check[0]] == "complete"


def test_the_zip_is_built_only_when_asked_and_never_offered_for_another_view(monkeypatch):
    if not renderer.chromium_available():  # read here, after conftest's wait for a background install
        pytest.skip("the ZIP needs Chromium (kaleido)")
    calls, formats_seen = [], []

    def fake_zip(figures, formats=("png", "svg"), progress=None):
        """Stands in for kaleido (tests/test_browser.py and test_escaping.py render real ones): counts its calls."""
        calls.append(sorted(figures))
        formats_seen.append(tuple(formats))
        total = len(figures) * len(formats)
        for done in range(total + 1):
            progress(done, total)
        return b"PK-fake-zip"

    monkeypatch.setattr(export, "figures_zip", fake_zip)
    at = run(REPORT, {"vehicle": "nissan-leaf-2016"})
    assert not calls and not _has(at, "w_report_zip") and _has(at, "w_report_zip_prepare")
    at.button(key="w_report_zip_prepare").click().run()
    assert len(calls) == 1 and len(calls[0]) >= 10
    [ready] = [s for s in at.status if s.label.startswith("ZIP ready:")]
    assert ready.state == "complete" and f"{2 * len(calls[0])} images" in ready.label
    assert _has(at, "w_report_zip") and not _has(at, "w_report_zip_prepare")

    at.run()  # another run of the same view: the prepared ZIP is offered, nothing is rendered again
    assert len(calls) == 1 and _has(at, "w_report_zip")

    state_params = dict(at.session_state[state.PARAMS], accessory_w=900.0)  # another parameter set
    at.session_state[state.PARAMS] = state_params
    at.run()
    assert len(calls) == 1, "no ZIP is built on a run that did not ask for one"
    assert not _has(at, "w_report_zip") and _has(at, "w_report_zip_prepare"), "a stale ZIP is never offered"
    assert not [s for s in at.status if s.label.startswith("ZIP ready")]
    assert state.REPORT_ZIP not in at.session_state

    # SVG only: the formats reach the renderer, the count says so, and the ZIP of both formats is not offered for it.
    at.radio(key="w_report_zip_formats").set_value("SVG only").run()
    assert at.button(key="w_report_zip_prepare").label == "Prepare a ZIP of all figures (SVG only)"
    at.button(key="w_report_zip_prepare").click().run()
    assert len(calls) == 2 and formats_seen[-1] == ("svg",)
    [ready] = [s for s in at.status if s.label.startswith("ZIP ready:")]
    assert f"{len(calls[1])} images" in ready.label
    at.radio(key="w_report_zip_formats").set_value("PNG and SVG").run()
    assert not _has(at, "w_report_zip") and _has(at, "w_report_zip_prepare"), "a ZIP of other formats is not offered"


def test_the_html_report_is_built_only_when_asked_under_a_spinner(monkeypatch):
    """The HTML report (about 3 s cold: every figure, 6 MB) was a deferred download: a click, seconds of nothing,
    then the file. It is now built on its button's click under a spinner (``components.slow_download``, as Tune's
    SVGs), then offered to save; another run of the view offers it without building again, another view drops it."""
    calls, spinning = [], []
    real_spinner = streamlit.spinner

    @contextlib.contextmanager
    def recording_spinner(text="", *args, **kwargs):
        spinning.append(text)
        try:
            with real_spinner(text, *args, **kwargs):
                yield
        finally:
            spinning.pop()

    def fake_html(vehicle, cycle, params, logs=None):
        """Stands in for the report's build (tests/test_browser.py downloads the real one): records the spinners."""
        calls.append(list(spinning))
        return f"<html>{vehicle.name}</html>"

    monkeypatch.setattr(report, "html", fake_html)
    monkeypatch.setattr(streamlit, "spinner", recording_spinner)
    at = run(REPORT, {"vehicle": "nissan-leaf-2016"})
    assert not calls, "nothing is built before it is asked for"
    assert _has(at, "w_report_html_build") and not _has(at, "w_report_html")
    at.button(key="w_report_html_build").click().run()
    assert not at.exception, [e.message for e in at.exception]
    assert calls == [["Building the HTML report on the server (a few seconds)…"]], "built once, under the spinner"
    saves = [b for b in at.get("download_button") if b.proto.label == "Save HTML report (interactive figures)"]
    assert len(saves) == 1, "the built report is offered to save (a fragment: only it reran)"

    at.run()  # another run of the same view: the built report is offered in place of its button, not built again
    assert len(calls) == 1 and _has(at, "w_report_html") and not _has(at, "w_report_html_build")

    at.session_state[state.PARAMS] = dict(at.session_state[state.PARAMS], accessory_w=900.0)  # another view
    at.run()
    assert len(calls) == 1, "no report is built on a run that did not ask for one"
    assert not _has(at, "w_report_html") and _has(at, "w_report_html_build"), "a stale report is never offered"
    assert at.session_state["w_report_html_built"] is None


def _has(at: AppTest, key: str) -> bool:
    """The page shows the widget with this key."""
    return any(getattr(w, "key", None) == key for w in [*at.button, *at.get("download_button")])


def test_autofit_shows_its_running_state_before_the_page_draws_the_result(monkeypatch):
    """Auto-fit ran in its callback with no feedback. Now, from the click until the panel has drawn the fitted values,
    the place where the user clicked shows a running status naming what is fitted. Observed here deterministically:
    the panel's drawing is made to stop the run, so the tree is what the user sees while the panel draws (the browser
    test sees the result replace it)."""
    from ui import tune_component

    drawn = tune_component.panel
    calls = []

    def panel_that_stops(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:  # the first run draws as usual; the run after the click stops here
            raise RuntimeError("stopped while the panel draws")
        return drawn(*args, **kwargs)

    monkeypatch.setattr(tune_component, "panel", panel_that_stops)
    at = run(str(ROOT / "pages/2_Tune.py"), {"vehicle": "nissan-leaf-2016", "me": "0.85"})
    assert not at.exception and len(calls) == 1
    at.button(key="w_autofit").click().run()
    running = [s for s in at.status if s.label.startswith("Auto-fit running: fitting")]
    assert len(running) == 1 and running[0].state == "running", [(s.label, s.state) for s in at.status]
    assert "marginal efficiency ME, offset, accessory load, regen fraction RF" in running[0].label
