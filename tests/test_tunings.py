"""Saved tunings that cannot hurt anyone (issues 14 and 15): names are checked, an overwrite asks first,
a delete can be undone, a crash mid-save loses nothing, a read-only or full disk gets a clear message,
and two users saving at once both keep their rows.
"""

from __future__ import annotations

import multiprocessing
import re
import sqlite3
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import pytest

from ui import tunings
from willans_core import ParameterError, PowertrainParams, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
BMW = "bmw-i3-2017"
PRESET = load_vehicle(BMW).preset


def pp(**changes) -> PowertrainParams:
    return PowertrainParams(**{**PRESET.as_dict(), **changes})


# ---- names ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("", "give the tuning a name"),
        ("x" * (tunings.MAX_NAME_LENGTH + 1), "at most 80"),
        ("bad\x00name", "U\\+0000"),
        ("two\nlines", "U\\+000A"),
        ("rtl\u202emark", "U\\+202E"),
        ("zero\u200bwidth", "U\\+200B"),
        ("bell\x07", "U\\+0007"),
    ],
)
def test_bad_names_are_refused_saying_what_is_allowed(tmp_path, name, match):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    with pytest.raises(ParameterError, match=match):
        store.save(BMW, name, pp())
    assert store.list(BMW) == []


@pytest.mark.parametrize(
    "name", ["![x](http://127.0.0.1:9/x.png)", "<img src=x>", "=HYPERLINK(1)", "名前 😀", "a\u200db"]
)
def test_markup_in_a_name_is_kept_as_text(tmp_path, name):
    """A name is stored as typed (the pages escape it when they show it: tests/test_escaping.py)."""
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    store.save(BMW, name, pp())
    assert [t.name for t in store.list(BMW)] == [name]


# ---- overwrite and undo ---------------------------------------------------------------------------------------


def test_an_existing_name_is_not_overwritten_unless_asked_and_keep_both_adds_a_number(tmp_path):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    store.save(BMW, "mine", pp(offset_w=100.0))
    with pytest.raises(tunings.NameTakenError):
        store.save(BMW, "mine", pp(offset_w=200.0))
    assert store.free_name(BMW, "mine") == "mine (2)"
    store.save(BMW, store.free_name(BMW, "mine"), pp(offset_w=200.0))
    assert store.free_name(BMW, "mine") == "mine (3)"
    assert {t.name: t.params.offset_w for t in store.list(BMW)} == {"mine": 100.0, "mine (2)": 200.0}
    long = "y" * tunings.MAX_NAME_LENGTH
    store.save(BMW, long, pp())
    assert len(store.free_name(BMW, long)) <= tunings.MAX_NAME_LENGTH


def test_a_delete_can_be_undone_even_after_the_name_was_reused(tmp_path):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    store.save(BMW, "keep", pp(offset_w=111.0))
    [t] = store.list(BMW)
    store.delete(t.id)
    assert store.list(BMW) == []
    assert store.undo_delete(t.id) == "keep"
    assert [(x.name, x.params.offset_w) for x in store.list(BMW)] == [("keep", 111.0)]
    # Deleted, then someone saves the same name: undo restores the old one under a free name.
    store.delete(t.id)
    store.save(BMW, "keep", pp(offset_w=222.0))
    assert store.undo_delete(t.id) == "keep (2)"
    assert {x.name: x.params.offset_w for x in store.list(BMW)} == {"keep": 222.0, "keep (2)": 111.0}
    assert store.undo_delete(987654) is None


def test_an_old_file_without_the_undo_column_is_upgraded_in_place(tmp_path):
    path = tmp_path / "old.sqlite"
    con = sqlite3.connect(path)
    con.execute(
        "CREATE TABLE tunings (id INTEGER PRIMARY KEY AUTOINCREMENT, vehicle_id TEXT NOT NULL, name TEXT NOT NULL, "
        "params_json TEXT NOT NULL, created_at REAL NOT NULL, UNIQUE (vehicle_id, name))"
    )
    con.execute(
        "INSERT INTO tunings (vehicle_id, name, params_json, created_at) VALUES (?, ?, ?, 1.0)",
        (BMW, "old", tunings._dump(pp(offset_w=77.0))),
    )
    con.commit()
    con.close()
    store = tunings.TuningStore(path)
    assert store.notice is None
    assert [(t.name, t.params.offset_w) for t in store.list(BMW)] == [("old", 77.0)]


