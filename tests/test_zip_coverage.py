"""The Report page's ZIP holds a file for every chart a user can see, and files are named after the car.

On c061ce6 the ZIP (ui.report.all_figures) left out Validate's, Compare's, Fleet's and the label page's charts, though
the README said every figure, and file names used ids (``willans_epa-2021-fmx-mma00030-0_udds_...``). Every chart
of every page carries its download file name in its toolbar config (ui.components.chart, and the Tune panel's
``toolbar``); the ZIP's entries are ``<that name>.png`` and ``.svg`` (pages/6_Report.py). Here each page runs under
AppTest (with Tune's uncertainty block on), every chart's file name is collected and each must be one of the ZIP's
figures (``ui.report.zip_figures``, named as the Report page names them), without rendering the images (the whole
ZIP is rendered and opened in tests/test_browser.py).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from streamlit.testing.v1 import AppTest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import components, report, state, tune_component  # noqa: E402
from willans_core import PowertrainParams, load_cycle, load_vehicle  # noqa: E402

MACH_E = "epa-2021-fmx-mma00030-0"  # 2021 Mustang Mach-E RWD, a catalogue vehicle
#: Real-world logs draws charts only with trips loaded; the Report page adds those to the ZIP from the same builder
#: (ui.logs_view.report_content, tests/test_logs_page.py).
PAGES = [
    path
    for path, _label, _icon in components.NAVIGATION
    if path not in ("app.py", "pages/6_Report.py", "pages/9_Real_world_logs.py")
]


@pytest.fixture(autouse=True)
def _private_tunings_db(tmp_path, monkeypatch):
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))


def chart_file_names(at: AppTest) -> set[str]:
    return {json.loads(e.proto.config)["toImageButtonOptions"]["filename"] for e in at.get("plotly_chart")}


def panel_file_names(vehicle, cycle, params) -> set[str]:
    """The Tune panel's charts' file names: the toolbar configs in the data the panel is sent."""
    blob, _id = tune_component.panel_data(vehicle, cycle, params.cutoff_mps, params.max_regen_w)
    return {cfg["toImageButtonOptions"]["filename"] for cfg in json.loads(blob)["toolbar"].values()}


def test_the_zip_holds_every_chart_of_every_page_named_after_the_car():
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=120)
    at.query_params["vehicle"] = MACH_E
    at.run()
    seen: dict[str, set[str]] = {}
    for path in PAGES:
        at.switch_page(path).run()
        if path == "pages/2_Tune.py":
            at.toggle(key="w_unc_show").set_value(True).run()
        assert not at.exception, (path, [e.message for e in at.exception])
        seen[path] = chart_file_names(at)
    vehicle, cycle = load_vehicle(MACH_E), load_cycle("udds")
    params = PowertrainParams(**at.session_state[state.PARAMS])
    seen["Tune panel"] = panel_file_names(vehicle, cycle, params)
    slug = state.slug_of(vehicle.name, cycle.cycle_id)
    in_zip = {components.file_stem(name, slug) for name in report.zip_figures(vehicle, cycle, params)}
    for path, names in seen.items():
        assert names, f"{path} drew no chart"
        missing = names - in_zip
        assert not missing, f"{path}: charts a user sees that the ZIP leaves out: {sorted(missing)}"
        for name in names:
            assert "Mustang-Mach-E" in name and MACH_E not in name, name


def test_an_svg_is_built_under_a_spinner_then_saved_with_the_cars_name():
    """Server-rendered SVG downloads took 5-7 s with no sign of work (a deferred download). Tune's (its charts are
    the panel's, not on the page as Plotly charts, whose SVG the browser draws) now build under a spinner
    (``components.slow_download``, a fragment: only it reruns), then are offered to save."""
    from ui import renderer

    if not renderer.chromium_available():
        pytest.skip("server-side SVG export needs Chromium")
    at = AppTest.from_file(str(ROOT / "pages/2_Tune.py"), default_timeout=120)
    at.query_params["vehicle"] = MACH_E
    at.run()
    at.toggle(key="w_downloads").set_value(True).run()
    build = next(b for b in at.button if b.label == "SVG image")
    build.click().run()
    assert not at.exception, [e.message for e in at.exception]
    saves = [e for e in at.get("download_button") if e.proto.label == "Save SVG image"]
    assert len(saves) == 1, "the built image is offered to save, in place of its button"
