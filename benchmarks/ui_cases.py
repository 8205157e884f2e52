"""Dashboard cases for benchmarks/bench.py: Tune-page rerun, cold start, browser latency, load test.

The browser cases start ``streamlit run app.py`` on a free local port and drive
it with Playwright and the system Chromium; they are left out (with a line
saying so) where Chromium is missing or ``WILLANS_BENCH_NO_BROWSER`` is set.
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
LOAD_SESSIONS = 10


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


def _cold_start(settings):
    from benchmarks.load_test import cold_start_s

    return [cold_start_s() for _ in range(1 if settings.quick else 2)]


def _single_session(settings):
    from benchmarks.load_test import run_load_test

    report = run_load_test(1, 10.0 if settings.quick else 20.0)
    if not report.ok:
        raise RuntimeError("; ".join(report.errors) or "no interactions")
    return [x for s in report.per_session for x in s["latencies_s"]]


_LOAD = {}


def _load(settings):
    from benchmarks.load_test import run_load_test

    report = run_load_test(LOAD_SESSIONS, 15.0 if settings.quick else 60.0)
    _LOAD["report"] = report
    if not report.interactions:
        raise RuntimeError("; ".join(report.errors[:3]) or "no interactions")
    return [x for s in report.per_session for x in s["latencies_s"]]


def _load_notes(result):
    from benchmarks.load_test import format_report

    report = _LOAD.get("report")
    return format_report(report).splitlines() if report else []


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
        print("benchmarks/ui_cases.py: browser cases left out (no chromium, or WILLANS_BENCH_NO_BROWSER set)")
        return
    cases += [
        Case(
            "cold_start",
            collect=_cold_start,
            unit="s",
            description="streamlit run app.py to the Tune page's first drawn chart in Chromium",
            group="ui",
            counted=False,
        ),
        Case(
            "slider_to_chart",
            collect=_single_session,
            unit="ms",
            description="one browser session: slider key press to the page redrawn with the new value",
            group="ui",
            counted=False,
        ),
        Case(
            "load_10_sessions",
            collect=_load,
            unit="ms",
            description=f"{LOAD_SESSIONS} simultaneous browser sessions, each on its own vehicle, moving a slider",
            notes=_load_notes,
            group="ui",
            counted=False,
        ),
    ]
