"""Many users at once (issue #6): 10 simultaneous browser sessions, each on its own vehicle, moving a
slider for 60 s, with no errors and no state leaking between sessions. The latency figures go to the
benchmark (``python benchmarks/bench.py``); this test only asserts correctness under load."""

from __future__ import annotations

import shutil

import pytest

pytestmark = pytest.mark.browser

if shutil.which("chromium") is None:  # CI installs it (scripts/setup_test.sh); a bare machine may not have it
    pytest.skip("chromium is not on PATH; run scripts/setup_test.sh, which installs it", allow_module_level=True)

from benchmarks.load_test import format_report, run_load_test  # noqa: E402

SESSIONS = 10
DURATION_S = 60.0


def test_ten_sessions_for_a_minute_without_errors_or_leaks():
    report = run_load_test(SESSIONS, DURATION_S)
    print(format_report(report))
    assert not report.errors, format_report(report)
    assert not report.leaks, f"sessions that lost their own state: {report.leaks}"
    # Every session got to interact, not just the fastest ones.
    assert all(s["interactions"] >= 1 for s in report.per_session), report.per_session
    assert report.interactions >= SESSIONS
