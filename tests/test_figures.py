"""Figure builders and the report, without a browser: what each chart is told to draw.

The browser test (tests/test_figures_render.py) checks what plotly.js then draws; these check the
numbers the figures carry: a flat response on a sane axis with its note, the power trace's shared
zero, readable report headings and signed percentages.
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from ui import figures, labels, report, services
from willans_core import autofit, load_cycle, load_vehicle


@pytest.fixture(scope="module")
def bmw():
    return load_vehicle("bmw-i3-2017")


def _sensitivity(vehicle, name):
    params = vehicle.preset
    sweep = services.sweeps(vehicle, params, points=21)[name]
    label, unit, factor = services.DISPLAY[name]
    return figures.sensitivity(sweep, getattr(params, name), label, factor, unit)[0]


def test_me_net_is_drawn_flat_against_the_accessory_load_with_a_note(bmw):
    """ME_net does not depend on the accessory load (it adds the same power to both EPA points, METHOD.md §5):
    its panel gets an axis of its value ± 1 % with plain ticks, not Plotly's autoscale of float noise."""
    fig = _sensitivity(bmw, "accessory_w")
    me_net = next(t for t in fig.data if t.name == "ME_net")
    value = float(np.mean(me_net.y))
    axis = fig.layout[f"yaxis{me_net.yaxis[1:]}"]
    assert axis.range is not None
    low, high = axis.range
    assert low < value < high
    assert high - low == pytest.approx(0.02 * value, rel=1e-9)
    assert axis.tickformat == ".2f"
    notes = [a.text for a in fig.layout.annotations]
    assert any(re.sub("<br>", " ", n) == "ME_net does not depend on the accessory load" for n in notes), notes


def test_a_response_that_moves_keeps_an_autoscaled_axis(bmw):
    fig = _sensitivity(bmw, "marginal_efficiency")
    me_net = next(t for t in fig.data if t.name == "ME_net")
    assert fig.layout[f"yaxis{me_net.yaxis[1:]}"].range is None
    assert not any("does not depend" in (a.text or "") for a in fig.layout.annotations)


@pytest.mark.parametrize("x_range", [None, (0, 505)])
def test_the_power_trace_puts_zero_speed_and_zero_power_at_one_height(bmw, x_range):
    result = services.run(bmw, load_cycle("udds"), bmw.preset)
    fig, df = figures.power_trace(services.plot_traces(result), "power", x_range)
    (s_lo, s_hi), (p_lo, p_hi) = fig.layout.yaxis.range, fig.layout.yaxis2.range
    assert -s_lo / (s_hi - s_lo) == pytest.approx(-p_lo / (p_hi - p_lo), abs=1e-12)
    assert p_lo < float(df.battery_kw.min()) and p_hi > float(df.battery_kw.max())  # every value shows
    assert min(fig.layout.yaxis.tickvals) == 0  # no negative speeds on the axis


def test_report_headings_are_words_and_percentages_never_read_minus_zero():
    """An exact Auto-fit leaves residuals of ±1e-13 %; the report showed "-0.000 %" and slugs such as
    "sensitivity offset w" as headings."""
    vehicle = load_vehicle("nissan-leaf-2016")
    exact = autofit(vehicle).params
    params = replace(exact, accessory_w=exact.accessory_w - 1e-3)  # 1 mW less: the residuals go just below zero
    residuals = services.residuals_pct(vehicle, params)
    assert all(-1e-3 < r < 0 for r in residuals.values()), residuals  # the case that printed "-0.000 %"
    html = report.html(vehicle, load_cycle("udds"), params)
    headings = re.findall(r"<h2>(.*?)</h2>", html)
    assert headings and all("_" not in h for h in headings), headings
    assert "sensitivity offset w" not in html.lower()
    assert "Sensitivity to the offset" in headings
    assert not re.search(r"[-\u2212]0\.0+ %", html)


@pytest.mark.parametrize(
    ("value", "text"), [(-1e-13, "+0.000 %"), (0.0, "+0.000 %"), (-0.0004, "+0.000 %"), (-0.0006, "-0.001 %")]
)
def test_signed_pct_never_shows_minus_zero(value, text):
    assert labels.signed_pct(value, 3) == text


def test_every_figure_title_of_the_form_what_colon_which_gets_a_subtitle(bmw):
    fig, _ = figures.speed_trace(load_cycle("udds"), load_cycle("udds").speed_mps)
    assert fig.layout.title.text == "Speed trace"
    assert fig.layout.title.subtitle.text == "UDDS (EPA City)"
    assert figures.pio.templates["willans"].layout.title.pad.l >= 8  # the default template: not flush at the edge


def test_figures_keep_the_report_look_whichever_of_ui_and_streamlit_is_imported_first():
    """Importing Streamlit makes its own Plotly template the default. A script that imported the figures first, then
    Streamlit (``from ui import page_figures`` does, through ui.services), drew every figure on Streamlit's template:
    the title centred and the legend at the top right, over the uncertainty cloud's colour bar."""
    import subprocess
    import sys
    from pathlib import Path

    script = (
        "from ui import page_figures\n"
        "import streamlit\n"
        "from willans_core import load_cycle, load_vehicle\n"
        "v = load_vehicle('bmw-i3-2017')\n"
        "fig = page_figures.plots(v, load_cycle('udds'), v.preset)['cumulative'][0]\n"
        "print(fig.layout.template.layout.legend.orientation, fig.layout.template.layout.title.x)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script],
        cwd=Path(__file__).resolve().parents[1],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["h", "0.0"], out.stdout  # figures._template: legend below, title at the left edge
