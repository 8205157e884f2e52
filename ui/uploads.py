"""Uploads one session can make the server hold: bounded per session and in all, and dropped when it ends.

Streamlit keeps every uploaded file in memory (``MemoryUploadedFileManager``), keyed by session and file
id, for as long as the session lives, and a session that disconnects is only forgotten, not shut down
(its files stayed: 200 PUTs of 5 MB to ``/_stcore/upload_file/<session>/<new id>`` grew the server from
554 to 1,550 MB, and 120 s after the tab closed it still held 1,440 MB). :func:`install` turns the
running server's manager into a :class:`BoundedUploadedFileManager`, which

- keeps at most ``MAX_UPLOAD_FILES_PER_SESSION`` files and ``MAX_UPLOAD_BYTES_PER_SESSION`` bytes per
  session, dropping that session's oldest files first (the pages copy what they use into the session's
  state when it arrives, so an older file is never needed again);
- refuses an upload (HTTP 429) that would take all sessions past ``MAX_UPLOAD_BYTES_TOTAL``;
- drops the files of every session the runtime no longer has connected, at each upload and every
  ``UPLOAD_SWEEP_S`` seconds (a daemon thread), so memory comes back when a tab closes.

The limits are in ``willans_core.limits`` (docs/LIMITS.md). Only the server's own upload store is
changed: no request handler, no file on disk.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from streamlit.runtime.memory_uploaded_file_manager import MemoryUploadedFileManager
from streamlit.runtime.uploaded_file_manager import UploadedFileRec

from willans_core import limits

_LOG = logging.getLogger("willans_ev_lab")


class UploadLimitError(Exception):
    """An upload would take the server past its limit on bytes held for all sessions."""


def _refusal(message: str) -> Exception:
    """The error the upload route turns into an HTTP status (429 from Starlette, else a plain error)."""
    try:
        from starlette.exceptions import HTTPException
    except ImportError:  # pragma: no cover - Streamlit's server is Starlette in the versions this app allows
        return UploadLimitError(message)
    return HTTPException(status_code=429, detail=message)


def _runtime_alive(session_id: str) -> bool:
    from streamlit.runtime import Runtime

    return Runtime.exists() and Runtime.instance().is_active_session(session_id)


class BoundedUploadedFileManager(MemoryUploadedFileManager):
    """Streamlit's in-memory upload store with per-session and total bounds, and a sweep of ended sessions."""

    def __init__(self, upload_endpoint: str, *, is_alive: Callable[[str], bool] = _runtime_alive) -> None:
        super().__init__(upload_endpoint)
        self._bounded_init(is_alive)

    def _bounded_init(self, is_alive: Callable[[str], bool]) -> None:
        self._is_alive = is_alive
        self.refused = 0  # uploads refused for the total bound
        self.dropped = 0  # files dropped (per-session bounds and ended sessions)

    def add_file(self, session_id: str, file: UploadedFileRec) -> None:
        self.drop_ended_sessions()
        size = len(file.data)
        with self._lock:
            storage = self.file_storage.get(session_id, {})
            old = storage.get(file.file_id)
            if self._total_bytes + size - (len(old.data) if old is not None else 0) > limits.MAX_UPLOAD_BYTES_TOTAL:
                self.refused += 1
                raise _refusal(
                    "the server holds as many uploaded bytes as it may; try again when other visitors are done"
                )
            storage = self.file_storage[session_id]
            if old is not None:  # the same id again replaces its file
                del storage[file.file_id]
                self._total_bytes -= len(old.data)
                self._file_count -= 1
            storage[file.file_id] = file  # dicts keep insertion order: the oldest file comes first
            self._total_bytes += size
            self._file_count += 1
            held = sum(len(f.data) for f in storage.values())
            while len(storage) > 1 and (
                len(storage) > limits.MAX_UPLOAD_FILES_PER_SESSION or held > limits.MAX_UPLOAD_BYTES_PER_SESSION
            ):
                oldest = next(iter(storage))
                dropped = storage.pop(oldest)
                held -= len(dropped.data)
                self._total_bytes -= len(dropped.data)
                self._file_count -= 1
                self.dropped += 1

    def drop_ended_sessions(self) -> int:
        """Drop the files of every session that is no longer connected; returns how many sessions."""
        with self._lock:
            sessions = list(self.file_storage)
        ended = [sid for sid in sessions if not self._is_alive(sid)]
        for sid in ended:
            with self._lock:
                self.dropped += len(self.file_storage.get(sid, {}))
            self.remove_session_files(sid)
        return len(ended)

    def held(self, session_id: str | None = None) -> tuple[int, int]:
        """(files, bytes) held for one session, or for all."""
        with self._lock:
            if session_id is None:
                return self._file_count, self._total_bytes
            storage = self.file_storage.get(session_id, {})
            return len(storage), sum(len(f.data) for f in storage.values())


_INSTALL_LOCK = threading.Lock()
_SWEEPER: threading.Thread | None = None


def install() -> BoundedUploadedFileManager | None:
    """Bound the running server's upload store (once per process; cheap after that). None without a server."""
    global _SWEEPER
    from streamlit.runtime import Runtime

    if not Runtime.exists():
        return None
    manager = Runtime.instance().uploaded_file_mgr
    if isinstance(manager, BoundedUploadedFileManager):
        return manager
    with _INSTALL_LOCK:
        if not isinstance(manager, BoundedUploadedFileManager):
            if type(manager) is not MemoryUploadedFileManager:
                _LOG.warning("upload store %s is not Streamlit's in-memory one; uploads are not bounded", manager)
                return None
            # The same object the upload route holds, given this class's bounds (its state is already there).
            manager.__class__ = BoundedUploadedFileManager
            manager._bounded_init(_runtime_alive)
        if _SWEEPER is None:
            _SWEEPER = threading.Thread(
                target=_sweep_forever, args=(manager,), name="willans-upload-sweep", daemon=True
            )
            _SWEEPER.start()
    return manager  # type: ignore[return-value]


def _sweep_forever(manager: BoundedUploadedFileManager) -> None:
    stop = threading.Event()
    while not stop.wait(limits.UPLOAD_SWEEP_S):
        try:
            manager.drop_ended_sessions()
        except Exception:  # the sweep must outlive one bad pass; the next one tries again
            _LOG.exception("upload sweep failed")


__all__ = ["BoundedUploadedFileManager", "UploadLimitError", "install"]
