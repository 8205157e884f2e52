"""The kept-open renderer's one-draw PNG and SVG of a figure (ui.renderer.write_png_and_svg) against kaleido's own.

Kaleido draws a PNG as Plotly's SVG of the figure rasterised on a canvas; the renderer draws a figure wanted in both
formats once and rasterises that same SVG. Its PNG must be kaleido's PNG, pixel for pixel up to the canvas's
anti-aliasing, and its SVG must draw the same marks and text.
"""

from __future__ import annotations

import asyncio
import io
import re

import numpy as np
import pytest

from ui import export, renderer


def _figure():
    """A report figure with text, a legend, lines and markers: Tune's net Willans line of the thesis's 2017 i3."""
    from ui import page_figures
    from willans_core import load_cycle, load_vehicle

    vehicle = load_vehicle("bmw-i3-2017")
    fig, _df = page_figures.tune(vehicle, load_cycle("udds"), vehicle.preset)["net_line"]
    return fig


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    if not renderer.chromium_available():  # read here, after conftest's wait for a background install
        pytest.skip("kaleido renders with the system Chromium")
    fig = _figure()
    folder = tmp_path_factory.mktemp("renderer")
    spec = fig.to_dict()
    pair = [export._image_job(spec, fmt, folder / f"one.{fmt}") for fmt in ("png", "svg")]
    renderer.write_images(pair)  # PNG and SVG of one dict: drawn once
    own = {fmt: renderer.image(export._image_job(fig, fmt)) for fmt in ("png", "svg")}  # kaleido's own, one each
    return {fmt: (folder / f"one.{fmt}").read_bytes() for fmt in ("png", "svg")}, own


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"), dtype=np.int16)


def test_the_one_draw_png_is_kaleidos_png(rendered):
    ours, own = rendered
    a, b = _pixels(ours["png"]), _pixels(own["png"])
    assert a.shape == b.shape == (export.IMAGE_HEIGHT * export.IMAGE_SCALE, export.IMAGE_WIDTH * export.IMAGE_SCALE, 4)
    differ = np.abs(a - b).max(axis=2) > 8  # anti-aliasing may move an edge pixel's shade by a few levels
    assert differ.mean() < 1e-3, f"{differ.mean():.2%} of pixels differ"
    assert (a[..., :3] < 128).any(axis=2).mean() > 0.001  # dark marks and text are drawn, not a blank canvas


def _texts(svg: str) -> list[str]:
    return re.findall(r"<text[^>]*>(.*?)</text>", svg)


def test_the_one_draw_svg_draws_kaleidos_marks_and_text(rendered):
    ours, own = rendered
    a, b = ours["svg"].decode(), own["svg"].decode()
    assert a.startswith("<svg") and b.startswith("<svg")
    assert _texts(a) == _texts(b) and "2017 BMW i3" in " ".join(_texts(a))
    assert len(re.findall(r"<path", a)) == len(re.findall(r"<path", b))


def test_png_and_svg_jobs_pair_only_when_they_share_one_figure(tmp_path):
    spec = {"data": [], "layout": {}}
    other = {"data": [], "layout": {}}
    jobs = [
        export._image_job(spec, "png", tmp_path / "a.png"),
        export._image_job(other, "svg", tmp_path / "b.svg"),
        export._image_job(spec, "svg", tmp_path / "a.svg"),
    ]
    pairs, rest = renderer._png_svg_pairs(jobs)
    assert [(p["path"].name, s["path"].name) for p, s in pairs] == [("a.png", "a.svg")]
    assert [j["path"].name for j in rest] == ["b.svg"]


def test_a_tab_due_for_its_reload_is_reloaded_only_when_no_tab_draws(rendered, tmp_path, monkeypatch):
    """A tab is reloaded after RELOAD_EVERY images, but never while a batch (a ZIP) draws: each reload starts with no
    tab out of the queue, and every due tab is reloaded once the batch is over."""
    from kaleido._kaleido_tab._tab import _KaleidoTab

    kaleido = renderer.RENDERER._kaleido
    busy_at_reload = []
    real_reload = _KaleidoTab.reload

    async def reload(tab):
        busy_at_reload.append(kaleido._busy)
        return await real_reload(tab)

    monkeypatch.setattr(_KaleidoTab, "reload", reload)
    monkeypatch.setattr(renderer, "RELOAD_EVERY", 2)
    spec = _figure().to_dict()
    renderer.write_images(
        [export._image_job(spec, fmt, tmp_path / f"{i}.{fmt}") for i in range(6) for fmt in ("png", "svg")]
    )

    async def reloads_done():
        while kaleido._reloads is not None:
            await asyncio.shield(kaleido._reloads)

    renderer.RENDERER._call(reloads_done())
    assert len(list(tmp_path.glob("*.png"))) == len(list(tmp_path.glob("*.svg"))) == 6
    assert busy_at_reload and set(busy_at_reload) == {0}, busy_at_reload  # some tab drew 2 or more of the 6
    assert max(kaleido._drawn.values()) < 2  # every tab due for its reload had it
