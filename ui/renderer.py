"""Server-side images: one Chromium for kaleido, kept open, whose tabs draw many figures each.

Kaleido 1.x reloads a tab, and with it the tab's 4.5 MB of plotly.js, after every image it draws; for the
ZIP of all figures that reload was two thirds of the time (30 SVGs of one view, two tabs: 30.5 s with a
reload per image, 10.0 s without, measured side by side). The renderer here is kaleido's own ``Kaleido``
with one change: a tab is reloaded after every ``RELOAD_EVERY`` images instead of after each, which keeps
what a long-lived tab accumulates bounded.

The renderer runs kaleido's event loop in a thread of its own, started once per server process
(``start``), so concurrent sessions share its tabs. When it cannot start (no Chromium, or kaleido
fails), ``image`` and ``write_images`` fall back to ``plotly.io``'s one-shot export, which starts a Chromium per call.

A figure wanted as both PNG and SVG (the ZIP's default) is drawn once (``write_png_and_svg``): kaleido's
PNG is Plotly's SVG of the figure rasterised on a canvas, so the tab asks Plotly for the SVG and
rasterises that same SVG with Plotly's own ``Snapshot.svgToImg``, where two kaleido jobs would lay the
figure out and draw it twice. ``tests/test_renderer.py`` checks the pixels against kaleido's own PNG.
"""

from __future__ import annotations

import asyncio
import atexit
import base64
import json
import logging
import shutil
import threading
from pathlib import Path

#: Chromium tabs of the kept-open renderer: two draw side by side on a 2-core server.
TABS = 2
#: Images a tab draws before it is reloaded (Chromium's memory for the page grows with each), once idle.
RELOAD_EVERY = 25
#: How long the renderer must have drawn nothing before due tabs are reloaded [s].
IDLE_S = 0.2
#: The longest an image waits for the renderer's start before rendering without it [s].
START_WAIT_S = 60.0
#: The longest one call may take before it is abandoned [s] (kaleido's own per-image bound is 90 s).
CALL_TIMEOUT_S = 600.0

_log = logging.getLogger("willans_ev_lab")

#: Run in a kaleido tab: one Plotly layout and draw, returned as the SVG and as the PNG rasterised from it.
#: Plotly.toImage's own PNG is svgToImg of the same SVG at ``scale`` (plotly.js src/plot_api/to_image.js).
PNG_AND_SVG_JS = """async function(fig, width, height, scale) {
    const spec = {data: fig.data || [], layout: fig.layout || {}, config: fig.config || {}};
    const svg = await Plotly.toImage(spec, {format: 'svg', width: width, height: height, imageDataOnly: true});
    const png = await Plotly.Snapshot.svgToImg({
        format: 'png', width: width, height: height, scale: scale, svg: svg,
        canvas: document.createElement('canvas'), promise: true,
    });
    return JSON.stringify({svg: svg, png: png.slice(png.indexOf(',') + 1)});  // the data URL's base64
}"""


def _kaleido_class():
    import kaleido

    class BatchKaleido(kaleido.Kaleido):
        """Kaleido whose tabs reload after every RELOAD_EVERY images, not after each."""

        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self._drawn: dict[int, int] = {}  # images drawn since the tab's last reload, by tab
            self._busy = 0  # tabs out of the queue, drawing
            self._reloads: asyncio.Task | None = None

        async def _get_kaleido_tab(self):
            tab = await super()._get_kaleido_tab()
            self._busy += 1
            return tab

        async def _return_kaleido_tab(self, tab) -> None:
            """Back into the queue at once. A tab due for its reload is reloaded once the renderer is idle
            (``_reload_when_idle``): reloaded in the middle of a ZIP, it stopped drawing for half a second."""
            self._busy -= 1
            self._drawn[id(tab)] = self._drawn.get(id(tab), 0) + 1
            await self.tabs_ready.put(tab)
            if self._busy == 0 and self._reloads is None and max(self._drawn.values()) >= RELOAD_EVERY:
                self._reloads = asyncio.get_running_loop().create_task(self._reload_when_idle())

        async def _reload_when_idle(self) -> None:
            """Reload the tabs due for it, if no tab has drawn for ``IDLE_S``; a later image asks again if not."""
            try:
                await asyncio.sleep(IDLE_S)
                if self._busy:
                    return
                idle = []
                while not self.tabs_ready.empty():  # every tab: nothing is drawing; a new image waits for these
                    idle.append(self.tabs_ready.get_nowait())
                try:
                    for tab in idle:
                        if self._drawn.get(id(tab), 0) >= RELOAD_EVERY:
                            await tab.reload()
                            self._drawn[id(tab)] = 0
                finally:
                    for tab in idle:
                        self.tabs_ready.put_nowait(tab)
            finally:
                self._reloads = None

        async def png_and_svg(self, fig: dict, width: int, height: int, scale: float) -> tuple[bytes, bytes]:
            """One figure drawn once in a tab: its PNG (at ``scale``) and its SVG (at 1) as bytes."""
            tab = await self._get_kaleido_tab()
            try:
                reply = await asyncio.wait_for(
                    tab.tab.send_command(
                        "Runtime.callFunctionOn",
                        params={
                            "functionDeclaration": PNG_AND_SVG_JS,
                            "arguments": [{"value": v} for v in (fig, width, height, scale)],
                            "returnByValue": True,
                            "awaitPromise": True,
                            "executionContextId": tab._current_js_id,
                        },
                    ),
                    self._timeout,
                )
            finally:
                await self._return_kaleido_tab(tab)
            result = reply.get("result", {})
            if "error" in reply or "exceptionDetails" in result:
                raise RuntimeError(
                    f"the tab could not draw the figure: {reply.get('error') or result['exceptionDetails']}"
                )
            images = json.loads(result["result"]["value"])
            return base64.b64decode(images["png"]), images["svg"].encode("utf-8")

        async def write_png_and_svg(self, jobs: list[tuple[dict, dict]]) -> None:
            """Each (png job, svg job) pair of one figure drawn once; the tabs share the pairs."""

            async def one(png: dict, svg: dict) -> None:
                o = png["opts"]
                png_bytes, svg_bytes = await self.png_and_svg(png["fig"], o["width"], o["height"], o["scale"])
                for spec, data in ((png, png_bytes), (svg, svg_bytes)):
                    part = Path(spec["path"]).with_name(Path(spec["path"]).name + ".part")
                    await asyncio.to_thread(part.write_bytes, data)
                    part.replace(spec["path"])  # whole or absent: the ZIP's progress counts files

            await asyncio.gather(*(one(png, svg) for png, svg in jobs))

    return BatchKaleido


