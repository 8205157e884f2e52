"""Every figure of every page, drawn by plotly.js in Chromium: sane ticks, no text drawn over text.

The figures come from ``ui.page_figures``, the functions the pages draw their charts from, for three
views: a thesis vehicle on a built-in cycle, an EPA catalogue vehicle, and an uploaded cycle (with each
page's other views: UDDS bag 1, the family coloured by offset, Compare per tonne). All of them go
into one HTML file that one Chromium page loads once, which draws and checks them one at a time. The
thesis view's figures are drawn at the export size (1200 × 700, what the PNG, SVG, ZIP and HTML exports use,
and about the main column's width at 1366 × 768) and at the narrowest width a page gives a chart (a Tune-page
column at 1366 × 768, about 640 px); the other views' at the narrowest width only.
In the browser each visible text element's box (getBoundingClientRect) is checked:

- no tick label holds a number with more than 6 significant digits (float noise such as
  ``94.73666426700259535``);
- no two visible text boxes overlap (legend over axis title, Sankey labels, title over legend);
- every text box lies inside the figure, at least 4 px from its edge (no clipped or flush titles);
- no axis title, tick label or figure title lies inside a plot area (the "ME_net [%]" title sat
  inside the neighbouring panel);
- the power trace's twin axes put 0 mph and 0 kW at the same height;
- Plotly's toolbar (the modebar, drawn here always on, as it shows on hover in the app, with the
  app's toolbar config) covers no text of the figure: no title, subtitle, legend or tick.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pandas as pd
import pytest

from tests import browser_support
from ui import page_figures
from willans_core import cycle_from_csv, load_cycle, load_vehicle, search_vehicles, vehicle_ids
from willans_core.fleet import fleet_results

pytestmark = pytest.mark.browser

#: (name, width, height or None for the figure's own height).
SIZES = [("export", 1200, 700), ("column", 640, None)]
#: The view whose figures are drawn at every size; the other views' are drawn at the narrowest, where text crowds
#: first (each draw costs Plotly 0.3-3 s here, so every size of every view would double the test's time).
EVERY_SIZE_VIEW = "thesis"


def sizes_of(key: str) -> list:
    """The sizes a gallery figure ("view:page/name") is drawn at."""
    return SIZES if key.split(":", 1)[0] == EVERY_SIZE_VIEW else SIZES[-1:]


#: How far every text stays from the figure's edge [px].
EDGE_PX = 4


def _uploaded_cycle():
    """A 200 s trip as a user would upload it: km/h, 1 Hz, with a stop in the middle."""
    lines = ["time_s,speed_kmh"]
    for t in range(201):
        v = 0.0 if t < 5 or 95 <= t <= 105 or t > 195 else min(60.0, 3.0 * min(t - 5, 195 - t, abs(t - 100)))
        lines.append(f"{t},{v:.1f}")
    return cycle_from_csv("\n".join(lines).encode(), name="my_trip.csv")


def _views():
    bmw = load_vehicle("bmw-i3-2017")
    ioniq = search_vehicles("2022 hyundai ioniq 5")[0]
    return {
        "thesis": (bmw, load_cycle("udds"), bmw.preset),
        "catalogue": (ioniq, load_cycle("hwfet"), ioniq.preset),
        "upload": (bmw, _uploaded_cycle(), bmw.preset),
    }


CHECKS_JS = r"""
(root) => {
  const problems = [];
  const sigDigits = SIG_DIGITS_JS;
  const visible = (el) => {
    for (let e = el; e && e.tagName !== 'svg'; e = e.parentElement) {
      const cs = getComputedStyle(e);
      if (cs.display === 'none' || cs.visibility === 'hidden' || parseFloat(cs.opacity) === 0) return false;
    }
    return true;
  };
  const kind = (t) => {
    const cls = t.getAttribute('class') || '';
    const parent = (t.parentElement && t.parentElement.getAttribute('class')) || '';
    if (/tick/.test(parent)) return 'tick';
    if (/^[xy]\d*title$/.test(cls)) return 'axis title';
    if (/gtitle|subtitle/.test(cls)) return 'title';
    if (/legendtext/.test(cls)) return 'legend';
    if (/node-label/.test(cls)) return 'sankey label';
    if (/annotation/.test(cls) || t.closest('.annotation')) return 'annotation';
    return cls || 'text';
  };
  for (const gd of root.querySelectorAll('.fig')) {
    const name = gd.dataset.name;
    const root = gd.querySelector('svg.main-svg').getBoundingClientRect();
    const W = root.width, H = root.height;
    const boxes = [];
    for (const t of gd.querySelectorAll('svg.main-svg text')) {
      const s = t.textContent.trim();
      if (!s || !visible(t)) continue;
      const r = t.getBoundingClientRect();
      if (r.width < 1 || r.height < 1) continue;
      boxes.push({s, k: kind(t), x0: r.left - root.left, x1: r.right - root.left,
                  y0: r.top - root.top, y1: r.bottom - root.top});
    }
    const areas = [];
    const plots = (gd._fullLayout && gd._fullLayout._plots) || {};
    for (const id of Object.keys(plots)) {
      const xa = plots[id].xaxis, ya = plots[id].yaxis;
      areas.push({id, x0: xa._offset, x1: xa._offset + xa._length, y0: ya._offset, y1: ya._offset + ya._length});
    }
    const bar = gd.querySelector('.modebar');
    if (!bar) problems.push(`${name}: no toolbar was drawn`);
    else {
      const m = bar.getBoundingClientRect();
      const mb = {x0: m.left - root.left, x1: m.right - root.left, y0: m.top - root.top, y1: m.bottom - root.top};
      for (const b of boxes)
        if (mb.x0 < b.x1 && b.x0 < mb.x1 && mb.y0 < b.y1 && b.y0 < mb.y1)
          problems.push(`${name}: the toolbar (x ${mb.x0.toFixed(0)}–${mb.x1.toFixed(0)}, y ${mb.y0.toFixed(0)}–` +
            `${mb.y1.toFixed(0)}) covers ${b.k} "${b.s.slice(0, 40)}" (x ${b.x0.toFixed(0)}–${b.x1.toFixed(0)}, ` +
            `y ${b.y0.toFixed(0)}–${b.y1.toFixed(0)})`);
    }
    const overlap = (a, b, tol) => a.x0 + tol < b.x1 && b.x0 + tol < a.x1 && a.y0 + tol < b.y1 && b.y0 + tol < a.y1;
    for (const b of boxes) {
      if (b.k === 'tick' && sigDigits(b.s) > MAX_TICK_DIGITS) problems.push(`${name}: tick "${b.s}" has ${sigDigits(b.s)} significant digits`);
      const edge = ["tick", "axis title"].includes(b.k) ? 1 : 4;
      if (b.x0 < edge || b.y0 < edge || b.x1 > W - edge || b.y1 > H - edge)
        problems.push(`${name}: ${b.k} "${b.s.slice(0, 60)}" reaches the figure's edge ` +
          `(x ${b.x0.toFixed(0)}–${b.x1.toFixed(0)} of ${W.toFixed(0)}, y ${b.y0.toFixed(0)}–${b.y1.toFixed(0)} of ${H.toFixed(0)})`);
      if (['tick', 'axis title', 'title'].includes(b.k))
        for (const a of areas)
          if (overlap(b, a, 2)) { problems.push(`${name}: ${b.k} "${b.s.slice(0, 40)}" lies inside plot area ${a.id}`); break; }
    }
    for (let i = 0; i < boxes.length; i++)
      for (let j = i + 1; j < boxes.length; j++)
        if (overlap(boxes[i], boxes[j], 1.5))
          problems.push(`${name}: ${boxes[i].k} "${boxes[i].s.slice(0, 40)}" overlaps ${boxes[j].k} "${boxes[j].s.slice(0, 40)}"`);
    if (/power_trace/.test(name)) {
      const y = gd._fullLayout.yaxis, y2 = gd._fullLayout.yaxis2;
      const p1 = y.l2p(0), p2 = y2.l2p(0);
      if (!(Math.abs(p1 - p2) <= 1))
        problems.push(`${name}: 0 mph is at ${p1.toFixed(1)} px and 0 kW at ${p2.toFixed(1)} px (twin axes must share a zero)`);
    }
  }
  return problems;
}
""".replace("SIG_DIGITS_JS", browser_support.SIG_DIGITS_JS).replace(
    "MAX_TICK_DIGITS", str(browser_support.MAX_TICK_DIGITS)
)


def _gallery_html(figures: dict) -> str:
    """One HTML page drawing every figure at every size, each checked (``CHECKS_JS``) while it is on the page;
    ``window.RESULT`` resolves to the number drawn and the problems found.

    Each is drawn with the app's toolbar config and the toolbar always on (in the app it shows on hover).
    """
    import plotly.offline

    from ui import export

    config = dict(export.toolbar_config("figure"), displayModeBar=True)

    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><script>",
        plotly.offline.get_plotlyjs(),
        "</script></head><body style='margin:0'><script>const FIGS = [];</script>",
    ]
    for key, fig in figures.items():
        spec = json.loads(fig.to_json())
        for size, width, height in sizes_of(key):
            layout = dict(spec.get("layout", {}), width=width, height=height or spec["layout"].get("height", 450))
            parts.append(
                f"<script>FIGS.push({json.dumps({'name': f'{key} @{size}', 'data': spec['data'], 'layout': layout})});"
                "</script>"
            )
    # One figure at a time: drawn, checked, then removed. (Drawn all at once, each plot's text measurement laid out
    # the whole growing page: 174 figures took 89 s.)
    parts.append(
        f"<script>const CHECK = {CHECKS_JS};\n"
        "window.RESULT = new Promise(resolve => window.addEventListener('load', async () => {"
        " await new Promise(r => setTimeout(r, 0));"  # after the load event, which goto waits for
        " const problems = []; let drawn = 0;"
        " for (const f of FIGS) { const box = document.createElement('div'); const d = document.createElement('div');"
        " d.className = 'fig'; d.dataset.name = f.name; box.appendChild(d); document.body.appendChild(box);"
        f" await Plotly.newPlot(d, f.data, f.layout, {json.dumps(config)});"
        " if (d.querySelector('svg.main-svg')) drawn += 1;"
        " problems.push(...CHECK(box)); Plotly.purge(d); box.remove(); }"
        " resolve({drawn, problems}); }));</script>"
        "</body></html>"
    )
    return "\n".join(parts)


def _page_figures(vehicle, cycle, params, *, view_independent: bool) -> dict:
    """Every figure every page draws for this view, and each page's other views: "page/name" -> (figure, data)."""
    pages = {
        "learn": page_figures.learn(vehicle, cycle, params),
        "vehicle": page_figures.vehicle_and_cycle(vehicle, cycle, params),
        "tune": page_figures.tune(vehicle, cycle, params),
        "tune-offset": {"family": page_figures.tune(vehicle, cycle, params, family_color="offset_w")["family"]},
        "plots": page_figures.plots(vehicle, cycle, params),
        "plots-bag1": {"power_trace": page_figures.plots(vehicle, cycle, params, bag1=True)["power_trace"]},
        "validate": page_figures.validate(vehicle, cycle, params, extra_cycle=None if cycle.built_in else cycle),
        "uncertainty": page_figures.uncertainty(vehicle, cycle, params),
        "label": page_figures.label(vehicle, cycle, params),
        "label-fleet": page_figures.label_fleet(vehicle, cycle, params),
    }
    if view_independent:
        thesis = [load_vehicle(vid) for vid in vehicle_ids()]
        pages["compare"] = page_figures.compare(thesis)
        pages["compare-per-tonne"] = page_figures.compare(thesis, per_tonne=True)
        pages["fleet"] = page_figures.fleet(pd.DataFrame(fleet_results(charge_efficiency=0.88).columns()))
        from ui import logs_view

        # The Real-world logs page's figures, on a shipped trip ("logs/..." keys), drawn once.
        pages["logs"] = {key.split("/", 1)[1]: item for key, item in logs_view.sample_figures().items()}
    else:  # the same for every view: drawn once
        pages["learn"] = {"learn_net_line": pages["learn"]["learn_net_line"]}
    if cycle.cycle_id not in page_figures.BAG1_CYCLES:
        del pages["plots-bag1"]  # the page offers the view only for these cycles
    return {f"{page}/{name}": figs[name] for page, figs in pages.items() for name in figs}