# ---- crashes, read-only and full disks --------------------------------------------------------------------------

_CRASH = textwrap.dedent(
    """
    import os, sys
    sys.path.insert(0, {root!r})
    from ui import tunings
    from willans_core import load_vehicle

    store = tunings.TuningStore({path!r})
    original = store._connect

    def connect():
        con = original()
        real_execute = con.execute

        class Dying:
            def execute(self, sql, *args):
                result = real_execute(sql, *args)
                if sql.startswith("INSERT"):
                    os._exit(9)  # the process dies after the row is written, before COMMIT
                return result

            def close(self):
                con.close()

        return Dying()

    store._connect = connect
    store.save("bmw-i3-2017", "never", load_vehicle("bmw-i3-2017").preset)
    """
)


def test_a_crash_mid_save_loses_nothing(tmp_path):
    path = tmp_path / "t.sqlite"
    store = tunings.TuningStore(path)
    store.save(BMW, "before", pp(offset_w=123.0))
    run = subprocess.run(
        [sys.executable, "-c", _CRASH.format(root=str(ROOT), path=str(path))], capture_output=True, timeout=120
    )
    assert run.returncode == 9, run.stderr.decode()[-2000:]
    again = tunings.TuningStore(path)
    assert again.notice is None, "the file is not corrupt after the crash"
    assert [(t.name, t.params.offset_w) for t in again.list(BMW)] == [("before", 123.0)]
    again.save(BMW, "after", pp())  # and it takes writes again (no stale lock)
    assert {t.name for t in again.list(BMW)} == {"before", "after"}


def test_a_read_only_store_can_be_read_and_says_why_it_cannot_save(tmp_path, monkeypatch):
    path = tmp_path / "t.sqlite"
    tunings.TuningStore(path).save(BMW, "shared", pp(offset_w=50.0))
    # A read-only disk: SQLite opens the file read-only and every write fails with SQLITE_READONLY.
    monkeypatch.setattr(
        tunings.TuningStore,
        "_connect",
        lambda self: sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, isolation_level=None),
    )
    store = tunings.TuningStore(path)
    assert not store.writable and store.available
    assert "read-only" in store.notice and str(tmp_path) not in store.notice
    assert [t.name for t in store.list(BMW)] == ["shared"]
    with pytest.raises(tunings.StoreError, match="read-only"):
        store.save(BMW, "new", pp())
    with pytest.raises(tunings.StoreError, match="read-only"):
        store.delete(store.list(BMW)[0].id)


def test_a_read_only_file_opened_for_writing_gives_a_clear_error(tmp_path, monkeypatch):
    """The store was writable when opened, then the disk went read-only: the save names the reason."""
    path = tmp_path / "t.sqlite"
    store = tunings.TuningStore(path)
    monkeypatch.setattr(
        tunings.TuningStore,
        "_connect",
        lambda self: sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, isolation_level=None),
    )
    with pytest.raises(tunings.StoreError, match=r"read-only on this server; nothing was changed"):
        store.save(BMW, "x", pp())


def test_a_full_disk_gives_a_clear_message_and_keeps_what_was_saved(tmp_path, monkeypatch):
    path = tmp_path / "t.sqlite"
    store = tunings.TuningStore(path)
    store.save(BMW, "first", pp())
    original = tunings.TuningStore._connect

    def full(self):
        con = original(self)
        pages = con.execute("PRAGMA page_count").fetchone()[0]
        con.execute(f"PRAGMA max_page_count = {pages}")  # SQLite's own "disk full" (SQLITE_FULL) at the next page
        return con

    monkeypatch.setattr(tunings.TuningStore, "_connect", full)
    big = "z" * tunings.MAX_NAME_LENGTH
    with pytest.raises(tunings.StoreError, match="disk is full; nothing was changed"):
        for k in range(200):  # fill the last page
            store.save(BMW, f"{big[:70]} {k}", pp())
    monkeypatch.setattr(tunings.TuningStore, "_connect", original)
    names = [t.name for t in tunings.TuningStore(path).list(BMW)]
    assert "first" in names


