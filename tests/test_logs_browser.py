"""The Real-world logs page in the system chromium: upload a raw TUM trip as a person would and see the plots.

The file is one of the two trips shipped byte for byte as published (assets/real_world/tum_bmw_i3/raw/TripB03.csv:
10 Hz, Latin-1, ';'-separated; DOI 10.21227/6jr9-5235). A file without a speed column goes up with it: its message
shows beside the uploader and the good file's charts and table stay. Runs on the shared ``server`` fixture.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from browser_support import CHART, exceptions, new_context, open_page, page_paths, wait_for_charts

pytestmark = pytest.mark.browser
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (requirements-dev.txt)")
expect = sync_api.expect

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "assets" / "real_world" / "tum_bmw_i3" / "raw" / "TripB03.csv"
NO_SPEED = b"time_s,battery_voltage_v,battery_current_a\n0,380,-10\n1,380,-12\n2,380,-11\n"


def test_a_raw_tum_trip_uploads_and_draws_its_charts_beside_a_bad_file(server, browser):
    context = new_context(browser)
    try:
        page = context.new_page()
        paths = page_paths(page, server)
        open_page(page, server, paths["real-world"], charts=False)
        # Before a trip is loaded: the chosen vehicle's Willans line alone (it also loads Plotly into the tab).
        expect(
            page.locator(f"{CHART} .gtitle", has_text="The line each second of a trip is drawn against")
        ).to_have_count(1)
        assert page.locator(CHART).count() == 1
        page.locator('[data-testid="stFileUploader"] input[type="file"]').set_input_files(
            [
                {"name": RAW.name, "mimeType": "text/csv", "buffer": RAW.read_bytes()},
                {"name": "no speed.csv", "mimeType": "text/csv", "buffer": NO_SPEED},
            ]
        )
        expect(page.locator(f"{CHART} .gtitle", has_text="Battery power, measured and predicted")).to_have_count(1)
        charts = wait_for_charts(page, minimum=2)
        assert charts == 2  # battery power over time and the Willans cloud (the cold curve needs a fit)
        assert page.locator(f"{CHART} svg.main-svg").count() >= 2
        titles = page.locator(f"{CHART} .gtitle").all_text_contents()
        assert any("Battery power, measured and predicted" in t for t in titles), titles
        assert any("bi-directional Willans line" in t for t in titles), titles
        # The trips table (its accessible grid) names the trip; the bad file's message names it and what is missing.
        table = page.locator('[data-testid="stDataFrame"]').first
        expect(table.locator('[role="gridcell"]', has_text="TripB03.csv")).to_have_count(1)
        errors = [e.inner_text() for e in page.locator('[data-testid="stAlertContentError"]').all()]
        assert len(errors) == 1 and errors[0].startswith("Not loaded: no speed.csv: no speed column"), errors
        assert exceptions(page) == []
    finally:
        context.close()