@pytest.fixture(scope="module")
def gallery():
    """Every view's figures, each drawn once: a figure another view already has (the uncertainty block does not
    depend on the cycle, so the upload view's equal the thesis view's) is left out."""
    figures, seen = {}, set()
    for view, (vehicle, cycle, params) in _views().items():
        for key, (fig, _df) in _page_figures(vehicle, cycle, params, view_independent=view == "thesis").items():
            spec = fig.to_json()
            if spec not in seen:
                seen.add(spec)
                figures[f"{view}:{key}"] = fig
    return figures


def test_every_figure_has_sane_ticks_and_no_overlapping_text(gallery, request):
    if browser_support.chromium_path() is None:
        pytest.skip("chromium is not on PATH")
    browser = request.getfixturevalue("browser")  # the run's one Chromium (tests/conftest.py)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gallery.html"
        path.write_text(_gallery_html(gallery), encoding="utf-8")
        page = browser.new_page(viewport={"width": 1600, "height": 1000})
        try:
            # The page holds plotly.js and every figure (several MB): on a loaded machine its load alone took longer
            # than Playwright's default 30 s, so the bound is the suite's generous wait on a condition.
            page.goto(path.as_uri(), wait_until="load", timeout=browser_support.WAIT_MS)
            result = page.evaluate("() => window.RESULT")
            drawn, problems = result["drawn"], result["problems"]
        finally:
            page.close()
    expected = sum(len(sizes_of(key)) for key in gallery)
    assert drawn >= expected, f"only {drawn} of {expected} figures were drawn"
    assert not problems, f"{len(problems)} problem(s):\n" + "\n".join(problems[:80])
