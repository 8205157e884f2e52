"""Numbers that agree and read right (a walk-through of c061ce6 found each of these wrong).

- The HTML report printed "NaN" in the label table's range column (the page says "no data") and
  ``0.9359999999999999`` in its parameter JSON.
- Compare's caption said an empty cell means no exact fit, but a vehicle without one had its fit columns filled.
- The README said the label check covers 186 vehicles; the page (willans_core.label_check) covers 197.
- Validate's prediction chart named cycles by id (udds) where its other chart uses names (City).
"""

from __future__ import annotations

import re
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from ui import page_figures, report, services  # noqa: E402
from willans_core import autofit, load_cycle, load_vehicle  # noqa: E402
from willans_core.label_check import label_check  # noqa: E402

MACH_E = "epa-2021-fmx-mma00030-0"  # a catalogue vehicle: no usable energy, so no range


def test_the_report_prints_no_nan_and_short_numbers():
    vehicle = load_vehicle(MACH_E)
    params = replace(vehicle.preset, marginal_efficiency=0.9359999999999999)
    page = report.html(vehicle, load_cycle("udds"), params)
    assert "<td>NaN</td>" not in page and "<td>nan</td>" not in page  # (plotly.js itself says NaN)
    assert "no data" in page  # the range of a vehicle with no usable energy, as the page says it
    assert "marginal_efficiency&quot;: 0.936," in page and "0.93599" not in page  # the JSON, HTML-escaped


def test_compare_says_when_the_fit_is_not_exact():
    for vehicle_id in ("bmw-i3-2017", "tesla-model-x-lr-2019", "epa-2022-hyx-ne-u168ea135r-0", MACH_E):
        vehicle = load_vehicle(vehicle_id)
        row = services.compare_rows([vehicle]).iloc[0]
        fit = autofit(vehicle, with_family=False)
        expected = {"exact": "exact", "exact-implausible": "exact, outside the plausible ranges"}
        if fit.exact:
            assert row["fit result"] == expected[fit.status], (vehicle_id, row["fit result"])
        else:
            assert row["fit result"].startswith("no exact fit: the closest misses by"), (vehicle_id, row["fit result"])


def test_the_readme_gives_the_label_checks_count():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    [count] = re.findall(r"label against fueleconomy\.gov for (\d+) vehicles", readme)
    assert int(count) == len(label_check())


def test_the_prediction_chart_names_cycles_as_the_validation_chart_does():
    vehicle = load_vehicle("tesla-model-x-lr-2019")
    fig, _df = page_figures.uncertainty(vehicle, None, vehicle.preset)["prediction_intervals"]
    xs = {x for trace in fig.data if trace.x is not None for x in trace.x}
    assert {"City", "Highway", "US06 City"} <= xs and not xs & {"udds", "hwfet"}, xs


def test_lookalike_vehicles_differ_before_their_id():
    """ "mach-e 2021" listed two "Mustang Mach-E · AWD · 5250 lb"; only the trailing id (cut off at 1366 px) told
    them apart. Labels now give EPA's City and Highway results before the id."""
    from willans_core.search import search_rows

    rows = [r for r in search_rows("mach-e 2021", limit=None) if "Mustang Mach-E · AWD · 5250 lb" in r["label"]]
    assert len(rows) >= 2
    heads = [r["label"].rsplit(" · ", 1)[0] for r in rows]
    assert len(set(heads)) == len(heads), heads
    assert all("City " in h and " MPGe" in h for h in heads)
