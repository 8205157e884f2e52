"""Dashboard cases for benchmarks/bench.py: Tune-page rerun, cold start, browser latency, load test.

The browser cases start ``streamlit run app.py`` on a free local port and drive
it with Playwright and the system Chromium (skipped with a note when Chromium
is missing).
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

TUNE_PAGE = "pages/2_Tune.py"


def _tune_rerun(settings):
    """Server time of one Tune-page rerun after a slider move (AppTest, no browser)."""
    from streamlit.testing.v1 import AppTest

    at = AppTest.from_file(str(REPO_ROOT / TUNE_PAGE), default_timeout=60)
    at.run()
    values = [90.0, 91.0, 92.0, 93.0]
    state = {"i": 0}

    def step():
        state["i"] += 1
        at.slider(key="w_marginal_efficiency_slider").set_value(values[state["i"] % len(values)]).run()
        if at.exception:
            raise RuntimeError(at.exception[0].value)

    return step


def _browser_cases():
    from tests import browser_support as bs

    def cold_start(settings):
        def once():
            with bs.running_app() as url, bs.browser() as browser:
                page = browser.new_page()
                bs.open_page(page, url, "tune")

        return once

    def slider_latency(settings):
        stack = bs.ExitStackHolder()
        url = stack.enter(bs.running_app())
        browser = stack.enter(bs.browser())
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        bs.open_page(page, url, "tune")
        return lambda: bs.nudge_slider_and_wait(page)

    return cold_start, slider_latency


def register(cases):
    from benchmarks.bench import Case

    cases.append(
        Case(
            "tune_rerun",
            setup=_tune_rerun,
            target_s=0.300,
            unit="ms",
            description="Tune page: server time of one rerun after a slider move (AppTest)",
            group="ui",
            min_runs=10,
            budget_s=3.0,
        )
    )
    if not shutil.which("chromium") or os.environ.get("WILLANS_BENCH_NO_BROWSER"):
        return
    cold_start, slider_latency = _browser_cases()
    cases.append(
        Case(
            "cold_start",
            setup=cold_start,
            target_s=None,
            unit="s",
            description="streamlit run app.py to the Tune page's first chart in Chromium",
            group="ui",
            warmup=0,
            min_runs=2,
            max_runs=3,
            budget_s=1.0,
            counted=False,
        )
    )
    cases.append(
        Case(
            "slider_to_chart",
            setup=slider_latency,
            target_s=None,
            unit="ms",
            description="browser: slider key press to the updated chart and sidebar",
            group="ui",
            warmup=2,
            min_runs=15,
            budget_s=6.0,
            counted=False,
        )
    )
