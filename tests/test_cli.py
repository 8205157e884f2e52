"""Tests for willans_core.cli: ``python -m willans_core COMMAND ...``.

Most tests call ``main(argv)`` in-process and read stdout/stderr with capsys; one runs the
real ``python -m willans_core`` in a subprocess. Bad arguments must exit 2 with exactly one
line on stderr and no traceback.

Sources: docs/METHOD.md §9 (Tables 4.3/4.4 for the BMW i3's City values).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from support import run_cli, run_cli_json

from willans_core.cycles import cycle_ids, load_cycle
from willans_core.simulation import simulate
from willans_core.units import MPS_PER_MPH
from willans_core.vehicles import vehicle_ids

REPO_ROOT = Path(__file__).resolve().parent.parent
BMW = "bmw-i3-2017"
TESLA = "tesla-model-x-lr-2019"

SIMULATE_KEYS = {
    "vehicle",
    "cycle",
    "params",
    "distance_mi",
    "duration_s",
    "idle_s",
    "propel_s",
    "brake_s",
    "tractive_wh_per_mi",
    "battery_wh_per_mi",
    "tractive_kw_cycle_avg",
    "battery_kw_cycle_avg",
    "alpha",
    "beta",
}
PARAM_KEYS = {
    "marginal_efficiency",
    "offset_w",
    "accessory_w",
    "regen_fraction",
    "cutoff_mph",
    "max_regen_kw",
    "grade_pct",
}
LINE_KEYS = {"points", "marginal_efficiency_net", "offset_net_kw", "r2"}


run, run_json = run_cli, run_cli_json


def all_numbers_finite(value) -> bool:
    if isinstance(value, dict):
        return all(all_numbers_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(all_numbers_finite(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return True


# --------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------


def test_simulate_bmw_udds_json(capsys):
    out = run_json(capsys, "simulate", "--vehicle", BMW, "--cycle", "udds")
    assert SIMULATE_KEYS <= set(out)
    assert set(out["tractive_wh_per_mi"]) == {"propel", "brake", "regen", "net"}
    assert set(out["battery_wh_per_mi"]) == {"propel", "brake", "idle", "net"}
    assert set(out["params"]) == PARAM_KEYS
    assert out["vehicle"] == BMW
    assert out["cycle"] == "udds"
    # Thesis Tables 4.3/4.4 (docs/METHOD.md §9): BMW i3 City net tractive 113, net battery 166 Wh/mi, within 1 %.
    assert out["tractive_wh_per_mi"]["net"] == pytest.approx(113, rel=0.01)
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(166, rel=0.01)
    # Fractions, never percent.
    assert out["params"]["marginal_efficiency"] == 0.92
    assert out["params"]["max_regen_kw"] == 125.0
    assert all_numbers_finite(out)


def test_simulate_json_equals_the_core(capsys, bmw):
    out = run_json(capsys, "simulate", "--vehicle", BMW, "--cycle", "hwfet")
    e = simulate(bmw, load_cycle("hwfet")).energies
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(float(e.battery_net_wh_per_mi), rel=1e-12)
    assert out["alpha"] == pytest.approx(float(e.alpha), rel=1e-12)
    assert out["beta"] == pytest.approx(e.beta, rel=1e-12)
    assert out["duration_s"] == 765.0


def test_simulate_us06_city_refers_to_that_part(capsys, bmw):
    out = run_json(capsys, "simulate", "--vehicle", BMW, "--cycle", "us06-city")
    part = simulate(bmw, load_cycle("us06-city")).energies
    whole = simulate(bmw, load_cycle("us06")).energies
    # docs/METHOD.md §1: US06 City = bags 1 + 3, 1.772 mi; 130 s + 105 s.
    assert out["distance_mi"] == pytest.approx(1.772, abs=0.0005)
    assert out["duration_s"] == 235.0
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(float(part.battery_net_wh_per_mi), rel=1e-12)
    assert out["battery_wh_per_mi"]["net"] != pytest.approx(float(whole.battery_net_wh_per_mi), rel=0.01)


def test_simulate_parameter_flags(capsys, bmw):
    out = run_json(
        capsys,
        "simulate",
        "--vehicle",
        BMW,
        "--cycle",
        "udds",
        "--marginal-efficiency",
        "0.9",
        "--offset-w",
        "200",
        "--accessory-w",
        "400",
        "--regen-fraction",
        "0.8",
        "--cutoff-mph",
        "3",
        "--max-regen-kw",
        "50",
        "--grade-pct",
        "1.5",
    )
    assert out["params"] == {
        "marginal_efficiency": 0.9,
        "offset_w": 200.0,
        "accessory_w": 400.0,
        "regen_fraction": 0.8,
        "cutoff_mph": pytest.approx(3.0, rel=1e-12),
        "max_regen_kw": 50.0,
        "grade_pct": 1.5,
    }
    params = replace(
        bmw.preset,
        marginal_efficiency=0.9,
        offset_w=200.0,
        accessory_w=400.0,
        regen_fraction=0.8,
        cutoff_mps=3 * MPS_PER_MPH,
        max_regen_w=50e3,
    )
    e = simulate(bmw, load_cycle("udds"), params, grade_pct=1.5).energies
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(float(e.battery_net_wh_per_mi), rel=1e-12)


def test_simulate_table_output(capsys):
    status, out, err = run(capsys, "simulate", "--vehicle", BMW, "--cycle", "udds")
    assert status == 0 and err == ""
    assert "2017 BMW i3" in out
    assert "EPA measured" in out
    assert "net" in out


def test_user_csv_path_works_as_cycle(capsys, tmp_path, bmw):
    # The UDDS trace written to a user's file gives the same energies as the built-in UDDS.
    udds = load_cycle("udds")
    path = tmp_path / "my_city.csv"
    lines = ["time_s,speed_mph"] + [
        f"{t:g},{v / MPS_PER_MPH:.10f}" for t, v in zip(udds.time_s, udds.speed_mps, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = run_json(capsys, "simulate", "--vehicle", BMW, "--cycle", str(path))
    assert out["cycle"] == "my_city.csv"
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(166, rel=0.01)
    builtin = float(simulate(bmw, udds).energies.battery_net_wh_per_mi)
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(builtin, rel=1e-8)
    # predict takes a path too, and a user file has no measured value.
    pred = run_json(capsys, "predict", "--vehicle", BMW, "--cycle", str(path))
    assert pred["measured_wh_per_mi"] is None
    assert pred["pct_diff"] is None


def test_resampled_user_csv_reports_notes(capsys, tmp_path):
    path = tmp_path / "half_hz.csv"
    path.write_text("time_s,speed_kmh\n0,0\n2,10\n4,20\n6,10\n8,0\n", encoding="utf-8")
    out = run_json(capsys, "simulate", "--vehicle", BMW, "--cycle", str(path))
    assert out["duration_s"] == 8.0
    assert any("resampled" in note for note in out["cycle_notes"])


@pytest.mark.parametrize("command", ["simulate", "predict"])
def test_standing_still_user_cycle(capsys, tmp_path, command):
    # A user's trace that stands still (e.g. an accessory-draw log) is a valid cycle (docs/METHOD.md §3 idle
    # phase), but it covers no distance, so per-mile energy is undefined: either a clean usage error, or
    # valid JSON with the per-mile values null. Never a traceback (json.dumps refuses NaN).
    path = tmp_path / "parked.csv"
    path.write_text("time_s,speed_mph\n" + "".join(f"{t},0\n" for t in range(61)), encoding="utf-8")
    status, out, err = run(capsys, command, "--vehicle", BMW, "--cycle", str(path), "--json")
    assert "Traceback" not in err
    if status == 2:
        assert out == ""
        assert len(err.strip().splitlines()) == 1
        assert "distance" in err
        return
    assert status == 0
    assert err == ""
    data = json.loads(out)
    assert all_numbers_finite(data)
    if command == "simulate":
        assert data["battery_wh_per_mi"]["net"] is None
        assert data["tractive_wh_per_mi"]["net"] is None
        # The cycle-average battery power is defined: the accessory load alone (Eq. 3.17).
        assert data["battery_kw_cycle_avg"] == pytest.approx(0.315, rel=1e-12)  # BMW preset, 315 W


# --------------------------------------------------------------------------------------
# netline, fit, sensitivity, predict
# --------------------------------------------------------------------------------------


def test_netline_json(capsys):
    out = run_json(capsys, "netline", "--vehicle", BMW)
    assert {"epa", "model"} <= set(out)
    for key in ("epa", "model"):
        line = out[key]
        assert LINE_KEYS <= set(line)
        assert [p["cycle"] for p in line["points"]] == ["udds", "hwfet"]
        for point in line["points"]:
            assert set(point) == {"cycle", "tractive_kw", "battery_kw"}
        assert line["r2"] == pytest.approx(1.0, abs=1e-12)
    # The EPA and model points share the model's tractive power.
    for e, m in zip(out["epa"]["points"], out["model"]["points"], strict=True):
        assert e["tractive_kw"] == m["tractive_kw"]
    assert "epa_note" not in out


def test_netline_with_us06_on_the_bmw_notes_the_missing_measurement(capsys):
    out = run_json(capsys, "netline", "--vehicle", BMW, "--points", "udds,hwfet,us06")
    # The model line has three points (least squares); the EPA line only the two measured ones.
    assert [p["cycle"] for p in out["model"]["points"]] == ["udds", "hwfet", "us06"]
    assert 0.0 < out["model"]["r2"] <= 1.0
    assert [p["cycle"] for p in out["epa"]["points"]] == ["udds", "hwfet"]
    assert out["epa_missing"] == ["us06"]
    assert "no measured EPA energy on us06" in out["epa_note"]
    status, text, _ = run(capsys, "netline", "--vehicle", BMW, "--points", "udds,hwfet,us06")
    assert status == 0
    assert "note:" in text and "us06" in text


def test_netline_three_measured_points_for_the_tesla(capsys):
    out = run_json(capsys, "netline", "--vehicle", TESLA, "--points", "udds,hwfet,us06")
    assert [p["cycle"] for p in out["epa"]["points"]] == ["udds", "hwfet", "us06"]
    assert 0.0 < out["epa"]["r2"] <= 1.0
    assert "epa_note" not in out


def test_fit_json(capsys):
    out = run_json(capsys, "fit", "--vehicle", BMW)
    assert {
        "vehicle",
        "params",
        "cycles",
        "residual_pct",
        "plausible",
        "exact",
        "binding_bounds",
        "locked",
        "family",
        "message",
    } <= set(out)
    assert set(out["params"]) == PARAM_KEYS
    assert out["plausible"] is True
    assert all(abs(r) < 0.1 for r in out["residual_pct"].values())
    assert out["family"]["plausible_count"] > 0


def test_fit_with_locks(capsys):
    out = run_json(capsys, "fit", "--vehicle", BMW, "--lock", "regen_fraction=0.9", "--lock", "offset-w=100")
    assert out["locked"] == ["regen_fraction", "offset_w"]
    assert out["params"]["regen_fraction"] == 0.9
    assert out["params"]["offset_w"] == 100.0


def test_fit_tesla_says_why(capsys):
    out = run_json(capsys, "fit", "--vehicle", TESLA)
    assert out["plausible"] is False
    assert out["binding_bounds"]


def test_sensitivity_json(capsys):
    out = run_json(capsys, "sensitivity", "--vehicle", BMW, "--param", "offset_w", "--values", "0,500,1000")
    assert {"vehicle", "param", "params", "base", "rows"} <= set(out)
    assert set(out["base"]) == {"battery_kw_cycle_avg", "marginal_efficiency_net", "offset_net_kw"}
    assert len(out["rows"]) == 3 * 2
    for row in out["rows"]:
        assert set(row) == {
            "value",
            "cycle",
            "battery_kw_cycle_avg",
            "change_kw",
            "marginal_efficiency_net",
            "offset_net_kw",
        }
    udds = [r["battery_kw_cycle_avg"] for r in out["rows"] if r["cycle"] == "udds"]
    assert udds[0] < udds[1] < udds[2]


def test_predict_json(capsys):
    out = run_json(capsys, "predict", "--vehicle", TESLA, "--cycle", "us06-city")
    assert {"vehicle", "cycle", "battery_wh_per_mi", "measured_wh_per_mi", "pct_diff", "params"} <= set(out)
    # Thesis Table 4.7 (docs/METHOD.md §9): measured 353 DC Wh/mi; prediction within 5 %.
    assert out["battery_wh_per_mi"] == pytest.approx(353, rel=0.05)
    assert out["measured_wh_per_mi"] == pytest.approx(353, rel=0.01)


# --------------------------------------------------------------------------------------
# Listings
# --------------------------------------------------------------------------------------


def test_vehicles_listing(capsys):
    rows = run_json(capsys, "vehicles")
    assert [r["id"] for r in rows] == vehicle_ids()
    assert set(rows[0]) == {"id", "name", "test_mass_kg", "city_mpge", "highway_mpge"}
    assert rows[0]["city_mpge"] == 184.0
    # --search covers the thesis vehicles (first) and the EPA catalogue (ids "epa-...").
    rows = run_json(capsys, "vehicles", "--search", "mach-e")
    assert [r["id"] for r in rows[:2]] == ["ford-mach-e-sr-2021", "ford-mach-e-er-2021"]
    assert len(rows) > 2 and all(r["id"].startswith("epa-") for r in rows[2:])
    status, text, _ = run(capsys, "vehicles")
    assert status == 0 and all(v in text for v in vehicle_ids())


def test_cycles_listing(capsys):
    rows = run_json(capsys, "cycles")
    assert [r["id"] for r in rows] == cycle_ids()
    udds = rows[0]
    assert udds["duration_s"] == 1369.0
    assert udds["distance_mi"] == pytest.approx(7.45, abs=0.005)
    status, text, _ = run(capsys, "cycles")
    assert status == 0 and "hwfet" in text


# --------------------------------------------------------------------------------------
# Bad arguments: exit 2, one line on stderr, no traceback
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bad_csv(tmp_path_factory):
    directory = tmp_path_factory.mktemp("bad")
    (directory / "letters.csv").write_text("time_s,speed_mph\n0,0\n1,abc\n2,0\n", encoding="utf-8")
    (directory / "no_unit.csv").write_text("time,speed\n0,0\n1,1\n2,0\n", encoding="utf-8")
    (directory / "empty.csv").write_text("", encoding="utf-8")
    (directory / "binary.csv").write_bytes(b"\x00\x01\x02time_s")
    return directory


BAD_ARGUMENTS = {
    "unknown vehicle": (["simulate", "--vehicle", "bmw-i3-2018", "--cycle", "udds"], "unknown vehicle"),
    "unknown cycle": (["simulate", "--vehicle", BMW, "--cycle", "ftp72"], "ftp72"),
    "ME in percent": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--marginal-efficiency", "92"], "not percent"),
    "RF in percent": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--regen-fraction", "94"], "not percent"),
    "non-number": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--offset-w", "abc"], "not a number"),
    "nan": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--accessory-w", "nan"], "finite"),
    "negative offset": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--offset-w", "-5"], "out of range"),
    "grade": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--grade-pct", "45"], "grade"),
    "zero regen limit": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--max-regen-kw", "0"], "max-regen"),
    "unknown flag": (["simulate", "--vehicle", BMW, "--cycle", "udds", "--speed", "3"], "unrecognized"),
    "missing flag": (["simulate", "--vehicle", BMW], "--cycle"),
    "unknown command": (["simulat"], "invalid choice"),
    "no command": ([], "required"),
    "lock without =": (["fit", "--vehicle", BMW, "--lock", "regen_fraction"], "NAME=VALUE"),
    "lock unknown": (["fit", "--vehicle", BMW, "--lock", "cutoff_mph=3"], "unknown parameter"),
    "lock non-number": (["fit", "--vehicle", BMW, "--lock", "offset_w=lots"], "not a number"),
    "lock in percent": (["fit", "--vehicle", BMW, "--lock", "marginal_efficiency=92"], "out of range"),
    "fit without data": (["fit", "--vehicle", BMW, "--points", "udds,us06"], "no measured EPA energy"),
    "values not numbers": (["sensitivity", "--vehicle", BMW, "--param", "offset_w", "--values", "a,b"], "--values"),
    "values empty": (["sensitivity", "--vehicle", BMW, "--param", "offset_w", "--values", ","], "--values"),
    "values out of range": (
        ["sensitivity", "--vehicle", BMW, "--param", "marginal_efficiency", "--values", "0.9,92"],
        "out of range",
    ),
    "unknown param": (["sensitivity", "--vehicle", BMW, "--param", "me", "--values", "0.9"], "--param"),
    "points unknown": (["netline", "--vehicle", BMW, "--points", "udds,hwy"], "unknown cycle"),
    "points one": (["netline", "--vehicle", BMW, "--points", "udds"], "at least 2"),
    "points repeated": (["netline", "--vehicle", BMW, "--points", "udds,udds"], "at least 2"),
    "fit points one": (["fit", "--vehicle", BMW, "--points", "hwfet"], "at least 2"),
}


@pytest.mark.parametrize("argv,needle", list(BAD_ARGUMENTS.values()), ids=list(BAD_ARGUMENTS))
def test_bad_arguments_exit_2_with_one_line(capsys, argv, needle):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("error: ")
    assert needle in lines[0]


@pytest.mark.parametrize("name", ["letters.csv", "no_unit.csv", "empty.csv", "binary.csv", "missing.csv", "."])
@pytest.mark.parametrize("command", ["simulate", "predict"])
def test_malformed_csv_path_exits_2_with_one_line(capsys, bad_csv, name, command):
    status, out, err = run(capsys, command, "--vehicle", BMW, "--cycle", str(bad_csv / name))
    assert status == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err


def test_subprocess_module_entry_point(tmp_path):
    # The real `python -m willans_core`, from outside the repository (PYTHONPATH points at it).
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    done = subprocess.run(
        [sys.executable, "-m", "willans_core", "simulate", "--vehicle", BMW, "--cycle", "udds", "--json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(166, rel=0.01)  # Table 4.4 (docs/METHOD.md §9)
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "willans_core",
            "simulate",
            "--vehicle",
            BMW,
            "--cycle",
            "udds",
            "--marginal-efficiency",
            "92",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=60,
    )
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1
    assert "Traceback" not in bad.stderr
