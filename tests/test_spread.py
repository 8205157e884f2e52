"""The shipped EPA test-to-test spread (assets/vehicles/epa_repeat_*.csv) and its build script.

The summary is checked against an independent recomputation from the shipped group table
and both files against a rebuild from the EPA rows (the byte copy in tools/source_data/). Rules: tools/build_spread.py; method: docs/METHOD.md
"Uncertainty".
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import pytest
from support import load_tool, read_csv

REPO_ROOT = Path(__file__).resolve().parent.parent
BUILD_SCRIPT = REPO_ROOT / "tools" / "build_spread.py"
ASSET_DIR = REPO_ROOT / "assets" / "vehicles"
GROUPS = ASSET_DIR / "epa_repeat_groups.csv"
SPREAD = ASSET_DIR / "epa_repeat_spread.csv"
SOURCE = REPO_ROOT / "tools" / "source_data" / "epa_test_car_ev_rows.csv"


@pytest.fixture(scope="module")
def build():
    return load_tool("build_spread")


def test_summary_matches_the_group_table():
    """Recompute the pooled and median CV of the `all` scope from the shipped groups (log energy scale)."""
    groups = [g for g in read_csv(GROUPS) if not g["excluded"]]
    summary = {(r["scope"], r["cycle"]): r for r in read_csv(SPREAD)}
    for cycle in ("udds", "hwfet"):
        sub = [g for g in groups if g["cycle"] == cycle]
        ss, dof, cvs = 0.0, 0, []
        for g in sub:
            values = [float(v) for v in g["values_as_printed"].split(";")]
            logs = [math.log(v) for v in values]
            m = sum(logs) / len(logs)
            ss += sum((x - m) ** 2 for x in logs)
            dof += len(values) - 1
            cvs.append(statistics.stdev(values) / statistics.fmean(values) * 100)
        row = summary[("all", cycle)]
        assert int(row["groups"]) == len(sub)
        assert int(row["tests"]) == sum(int(g["n_tests"]) for g in sub)
        assert int(row["dof"]) == dof
        assert float(row["pooled_cv_pct"]) == pytest.approx(100 * math.sqrt(ss / dof), abs=1e-4)
        assert float(row["median_cv_pct"]) == pytest.approx(statistics.median(cvs), abs=1e-4)


def test_spread_is_sane():
    """Counts and sizes a reader can check: dozens of vehicles, City noisier than Highway, a few percent at most."""
    rows = {(r["scope"], r["cycle"]): r for r in read_csv(SPREAD)}
    assert set(rows) == {("all", "udds"), ("all", "hwfet"), ("my2022", "udds"), ("my2022", "hwfet")}
    for cycle in ("udds", "hwfet"):
        r = rows[("all", cycle)]
        assert int(r["test_vehicles"]) >= 30 and int(r["tests"]) >= 2 * int(r["groups"]) >= 80
        assert 0.1 < float(r["median_cv_pct"]) <= float(r["pooled_cv_pct"]) < 5.0
        assert float(r["max_range_pct"]) < 20.0  # the gross-error rule's bound
        assert -1.0 <= float(r["city_highway_correlation"]) <= 1.0 and int(r["city_highway_pairs"]) >= 20
    assert float(rows[("all", "udds")]["pooled_cv_pct"]) > float(rows[("all", "hwfet")]["pooled_cv_pct"])
    # The uncertainty method's brief quoted MY2022 medians of about 1.25 % City and 0.47 % Highway (a different grouping, see METHOD.md);
    # this grouping lands within a factor 1.5 of both.
    assert 1.25 / 1.5 < float(rows[("my2022", "udds")]["median_cv_pct"]) < 1.25 * 1.5
    assert 0.47 / 1.5 < float(rows[("my2022", "hwfet")]["median_cv_pct"]) < 0.47 * 1.5


def test_groups_are_repeats_of_one_setup():
    rows = read_csv(GROUPS)
    seen = set()
    for g in rows:
        numbers = g["test_numbers"].split(";")
        assert len(numbers) == int(g["n_tests"]) >= 2 and len(set(numbers)) == len(numbers)
        key = (g["mfr_code"], g["test_vehicle_id"], g["etw_lb"], g["target_a_lbf"], g["cycle"])
        assert key not in seen
        seen.add(key)
    excluded = [g for g in rows if g["excluded"]]
    assert all(float(g["range_pct"]) > 20.0 for g in excluded)
    assert all(float(g["range_pct"]) <= 20.0 for g in rows if not g["excluded"])


def test_rebuild_gives_the_shipped_files(build, tmp_path):
    assert build.main(["--source", str(SOURCE), "--out-dir", str(tmp_path)]) == 0
    for name in (build.GROUPS_FILE, build.SPREAD_FILE):
        assert (tmp_path / name).read_bytes() == (ASSET_DIR / name).read_bytes(), name


def test_missing_source_exits_2(build, tmp_path, capsys):
    assert build.main(["--source", str(tmp_path / "absent.csv"), "--out-dir", str(tmp_path)]) == 2
    assert "not found" in capsys.readouterr().err
