"""Saved tunings under a flood: one visitor's saves stop at their own limit (not the vehicle's, for everyone),
listing reads an index whatever the store holds, and a deleted tuning can be restored after a reload.

Each test failed on c061ce6: ``save`` had no creator and stopped every visitor at 200 per vehicle, the
list read every row, and the undo lived only in the deleting session.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from ui import tunings
from willans_core import ParameterError, PowertrainParams, limits, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
BMW = "bmw-i3-2017"
PRESET = load_vehicle(BMW).preset


def pp(**changes) -> PowertrainParams:
    return PowertrainParams(**{**PRESET.as_dict(), **changes})


def _flood(store, creator: str, count: int) -> int:
    """Save ``count`` tunings as ``creator``; returns how many were refused (each with the limit's message)."""
    refused = 0
    for k in range(count):
        try:
            store.save(BMW, f"{creator} {k}", pp(offset_w=float(k % 2000)), creator=creator)
        except ParameterError as exc:
            assert "the most one visitor may keep" in str(exc)
            refused += 1
    return refused


def test_a_flood_from_one_visitor_stops_at_their_limit_and_others_still_save(tmp_path):
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    cap = tunings.MAX_TUNINGS_PER_CREATOR
    assert _flood(store, "flooder", cap + 20) == 20
    assert store.count(BMW) == cap
    store.save(BMW, "flooder 0", pp(offset_w=999.0), creator="flooder", overwrite=True)  # replacing is allowed
    assert store.save(BMW, "another visitor's", pp(), creator="someone else") == "another visitor's"
    assert store.count(BMW) == cap + 1


def test_the_store_as_a_whole_is_bounded(tmp_path, monkeypatch):
    monkeypatch.setattr(tunings, "MAX_TUNINGS_TOTAL", 5)
    store = tunings.TuningStore(tmp_path / "t.sqlite")
    for k in range(5):
        store.save(BMW, f"t{k}", pp(), creator=f"visitor {k}")
    try:
        store.save(BMW, "one more", pp(), creator="visitor 9")
    except ParameterError as exc:
        assert "its most" in str(exc)
    else:
        raise AssertionError("a sixth tuning was saved past the store's limit")


def test_listing_reads_an_index_not_every_row(tmp_path):
    """The page lists the newest MAX_TUNINGS_LISTED through an index: the same work at 10 or 10,000 rows."""
    path = tmp_path / "t.sqlite"
    store = tunings.TuningStore(path)
    con = sqlite3.connect(path)
    with con:
        con.executemany(
            "INSERT INTO tunings (vehicle_id, name, params_json, created_at, creator) VALUES (?, ?, ?, ?, ?)",
            [(BMW if k % 2 else "other", f"n{k}", tunings._dump(pp()), float(k), f"c{k}") for k in range(3000)],
        )
    plan = " | ".join(
        row[3]
        for row in con.execute(
            "EXPLAIN QUERY PLAN SELECT id, vehicle_id, name, params_json, created_at FROM tunings "
            "WHERE vehicle_id = ? AND deleted_at IS NULL ORDER BY created_at DESC, id DESC LIMIT ?",
            (BMW, 20),
        )
    )
    con.close()
    assert "USING INDEX tunings_live" in plan and "TEMP B-TREE" not in plan, plan
    listed = store.list(BMW, limit=limits.MAX_TUNINGS_LISTED)
    assert len(listed) == limits.MAX_TUNINGS_LISTED
    assert [t.created_at for t in listed] == sorted((float(k) for k in range(1, 3000, 2)), reverse=True)[:20]
    assert store.count(BMW) == 1500


def _tune(monkeypatch, db: Path):
    from streamlit.testing.v1 import AppTest

    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(db))
    at = AppTest.from_file(str(ROOT / "pages" / "2_Tune.py"), default_timeout=120).run()
    assert not at.exception
    return at


def test_a_deleted_tuning_can_be_restored_after_a_reload(tmp_path, monkeypatch):
    """A saves, B deletes it, and after a reload (a new session) the tuning can be brought back."""
    db = tmp_path / "t.sqlite"
    tunings.TuningStore(db).save(BMW, "ann's tuning", pp(offset_w=123.0), creator="ann")
    deleter = _tune(monkeypatch, db)
    [b for b in deleter.button if b.key and b.key.startswith("w_tdel_")][0].click().run()
    assert tunings.TuningStore(db).list(BMW) == []
    reloaded = _tune(monkeypatch, db)  # a new session: the deleting session's undo is gone
    restore = [b for b in reloaded.button if b.key and b.key.startswith("w_trestore_")]
    assert len(restore) == 1, [b.key for b in reloaded.button]
    restore[0].click().run()
    assert not reloaded.exception
    assert [t.name for t in tunings.TuningStore(db).list(BMW)] == ["ann's tuning"]
    assert reloaded.success[0].value.startswith("Restored")


def test_the_panel_lists_the_newest_and_says_how_many_there_are(tmp_path, monkeypatch):
    db = tmp_path / "t.sqlite"
    store = tunings.TuningStore(db)
    for k in range(limits.MAX_TUNINGS_LISTED + 5):
        store.save(BMW, f"t{k}", pp(offset_w=float(k)), creator=f"visitor {k}")
    at = _tune(monkeypatch, db)
    loads = [b for b in at.button if b.key and b.key.startswith("w_tload_")]
    assert len(loads) == limits.MAX_TUNINGS_LISTED
    assert any(f"newest {limits.MAX_TUNINGS_LISTED} of this vehicle's 25" in c.value for c in at.caption)