class _Renderer:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._settled = threading.Event()
        self.state = "off"  # off, starting, on, failed
        self._loop: asyncio.AbstractEventLoop | None = None
        self._kaleido = None

    def start(self) -> None:
        """Start the renderer in the background (once; later calls do nothing; without Chromium it stays off)."""
        with self._lock:
            if self.state != "off" or not chromium_available():
                return
            self.state = "starting"
        threading.Thread(target=self._serve, name="willans-image-renderer", daemon=True).start()

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        try:
            k = _kaleido_class()(n=TABS)
            loop.run_until_complete(k.open())
        except Exception as exc:  # images fall back to a Chromium per call
            _log.warning("image renderer not kept open: %s", exc)
            self.state = "failed"
            self._settled.set()
            loop.close()
            return
        self._loop, self._kaleido = loop, k
        self.state = "on"
        atexit.register(self._stop)
        self._settled.set()
        loop.run_forever()

    def _stop(self) -> None:
        if self._loop is None or self._kaleido is None:
            return
        future = asyncio.run_coroutine_threadsafe(self._kaleido.close(), self._loop)
        try:
            future.result(timeout=10)
        except Exception:  # the process is ending; its Chromium goes with it
            pass
        self._loop.call_soon_threadsafe(self._loop.stop)

    def ready(self) -> bool:
        """Start the renderer if it is not, wait (bounded) for a start under way; True once it is on."""
        self.start()
        if self.state == "starting":
            self._settled.wait(START_WAIT_S)
        return self.state == "on"

    def _call(self, coroutine):
        """Run a coroutine of the kept-open kaleido on its loop and wait for its result."""
        assert self._loop is not None
        return asyncio.run_coroutine_threadsafe(coroutine, self._loop).result(timeout=CALL_TIMEOUT_S)

    def image(self, job: dict) -> bytes:
        """One kaleido job's image as bytes (its ``path`` is not used)."""
        if self.ready():
            return self._call(self._kaleido.calc_fig(job["fig"], opts=job["opts"]))
        import plotly.io as pio

        return pio.to_image(job["fig"], **job["opts"])

    def write(self, jobs: list[dict]) -> None:
        """Write every kaleido job's image to its ``path``; a figure asked for as PNG and SVG is drawn once."""
        if self.ready():
            pairs, rest = _png_svg_pairs(jobs)
            if pairs:
                self._call(self._kaleido.write_png_and_svg(pairs))
            if rest:
                self._call(self._kaleido.write_fig_from_object(rest, cancel_on_error=True))
            return
        import plotly.io as pio

        pio.write_images(
            [j["fig"] for j in jobs],
            [j["path"] for j in jobs],
            **{key: [j["opts"][key] for j in jobs] for key in ("format", "width", "height", "scale")},
        )


def _png_svg_pairs(jobs: list[dict]) -> tuple[list[tuple[dict, dict]], list[dict]]:
    """Split jobs into (png, svg) pairs of one figure at one size (drawn once) and the rest."""

    def svg_at_1(j: dict) -> bool:
        return j["opts"]["format"] == "svg" and j["opts"].get("scale", 1) == 1

    svgs: dict[tuple, list[dict]] = {}
    for j in filter(svg_at_1, jobs):
        svgs.setdefault(_figure_key(j), []).append(j)
    pairs, rest = [], []
    for j in jobs:
        if j["opts"]["format"] == "png" and svgs.get(_figure_key(j)):
            pairs.append((j, svgs[_figure_key(j)].pop(0)))
        elif not svg_at_1(j):
            rest.append(j)
    rest += [j for left in svgs.values() for j in left]  # SVGs without their PNG
    return pairs, rest


def _figure_key(job: dict) -> tuple:
    return id(job["fig"]), job["opts"]["width"], job["opts"]["height"]


RENDERER = _Renderer()


def chromium_available() -> bool:
    """True when a Chromium for kaleido is on this machine."""
    return any(shutil.which(name) for name in ("chromium", "chromium-browser", "google-chrome", "chrome"))


def start() -> None:
    """Start the kept-open renderer in the background (a page that offers server-side images calls this)."""
    RENDERER.start()


def job(fig, fmt: str, width: int, height: int, scale: float, path: Path | None = None) -> dict:
    """One renderer job (kaleido's spec): the figure as a dict (validated by plotly), its format, size and where it goes.

    ``fig`` may be the figure's dict already: jobs that share one dict are one figure (drawn once for PNG and SVG).
    """
    return {
        "fig": fig if isinstance(fig, dict) else fig.to_dict(),
        "path": path,
        "opts": {"format": fmt, "width": width, "height": height, "scale": scale},
    }


def image(job: dict) -> bytes:
    """One job's figure as PNG or SVG bytes."""
    return RENDERER.image(job)


def write_images(jobs: list[dict]) -> None:
    """Write every job's image to its path."""
    RENDERER.write(jobs)
