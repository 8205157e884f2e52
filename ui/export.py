"""Exports for reports: images (kaleido with the system Chromium), CSV, JSON, HTML, ZIP."""

from __future__ import annotations

import html
import io
import json
import shutil
import tempfile
import threading
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio

from ui import renderer, text
from willans_core import ParameterError, PowertrainParams, limits
from willans_core.params import REGISTRY, from_public

if TYPE_CHECKING:
    import pandas as pd

#: Report resolution of exported images: PNG at 2400 × 1400 px, 8 inches wide at 300 dpi (a full page width in
#: print; SVG for more). At 3× (3600 × 2100) a ZIP of 30 figures spent 2.8 s of one tab's time making its PNGs
#: instead of 1.6 s, for pixels no printed page shows.
IMAGE_WIDTH, IMAGE_HEIGHT, IMAGE_SCALE = 1200, 700, 2
#: Fields of a parameter-set JSON file: the registry's public names (fractions, W, mph, kW).
PARAM_FIELDS = tuple(p.public_name for p in REGISTRY)
MAX_JSON_BYTES = limits.MAX_PARAM_FILE_BYTES


def warm_renderer() -> None:
    """Start the kept-open image renderer (``ui.renderer``) in the background, once per server process.

    Every server-side image (an SVG download of a chart not on the page, the ZIP of all figures) then skips
    Chromium's start-up, which took most of a single image's time.
    """
    renderer.start()


def toolbar_config(file_stem: str) -> dict:
    """Plotly toolbar: PNG at report resolution under a file name with vehicle and cycle."""
    return {
        "displaylogo": False,
        "toImageButtonOptions": {
            "format": "png",
            "filename": file_stem,
            "width": IMAGE_WIDTH,
            "height": IMAGE_HEIGHT,
            "scale": IMAGE_SCALE,
        },
    }


def _image_job(fig: go.Figure | dict, fmt: str, path: Path | None = None) -> dict:
    """A figure at report resolution (PNG at IMAGE_SCALE, SVG at 1) as a renderer job."""
    return renderer.job(fig, fmt, IMAGE_WIDTH, IMAGE_HEIGHT, IMAGE_SCALE if fmt == "png" else 1, path)


def figure_image(fig: go.Figure, fmt: str) -> bytes:
    """Render a figure to PNG or SVG on the server."""
    return renderer.image(_image_job(fig, fmt))


def csv_bytes(df: pd.DataFrame) -> bytes:
    """CSV of a chart's or table's data; refuses NaN/inf silently reaching a file."""
    import pandas as pd  # here, not at the top: pages that build no CSV never import pandas for it

    numeric = df.select_dtypes(include=[np.number])
    if numeric.size and not np.isfinite(numeric.to_numpy(dtype=float)).all():
        df = df.copy()
        df[numeric.columns] = numeric.where(np.isfinite(numeric), np.nan)
    # Text cells and headers (a cycle's file name, a vehicle's name) never start a spreadsheet formula.
    df = df.rename(columns=lambda c: text.csv_cell(str(c)))
    for column in df.columns:
        if not pd.api.types.is_numeric_dtype(df[column]):
            df[column] = df[column].map(text.csv_cell)
    return df.to_csv(index=False, na_rep="").encode("utf-8")


#: How a finished image ends: kaleido writes each file in one go, so a file that ends so is complete.
_IMAGE_ENDS = {"png": b"IEND\xaeB`\x82", "svg": b"</svg>"}


def _written(path: Path, fmt: str) -> bool:
    """True once kaleido has written the whole image at ``path`` (it exists and ends as its format ends)."""
    try:
        with path.open("rb") as f:
            f.seek(0, 2)
            size = f.tell()
            f.seek(max(0, size - 64))
            return f.read().rstrip().endswith(_IMAGE_ENDS[fmt])
    except OSError:
        return False


