"""The browser code the app ships or reuses: the Tune panel's vendored plotly.js bundle (ui/tune_component/frontend/VENDORED.md),
unchanged and enough; and Streamlit's own Plotly chunk that every page loads ahead (ui.components.PRELOAD_SCRIPT)."""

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


def test_the_pages_preload_streamlits_own_plotly_and_table_chunks():
    """ui.components.PRELOAD_SCRIPT imports the chunks Streamlit's index script imports for its Plotly charts and
    its tables (the same files, so the browser runs each once); a Streamlit build without the Plotly one would
    leave the script empty."""
    import streamlit as st

    from ui import components

    chunks = (components._PLOTLY_CHUNK, components._TABLE_CHUNK)
    assert None not in chunks and components.PRELOAD_SCRIPT, "Streamlit's build has one PlotlyChart, one DataFrame"
    js = Path(st.__file__).parent / "static" / "static" / "js"
    for chunk in chunks:
        assert f'"{chunk}"' in components.PRELOAD_SCRIPT
        index = [p for p in js.glob("index.*.js") if f"./{chunk}" in p.read_text(encoding="utf-8", errors="replace")]
        assert index, f"no index script of Streamlit imports ./{chunk}"