def test_a_store_folder_that_cannot_be_created_is_reported_without_its_path(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    store = tunings.TuningStore(blocker / "sub" / "t.sqlite")
    assert not store.available and not store.writable
    assert "not available" in store.notice and str(tmp_path) not in store.notice
    assert store.list(BMW) == []
    with pytest.raises(tunings.StoreError):
        store.save(BMW, "x", pp())


# ---- two users at once --------------------------------------------------------------------------------------------


def _save_many(path: str, user: str, count: int, barrier) -> None:
    barrier.wait()
    store = tunings.TuningStore(path)
    for k in range(count):
        store.save(BMW, f"{user} {k}", pp(offset_w=float(k)))


def test_two_users_saving_at_once_both_keep_their_rows(tmp_path, monkeypatch):
    path = str(tmp_path / "t.sqlite")
    tunings.TuningStore(path)
    # A spawned child re-runs the parent's __main__ by its file; after an AppTest.from_function in this process that is
    # a temporary page script that cannot run alone. The children need only this module's _save_many.
    monkeypatch.setitem(sys.modules, "__main__", types.ModuleType("__main__"))
    ctx = multiprocessing.get_context("spawn")
    barrier = ctx.Barrier(2)
    procs = [ctx.Process(target=_save_many, args=(path, user, 25, barrier)) for user in ("ann", "bob")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
        assert p.exitcode == 0
    names = {t.name for t in tunings.TuningStore(path).list(BMW)}
    assert names == {f"{u} {k}" for u in ("ann", "bob") for k in range(25)}


def test_two_users_saving_the_same_name_at_once_never_overwrite_each_other(tmp_path):
    """The existence check and the insert are one transaction: the second writer is asked, not silently applied."""
    path = tmp_path / "t.sqlite"
    first, second = tunings.TuningStore(path), tunings.TuningStore(path)
    first.save(BMW, "race", pp(offset_w=1.0))
    with pytest.raises(tunings.NameTakenError):
        second.save(BMW, "race", pp(offset_w=2.0))
    assert [t.params.offset_w for t in first.list(BMW)] == [1.0]


# ---- the Tune page's panel ----------------------------------------------------------------------------------------


def _tune(tmp_path, monkeypatch):
    from streamlit.testing.v1 import AppTest

    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))
    at = AppTest.from_file(str(ROOT / "pages" / "2_Tune.py"), default_timeout=60).run()
    assert not at.exception
    return at


def _save(at, name):
    at.text_input(key="w_tuning_name").input(name).run()
    at.button(key="w_tuning_save").click().run()
    assert not at.exception


def _rows(at):
    return [b for b in at.button if b.key and b.key.startswith("w_tload_")]


def test_the_panel_asks_before_overwriting_keeps_both_and_undoes_a_delete(tmp_path, monkeypatch):
    at = _tune(tmp_path, monkeypatch)
    assert any("shared" in c.value and "everyone who uses this server" in c.value for c in at.caption)
    assert not any("tunings.sqlite" in c.value or str(tmp_path) in c.value for c in at.caption), "no server path"
    _save(at, "mine")
    assert [s.value for s in at.success] == ["Saved 'mine'."]
    _save(at, "mine")
    assert any("exists for this vehicle" in w.value for w in at.warning), "asks first"
    assert len(_rows(at)) == 1, "nothing overwritten yet"
    at.button(key="w_tuning_keep_both").click().run()
    assert [s.value for s in at.success] == ["Saved 'mine (2)'."]
    assert len(_rows(at)) == 2
    _save(at, "mine")
    at.button(key="w_tuning_overwrite").click().run()
    assert len(_rows(at)) == 2 and "replacing" in at.success[0].value
    [b for b in at.button if b.key and b.key.startswith("w_tdel_")][0].click().run()
    assert len(_rows(at)) == 1
    at.button(key="w_tuning_undo").click().run()
    assert len(_rows(at)) == 2 and at.success[0].value.startswith("Restored")


def test_the_panel_shows_a_hostile_name_as_text(tmp_path, monkeypatch):
    at = _tune(tmp_path, monkeypatch)
    _save(at, "![x](http://127.0.0.1:9/x.png) <img src=x>")
    shown = [m.value for m in at.markdown if "127" in m.value] + [s.value for s in at.success]
    unescaped = re.compile(r"(?<![\\\u2060])(!\[|<img|://)")  # a backslash or a word joiner escapes
    assert shown and not any(unescaped.search(v) for v in shown), shown
