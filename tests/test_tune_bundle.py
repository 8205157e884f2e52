"""The Tune panel's vendored plotly.js bundle (ui/tune_component/frontend/VENDORED.md): unchanged, and enough."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

FRONTEND = Path(__file__).resolve().parents[1] / "ui" / "tune_component" / "frontend"
BUNDLE = FRONTEND / "plotly-cartesian.min.js"


def test_the_bundle_is_the_file_its_provenance_names():
    table = (FRONTEND / "VENDORED.md").read_text(encoding="utf-8")
    row = next(line for line in table.splitlines() if line.startswith("| `plotly-cartesian.min.js`"))
    digest = re.search(r"`([0-9a-f]{64})`", row).group(1)
    assert hashlib.sha256(BUNDLE.read_bytes()).hexdigest() == digest
    assert '<script src="plotly-cartesian.min.js"></script>' in (FRONTEND / "index.html").read_text(encoding="utf-8")


def test_every_trace_type_the_panel_draws_is_in_the_bundle():
    bundle = BUNDLE.read_text(encoding="utf-8")
    registered = set(re.findall(r'moduleType:"trace",name:"([a-z0-9]+)"', bundle))
    assert {"scatter", "heatmap", "contour"} <= registered  # the pattern still finds the bundle's trace modules
    script = (FRONTEND / "tune.js").read_text(encoding="utf-8")
    shapes = {"line", "rect", "circle", "path"}  # layout shapes also have a "type"
    used = set(re.findall(r'\btype: "([a-z0-9]+)"', script)) - shapes
    assert used and used <= registered, used - registered