def figures_zip(figures: dict[str, go.Figure], formats=("png", "svg"), progress=None) -> bytes:
    """A ZIP of every figure in each format, rendered on the server in one call of the kept-open renderer.

    Kaleido renders in a worker thread while the caller watches its output folder: the ZIP is made as
    soon as every image is written, without waiting for kaleido to shut its Chromium down (which can take
    longer than the rendering). ``progress(done, total)``, if given, is called from the calling thread
    (a page's script run, so it may draw) as images are written. The worker removes its folder when it
    ends after the caller (who removes it otherwise), also when the caller stops early (the user left).
    """
    names = list(figures)
    safe = _unique_file_names(names)
    folder = Path(tempfile.mkdtemp(prefix="willans-zip-"))
    specs = {n: figures[n].to_dict() for n in names}  # one dict per figure: PNG and SVG of it are drawn once
    jobs = [(specs[n], folder / f"{safe[n]}.{fmt}", fmt) for fmt in formats for n in names]
    outcome: dict = {"error": None, "finished": False, "abandoned": False}
    lock = threading.Lock()

    def render() -> None:
        try:
            renderer.write_images([_image_job(fig, fmt, path) for fig, path, fmt in jobs])
        except BaseException as exc:  # handed to the caller
            outcome["error"] = exc
        finally:
            with lock:
                outcome["finished"] = True
                if outcome["abandoned"]:
                    shutil.rmtree(folder, ignore_errors=True)

    try:
        worker = threading.Thread(target=render, name="willans-figures-zip", daemon=True)
        worker.start()
        shown = -1
        while True:
            alive = worker.is_alive()  # read before the files: once the worker has ended, every file it made is whole
            done = sum(1 for _fig, path, fmt in jobs if (_written(path, fmt) if alive else path.exists()))
            if progress is not None and done != shown:
                progress(done, len(jobs))
                shown = done
            if done == len(jobs) or not alive:
                break
            worker.join(timeout=0.25)  # how stale the count may get, not a pause: join returns when kaleido ends
        if done < len(jobs):
            if outcome["error"] is not None:
                raise outcome["error"]
            raise RuntimeError(f"the image export wrote {done} of {len(jobs)} images")
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
            for _fig, path, fmt in jobs:  # a PNG is compressed already: stored as it is, SVG text deflated
                zf.write(path, arcname=path.name, compress_type=zipfile.ZIP_STORED if fmt == "png" else None)
        return buffer.getvalue()
    finally:
        with lock:
            outcome["abandoned"] = True
            if outcome["finished"]:
                shutil.rmtree(folder, ignore_errors=True)


def _unique_file_names(names) -> dict[str, str]:
    """Each name as a safe file name (``text.file_name``), made unique with a counter where two coincide."""
    out, used = {}, set()
    for name in names:
        base = candidate = text.file_name(name)
        k = 2
        while candidate in used:
            candidate, k = f"{base}-{k}", k + 1
        used.add(candidate)
        out[name] = candidate
    return out


def params_json(params: PowertrainParams, vehicle_id: str, *, significant: int | None = None) -> str:
    """The parameter set as JSON (the registry's public names and units).

    ``significant``: numbers to that many significant digits, for people to read (a report shows 0.936, not
    0.9359999999999999); without it every bit is kept, so a loaded file gives back the same parameters.
    """
    values = params.to_dict()
    if significant is not None:
        values = {k: float(f"{v:.{significant}g}") if isinstance(v, float) else v for k, v in values.items()}
    return json.dumps({"vehicle": vehicle_id, **values}, indent=2)


def params_from_json(data: bytes | str, base: PowertrainParams) -> tuple[PowertrainParams, list[str]]:
    """Read a parameter-set JSON; missing fields keep ``base``'s values.

    Returns the parameters and notes (ignored keys, vehicle id). Raises
    ParameterError with a clear message for anything malformed.
    """
    if isinstance(data, bytes):
        if len(data) > MAX_JSON_BYTES:
            raise ParameterError(f"the file is {len(data)} bytes; a parameter file is at most {MAX_JSON_BYTES} bytes")
        try:
            data = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise ParameterError("the file is not UTF-8 text; expected a JSON parameter file") from None
    obj = limits.loads_json(data, what="the file", max_chars=MAX_JSON_BYTES)
    if not isinstance(obj, dict):
        raise ParameterError(f"expected a JSON object of parameters, got {type(obj).__name__}")
    notes = []
    extra = sorted(set(obj) - set(PARAM_FIELDS) - {"vehicle"})
    if extra:
        notes.append(f"ignored unknown keys: {', '.join(map(str, extra))[:200]}")
    missing = [f for f in PARAM_FIELDS if f not in obj]
    if missing:
        notes.append(f"kept current values for: {', '.join(missing)}")
    changes = from_public({k: obj[k] for k in PARAM_FIELDS if k in obj}, text=False)
    if "vehicle" in obj:
        notes.append(f"file was saved for vehicle {str(obj['vehicle'])[:80]!r}")
    params = PowertrainParams(**{**base.as_dict(), **changes})
    return params, notes


def html_report(title: str, sections: list[tuple[str, list]]) -> str:
    """One self-contained HTML file: figures (interactive), tables and text.

    ``sections`` is a list of (heading, items); an item is a Plotly figure, a
    data frame, or a string of plain text.
    """
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title>",
        "<style>body{font-family:Arial,Helvetica,sans-serif;max-width:1200px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "th{background:#f3f3f3}h1{font-size:1.6em}h2{font-size:1.25em;margin-top:2em}</style>",
        "</head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    import pandas as pd

    first_fig = True
    for heading, items in sections:
        parts.append(f"<h2>{html.escape(heading)}</h2>")
        for item in items:
            if isinstance(item, go.Figure):
                parts.append(pio.to_html(item, full_html=False, include_plotlyjs=True if first_fig else False))
                first_fig = False
            elif isinstance(item, pd.DataFrame):
                parts.append(
                    item.to_html(
                        index=False, float_format=lambda v: f"{v:.4g}", escape=True, border=0, na_rep="no data"
                    )
                )
            else:
                parts.append(f"<p>{html.escape(str(item))}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)
