"""Regenerate docs/screenshots/<page>.png, the README's pictures, from the current build.

Starts ``streamlit run app.py`` on a free port (saved tunings in a temporary folder), opens every
page in the system chromium through Playwright with a 1400x2400 viewport, waits for the charts
and tables to draw, and saves one PNG per page. Needs chromium on PATH and playwright installed
(requirements-dev.txt).

Usage: python scripts/screenshots.py [--out DIR] [--viewport 1366x768] [--window-only] [--pages tune,plots]

``--viewport WxH`` sets the browser window (the pictures get a ``-WxH`` suffix); ``--window-only``
saves what the window shows instead of the whole page (what a laptop user sees first).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser_support import SCREENSHOT_DIR, chromium_browser, chromium_path, running_app, save_all_screenshots  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=SCREENSHOT_DIR, help=f"folder for the PNGs (default {SCREENSHOT_DIR})"
    )
    parser.add_argument("--viewport", help="browser window as WIDTHxHEIGHT, e.g. 1366x768 (default 1400x2400)")
    parser.add_argument("--window-only", action="store_true", help="save what the window shows, not the whole page")
    parser.add_argument("--pages", help="comma-separated page names (default: every page), e.g. tune,plots")
    args = parser.parse_args(argv)
    viewport, suffix = None, ""
    if args.viewport:
        try:
            width, height = (int(v) for v in args.viewport.lower().split("x"))
        except ValueError:
            print(f"screenshots.py: --viewport must be WIDTHxHEIGHT, got {args.viewport!r}", file=sys.stderr)
            return 2
        viewport, suffix = {"width": width, "height": height}, f"-{width}x{height}"
    pages = args.pages.split(",") if args.pages else None
    if chromium_path() is None:
        print("screenshots.py: chromium is not on PATH; install it (apt-get install chromium)", file=sys.stderr)
        return 2
    start = time.monotonic()
    with running_app() as server, chromium_browser() as browser:
        paths = save_all_screenshots(
            server, browser, args.out, viewport=viewport, pages=pages, suffix=suffix, full_page=not args.window_only
        )
    for path in paths:
        print(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)
    print(f"{len(paths)} screenshots in {time.monotonic() - start:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
