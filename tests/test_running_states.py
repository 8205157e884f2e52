"""Running states of long work (long work always shows that it runs), through Streamlit's AppTest: what each page writes.

The browser tests (tests/test_trust_browser.py) watch the states as they pass; here the page logic that
needs no browser: the Label & range page's fleet-wide fits keep what they did, and the Report page builds
its ZIP only on the run that asks for it and never offers a ZIP made for another view.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest
from support import run_page

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import export, state  # noqa: E402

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


@pytest.mark.skipif(not export.chromium_available(), reason="the ZIP needs Chromium (kaleido)")
def test_the_zip_is_built_only_when_asked_and_never_offered_for_another_view(monkeypatch):
    calls = []

    def fake_zip(figures, formats=("png", "svg"), progress=None):
        """Stands in for kaleido (tests/test_trust_browser.py renders the real one): counts its calls."""
        calls.append(sorted(figures))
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


def _has(at: AppTest, key: str) -> bool:
    """The page shows the widget with this key."""
    return any(getattr(w, "key", None) == key for w in [*at.button, *at.get("download_button")])
