"""Upload flood: one session PUTs many files straight to Streamlit's upload route while a second session
uses the Tune page; the server's memory and the second session's Tune time, before, during and after.

Run from the repository root (loopback only; the server is started and stopped by the script)::

    python benchmarks/upload_flood.py                      # 200 uploads of 5 MB, as the adversarial review sent
    python benchmarks/upload_flood.py --uploads 30 --mb 1  # the review's 30 uploads of ~1 MB
    python benchmarks/upload_flood.py --json artifacts/upload_flood.json

The flooding session is a protocol session (``benchmarks.load_test.ProtocolSession``): it opens the
websocket as a browser tab does, learns its session id from the server's ``new_session`` message, takes
the XSRF cookie from a page load, and sends multipart PUTs to ``/_stcore/upload_file/<session>/<new id>``
with that token, each file under ``server.maxUploadSize``. The measuring session reruns Tune (a full
page run, as a reload does) and reports the median server-side time of a few runs: unloaded, right
after the flood, and after the flooding session has closed its websocket and the server has had
``--settle`` seconds to drop what it held. Memory is the server's resident set size (/proc).

What it prints is a measurement on this machine, not a pass/fail check (tests assert no timing); the
test of the bound is tests/test_uploads.py, which counts what the server holds.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import time
import urllib.error
import urllib.request
import uuid
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from benchmarks.load_test import ProtocolSession, _browser_support, _process_rss_mb  # noqa: E402

WAIT_S = 60.0


async def open_session(base_url: str, page: str = "", query: str = "") -> tuple[ProtocolSession, str]:
    """A connected protocol session that has run ``page`` once, and its Streamlit session id (which the
    server's first message, ``new_session``, names)."""
    from streamlit.proto.ForwardMsg_pb2 import ForwardMsg

    session = ProtocolSession(base_url, page, query)
    await session.connect()
    seen: list[str] = []
    recv = session.ws.recv

    async def recv_and_note():
        data = await recv()
        if not seen:
            fwd = ForwardMsg()
            fwd.ParseFromString(data)
            if fwd.WhichOneof("type") == "new_session":
                seen.append(fwd.new_session.initialize.session_id)
        return data

    session.ws.recv = recv_and_note
    await session.rerun(first=True)
    if not seen or not seen[0]:
        raise RuntimeError("the server named no session id")
    return session, seen[0]


def xsrf_token(base_url: str) -> str:
    """The XSRF cookie the server sets (on its health check, which every tab calls first); Streamlit checks the
    upload's X-Xsrftoken header against it."""
    with urllib.request.urlopen(base_url + "/_stcore/health", timeout=WAIT_S) as response:
        response.read()
        cookies = response.headers.get_all("Set-Cookie") or []
    for header in cookies:
        name, _, rest = header.partition("=")
        if name.strip() == "_streamlit_xsrf":
            return rest.split(";", 1)[0]
    raise RuntimeError("the server set no XSRF cookie")


def put_upload(base_url: str, session_id: str, token: str, data: bytes, name: str = "flood.csv") -> int:
    """One multipart PUT to the upload route, as the file uploader sends it; returns the HTTP status."""
    boundary = uuid.uuid4().hex
    body = (
        (
            f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{name}"\r\n'
            "Content-Type: text/csv\r\n\r\n"
        ).encode()
        + data
        + f"\r\n--{boundary}--\r\n".encode()
    )
    request = urllib.request.Request(
        f"{base_url}/_stcore/upload_file/{session_id}/{uuid.uuid4()}",
        data=body,
        method="PUT",
        headers={
            "Content-Type": f"multipart/form-data; boundary={boundary}",
            "X-Xsrftoken": token,
            "Cookie": f"_streamlit_xsrf={token}",
            "Origin": base_url,
        },
    )
    try:
        with urllib.request.urlopen(request, timeout=WAIT_S) as response:
            return response.status
    except urllib.error.HTTPError as exc:
        return exc.code
    except urllib.error.URLError:  # the server closed the connection (it refuses an oversized body early)
        return 0


async def _tune_times(session: ProtocolSession, runs: int) -> list[float]:
    return [await session.rerun() for _ in range(runs)]


async def _measure(base_url: str, pid: int, uploads: int, mb: float, runs: int, settle_s: float) -> dict:
    loop = asyncio.get_running_loop()
    tune, _tune_id = await open_session(base_url, "Tune")
    await _tune_times(tune, 2)  # warm: caches, imports
    rss_start = _process_rss_mb(pid)
    unloaded = await _tune_times(tune, runs)
    flooder, flood_id = await open_session(base_url, "")
    token = await loop.run_in_executor(None, xsrf_token, base_url)
    payload = b"time_s,speed_mph\n" + b"0,0\n" * ((int(mb * 2**20) - 512) // 4)  # body just under maxUploadSize
    statuses: dict[int, int] = {}

    def flood() -> None:
        for _ in range(uploads):
            status = put_upload(base_url, flood_id, token, payload)
            statuses[status] = statuses.get(status, 0) + 1

    started = time.perf_counter()
    flooding = loop.run_in_executor(None, flood)
    during: list[float] = []
    rss_peak = rss_start or 0.0
    while not flooding.done():  # the second visitor keeps using Tune while the flood runs
        during.append(await tune.rerun())
        rss_peak = max(rss_peak, _process_rss_mb(pid) or 0.0)
    await flooding
    flood_s = time.perf_counter() - started
    rss_after_flood = _process_rss_mb(pid)
    loaded = during + await _tune_times(tune, runs)
    await flooder.close()
    deadline = time.perf_counter() + settle_s
    rss_settled = _process_rss_mb(pid)
    while time.perf_counter() < deadline:  # a bounded watch of the server's memory, not a wait for a result
        await asyncio.sleep(1.0)
        rss_settled = _process_rss_mb(pid)
    after_close = await _tune_times(tune, runs)
    await tune.close()
    return {
        "uploads": uploads,
        "upload_mb": mb,
        "statuses": {str(k): v for k, v in sorted(statuses.items())},
        "flood_s": round(flood_s, 2),
        "rss_mb": {
            "start": rss_start,
            "peak_during_flood": rss_peak,
            "after_flood": rss_after_flood,
            "after_close": rss_settled,
        },
        "tune_runs_during_flood": len(during),
        "tune_s_median": {
            "unloaded": round(statistics.median(unloaded), 3),
            "during_and_after_flood": round(statistics.median(loaded), 3),
            "after_close": round(statistics.median(after_close), 3),
        },
    }


def run(uploads: int = 200, mb: float = 5.0, runs: int = 5, settle_s: float = 20.0, app_dir: Path = REPO_ROOT) -> dict:
    support = _browser_support()
    with support.running_app(app_dir=app_dir) as app:
        report = asyncio.run(_measure(app.url, app.process.pid, uploads, mb, runs, settle_s))
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--uploads", type=int, default=200)
    parser.add_argument("--mb", type=float, default=5.0, help="size of each upload [MB] (at most maxUploadSize)")
    parser.add_argument("--runs", type=int, default=5, help="Tune runs per measurement (the median is reported)")
    parser.add_argument("--settle", type=float, default=20.0, help="seconds to watch memory after the flood ends")
    parser.add_argument("--app-dir", type=Path, default=REPO_ROOT, help="checkout whose app.py to serve")
    parser.add_argument("--json", type=Path, help="also write the report here")
    args = parser.parse_args(argv)
    report = run(args.uploads, args.mb, args.runs, args.settle, args.app_dir)
    print(json.dumps(report, indent=2))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
