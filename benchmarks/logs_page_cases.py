"""The Real-world logs page in Chromium: upload a raw TUM trip, time until its first chart is drawn.

``logs_upload_to_chart``: a fresh browser session (the server warm: one session ran before) opens the
Real-world logs page, uploads ``assets/real_world/tum_bmw_i3/raw/TripB03.csv`` (10 Hz, 2.5 MB, Latin-1)
through the page's file input, and the clock runs from ``set_input_files`` to the first Plotly chart on
the page that draws the trip (titled ``TRIP_CHART_TITLE``; before an upload the page draws the vehicle's
Willans line alone, which also loads Plotly into the tab). Target 1.5 s. Its same-run reference
``upload_floor`` is the same measurement on a minimal Streamlit app that reads the uploaded file with pandas
and draws one Plotly chart of its speed: Streamlit's own floor for "upload a file, see a chart" on this machine. The two are measured alternately, session by
session, so both see the same load. Wall time only: the work is in the server process and the browser.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import textwrap
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
for p in (REPO_ROOT, REPO_ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

RAW = REPO_ROOT / "assets" / "real_world" / "tum_bmw_i3" / "raw" / "TripB03.csv"
FLOOR_APP = textwrap.dedent(
    """
    import io

    import pandas as pd
    import plotly.graph_objects as go
    import streamlit as st

    st.title("Upload floor")  # the pages' readiness check waits for a title
    f = st.file_uploader("a log", type=["csv"])
    if f is not None:
        df = pd.read_csv(io.BytesIO(f.getvalue()), sep=";", encoding="latin-1")
        st.plotly_chart(go.Figure(go.Scatter(y=df.iloc[:, 1].to_numpy()[::10])))
    """
)
_STATE: dict = {}


def _code_root() -> Path:
    bench = sys.modules.get("benchmarks.bench")
    return getattr(bench, "CODE_ROOT", REPO_ROOT)


#: The title of the trip's first chart on the Real-world logs page (before an upload the page shows the vehicle's
#: Willans line alone, so "the first chart" is the one that draws the uploaded trip).
TRIP_CHART_TITLE = "Battery power, measured and predicted"


def _one(browser, url: str, data: Path, title: str | None = None) -> float:
    """Seconds from choosing the file to its chart drawn: the first chart, or the one whose title has ``title``."""
    from browser_support import CHART, WAIT_MS, new_context, wait_for_app

    context = new_context(browser)
    try:
        page = context.new_page()
        page.goto(url)
        wait_for_app(page)
        page.locator('[data-testid="stFileUploader"] input[type="file"]').wait_for(state="attached", timeout=WAIT_MS)
        start = time.perf_counter()
        # A file on disk, as a user picks one: Chromium reads it itself (a buffer handed over by Playwright
        # travels through its driver as base64 and took longer than the page's own work).
        page.locator('[data-testid="stFileUploader"] input[type="file"]').set_input_files(data)
        if title is None:
            page.locator(CHART).first.wait_for(state="visible", timeout=WAIT_MS)
            page.locator(f"{CHART} svg.main-svg").first.wait_for(state="attached", timeout=WAIT_MS)
        else:  # a chart's title is drawn in its SVG, with the chart
            page.locator(f"{CHART} .gtitle", has_text=title).first.wait_for(state="attached", timeout=WAIT_MS)
        return time.perf_counter() - start
    finally:
        context.close()


def _measure(settings) -> None:
    from browser_support import chromium_browser, page_paths, running_app

    runs = 3 if settings.quick else 7
    data = RAW  # the shipped raw trip itself (its name is the file name the page shows)
    with tempfile.TemporaryDirectory(prefix="willans-floor-") as floor_dir:
        (Path(floor_dir) / "app.py").write_text(FLOOR_APP, encoding="utf-8")
        with (
            running_app(app_dir=_code_root()) as app,
            running_app(app_dir=Path(floor_dir)) as floor,
            chromium_browser() as browser,
        ):
            probe = browser.new_page()
            probe.goto(app.url)
            path = page_paths(probe, app)["real-world"]
            probe.close()
            page_url, floor_url = f"{app.url}/{path.lstrip('/')}", floor.url
            _one(browser, page_url, data, TRIP_CHART_TITLE)  # warm both servers: untimed
            _one(browser, floor_url, data)
            page_s, floor_s = [], []
            for _ in range(runs):
                page_s.append(_one(browser, page_url, data, TRIP_CHART_TITLE))
                floor_s.append(_one(browser, floor_url, data))
    _STATE.update(page=page_s, floor=floor_s)


def _collect_page(settings):
    _measure(settings)
    return {"wall": _STATE["page"], "notes": [f"{len(_STATE['page'])} fresh sessions, alternating with upload_floor"]}


def _collect_floor(settings):
    if "floor" not in _STATE:
        _measure(settings)
    return {"wall": _STATE.pop("floor")}


def register(cases) -> None:
    """Append the logs page's browser case and its floor (only where Chromium is installed)."""
    from benchmarks.bench import Case

    if not shutil.which("chromium") or os.environ.get("WILLANS_BENCH_NO_BROWSER"):
        print("benchmarks/logs_page_cases.py: browser cases left out (no chromium, or WILLANS_BENCH_NO_BROWSER set)")
        return
    cases += [
        Case(
            "logs_upload_to_chart",
            collect=_collect_page,
            target_s=1.5,
            unit="ms",
            group="ui",
            reference="upload_floor",
            ratio="cost",
            timeout_s=900.0,
            description="Real-world logs page, fresh session: upload a raw 10 Hz TUM trip -> first chart drawn",
        ),
        Case(
            "upload_floor",
            collect=_collect_floor,
            unit="ms",
            group="baseline",
            counted=False,
            timeout_s=900.0,
            description="baseline: a minimal Streamlit app, upload the same file -> one Plotly chart",
        ),
    ]
