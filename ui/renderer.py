"""Server-side images: one Chromium for kaleido, kept open, whose tabs draw many figures each.

Kaleido 1.x reloads a tab, and with it the tab's 4.5 MB of plotly.js, after every image it draws; for the
ZIP of all figures that reload was two thirds of the time (30 SVGs of one view, two tabs: 30.5 s with a
reload per image, 10.0 s without, measured side by side). The renderer here is kaleido's own ``Kaleido``
with one change: a tab is reloaded after every ``RELOAD_EVERY`` images instead of after each, which keeps
what a long-lived tab accumulates bounded.

The renderer runs kaleido's event loop in a thread of its own, started once per server process
(``start``), so concurrent sessions share its tabs. When it cannot start (no Chromium, or kaleido
fails), ``image`` and ``write_images`` fall back to ``plotly.io``'s one-shot export, which starts a Chromium per call.
"""

from __future__ import annotations

import asyncio
import atexit
import logging
import shutil
import threading
from pathlib import Path

#: Chromium tabs of the kept-open renderer: two draw side by side on a 2-core server.
TABS = 2
#: Images a tab draws between reloads.
RELOAD_EVERY = 25
#: The longest an image waits for the renderer's start before rendering without it [s].
START_WAIT_S = 60.0
#: The longest one call may take before it is abandoned [s] (kaleido's own per-image bound is 90 s).
CALL_TIMEOUT_S = 600.0

_log = logging.getLogger("willans_ev_lab")


def _kaleido_class():
    import kaleido

    class BatchKaleido(kaleido.Kaleido):
        """Kaleido whose tabs reload after every RELOAD_EVERY images, not after each."""

        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self._drawn: dict[int, int] = {}  # images drawn, by tab

        async def _return_kaleido_tab(self, tab) -> None:
            self._drawn[id(tab)] = self._drawn.get(id(tab), 0) + 1
            if self._drawn[id(tab)] % RELOAD_EVERY == 0:
                await tab.reload()
            await self.tabs_ready.put(tab)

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
        """Write every kaleido job's image to its ``path``."""
        if self.ready():
            self._call(self._kaleido.write_fig_from_object(jobs, cancel_on_error=True))
            return
        import plotly.io as pio

        pio.write_images(
            [j["fig"] for j in jobs],
            [j["path"] for j in jobs],
            **{key: [j["opts"][key] for j in jobs] for key in ("format", "width", "height", "scale")},
        )


RENDERER = _Renderer()


def chromium_available() -> bool:
    """True when a Chromium for kaleido is on this machine."""
    return any(shutil.which(name) for name in ("chromium", "chromium-browser", "google-chrome", "chrome"))


def start() -> None:
    """Start the kept-open renderer in the background (a page that offers server-side images calls this)."""
    RENDERER.start()


def job(fig, fmt: str, width: int, height: int, scale: float, path: Path | None = None) -> dict:
    """One renderer job (kaleido's spec): the figure as a dict (validated by plotly), its format, size and where it goes."""
    return {
        "fig": fig.to_dict(),
        "path": path,
        "opts": {"format": fmt, "width": width, "height": height, "scale": scale},
    }


def image(job: dict) -> bytes:
    """One job's figure as PNG or SVG bytes."""
    return RENDERER.image(job)


def write_images(jobs: list[dict]) -> None:
    """Write every job's image to its path."""
    RENDERER.write(jobs)
