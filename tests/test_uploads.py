"""Uploads one session can make the server hold (ui/uploads.py): bounded per session and in all, and dropped
when the session ends.

The store is checked directly (files and bytes held, counted), and then on a real server on 127.0.0.1: one
session PUTs more 1 MB files than its bounds allow (74 today) straight to ``/_stcore/upload_file/<session>/<new id>`` (as the adversarial
review did), the server's own count of uploaded bytes (``/_stcore/metrics``) stays within the session's
bound, and after the session closes it drops to nothing. On c061ce6 the server held all 30 MB, and still
held them after the session had gone. Memory and the second visitor's Tune time under a flood are measured
by ``benchmarks/upload_flood.py`` (a measurement, not a test: the project asserts no timings).
"""

from __future__ import annotations

import asyncio
import re
import threading
import time
import urllib.request

import pytest
from streamlit.runtime.uploaded_file_manager import UploadedFileRec

from ui import uploads
from willans_core import limits

MB = 2**20


def _rec(file_id: str, size: int) -> UploadedFileRec:
    return UploadedFileRec(file_id=file_id, name=f"{file_id}.csv", type="text/csv", data=b"x" * size)


def test_one_session_keeps_its_newest_files_within_its_bounds():
    manager = uploads.BoundedUploadedFileManager("/up", is_alive=lambda sid: True)
    n = limits.MAX_UPLOAD_FILES_PER_SESSION + 10
    for k in range(n):  # a flood of small files: the count bound
        manager.add_file("s1", _rec(f"f{k}", 10))
    files, held = manager.held("s1")
    assert files == limits.MAX_UPLOAD_FILES_PER_SESSION and held == 10 * files
    newest = [f"f{n - 1}", f"f{n - 2}"]
    assert [r.file_id for r in manager.get_files("s1", newest)] == newest, "the newest are kept"
    size = limits.MAX_UPLOAD_MB * MB - 100
    for k in range(200):  # 200 uploads just under maxUploadSize: the bytes bound
        manager.add_file("s1", _rec(f"g{k}", size))
    files, held = manager.held("s1")
    assert held <= limits.MAX_UPLOAD_BYTES_PER_SESSION and files == limits.MAX_UPLOAD_BYTES_PER_SESSION // size
    assert manager.held() == (files, held), "nothing else is held"
    assert manager.get_files("s1", ["g199"]), "the upload just made is there"


def test_the_same_file_id_replaces_its_file():
    manager = uploads.BoundedUploadedFileManager("/up", is_alive=lambda sid: True)
    manager.add_file("s1", _rec("a", 100))
    manager.add_file("s1", _rec("a", 30))
    assert manager.held("s1") == (1, 30) and manager.held() == (1, 30)


def test_all_sessions_together_are_refused_past_the_total(monkeypatch):
    monkeypatch.setattr(limits, "MAX_UPLOAD_BYTES_TOTAL", 1000)
    manager = uploads.BoundedUploadedFileManager("/up", is_alive=lambda sid: True)
    for k in range(3):
        manager.add_file(f"s{k}", _rec("f", 300))
    with pytest.raises(Exception, match="as many uploaded bytes as it may") as caught:
        manager.add_file("s9", _rec("f", 300))
    assert getattr(caught.value, "status_code", 429) == 429
    assert manager.held() == (3, 900) and manager.held("s9") == (0, 0)


def test_the_files_of_an_ended_session_are_dropped():
    alive = {"s1", "s2"}
    manager = uploads.BoundedUploadedFileManager("/up", is_alive=lambda sid: sid in alive)
    manager.add_file("s1", _rec("a", 1000))
    manager.add_file("s2", _rec("b", 500))
    alive.discard("s1")  # its tab closed
    assert manager.drop_ended_sessions() == 1
    assert manager.held() == (1, 500) and manager.held("s1") == (0, 0)
    alive.clear()
    manager.add_file("s3", _rec("c", 10))  # every upload sweeps as well
    assert manager.held() == (1, 10)


# ---- on a real server (loopback) ------------------------------------------------------------------------------


def _uploaded_bytes(base_url: str) -> int:
    """The server's own count of bytes its upload store holds (Streamlit's metrics; 0 when it holds none)."""
    with urllib.request.urlopen(f"{base_url}/_stcore/metrics?families=cache_memory_bytes", timeout=30) as response:
        body = response.read().decode()
    found = re.search(r'cache_type="UploadedFileManager"[^}]*}\s+(\d+)', body)
    return int(found.group(1)) if found else 0


def _wait_for(condition, timeout_s: float, what: str):
    """Poll ``condition`` (it returns a value or None) until it holds; fail naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value is not None:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"within {timeout_s:.0f} s: {what}")
        time.sleep(0.25)


def _run_in_own_loop(make_coroutine):
    """Run a coroutine to its end in a thread of its own: a browser test earlier in this worker process can leave
    an event loop running here (Playwright's sync API), and ``asyncio.run`` refuses to start beside one."""
    out: dict = {}

    def target():
        try:
            out["value"] = asyncio.run(make_coroutine())
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test's thread
            out["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join()
    if "error" in out:
        raise out["error"]
    return out["value"]


#: PUTs of 1 MB in the flood: past both per-session bounds (files and bytes), so the bound is what holds.
PUTS = max(limits.MAX_UPLOAD_FILES_PER_SESSION, limits.MAX_UPLOAD_BYTES_PER_SESSION // MB) + 10


def test_an_upload_flood_from_one_session_is_bounded_and_dropped_when_it_ends(server):
    from benchmarks.upload_flood import open_session, put_upload, xsrf_token

    async def flood() -> list[int]:
        session, session_id = await open_session(server.url)
        token = xsrf_token(server.url)
        payload = b"time_s,speed_mph\n" + b"0,0\n" * (MB // 4)
        statuses = [put_upload(server.url, session_id, token, payload) for _ in range(PUTS)]
        held = _wait_for(
            lambda: b if (b := _uploaded_bytes(server.url)) >= MB else None, 30, "the server counts the uploads"
        )
        await session.close()
        return statuses, held

    statuses, held = _run_in_own_loop(flood)
    assert statuses == [204] * PUTS, "every upload was accepted (the oldest files made room)"
    assert held <= limits.MAX_UPLOAD_BYTES_PER_SESSION, f"{held / MB:.1f} MB held for one session"
    _wait_for(
        lambda: True if _uploaded_bytes(server.url) == 0 else None,
        limits.UPLOAD_SWEEP_S + 30,
        "the closed session's uploads are dropped",
    )
