"""``python -m willans_core logs fit|predict``: the documented JSON, the round trip of --params, one-line errors."""

from __future__ import annotations

import json

import pytest
from support import REPO_ROOT, run_cli, run_cli_json

TUM = REPO_ROOT / "assets" / "real_world" / "tum_bmw_i3"
I3 = "epa-2014-bmx-vx51000-0"
FILES = [str(TUM / "1hz" / f"Trip{k}.csv") for k in ("B03", "B05", "B11", "A09")]
TRIP_KEYS = {"file", "measured_wh", "predicted_wh", "error_pct", "r2"}


def test_fit_json_holds_trips_params_intervals_and_leave_one_out(capsys, tmp_path):
    out = run_cli_json(capsys, "logs", "fit", "--vehicle", I3, "--resamples", "10", *FILES)
    assert [t["file"] for t in out["trips"]] == [f.rsplit("/", 1)[-1] for f in FILES]
    assert all(TRIP_KEYS <= set(t) for t in out["trips"])
    assert set(out["intervals"]) == {"marginal_efficiency", "regen_fraction", "offset_w", "accessory_w", "cold_w_per_k"}
    for name, iv in out["intervals"].items():
        value = out["params"][name]
        assert iv["low"] <= value <= iv["high"] and iv["method"] == "bootstrap over trips"
    loo = out["leave_one_out"]
    assert len(loo["trips"]) == 4 and loo["median_abs_error_pct"] >= 0
    # predict --params takes the whole JSON fit printed, and reproduces the fitted trips' energies
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(out), encoding="utf-8")
    pred = run_cli_json(capsys, "logs", "predict", "--vehicle", I3, "--params", str(path), *FILES)
    for a, b in zip(pred["trips"], out["trips"], strict=True):
        assert TRIP_KEYS <= set(a)
        assert a["predicted_wh"] == pytest.approx(b["predicted_wh"], rel=1e-9)


def test_fit_with_a_lock_and_extra_mass(capsys):
    out = run_cli_json(
        capsys,
        "logs",
        "fit",
        "--vehicle",
        I3,
        "--resamples",
        "5",
        "--extra-mass-kg",
        "80",
        "--lock",
        "marginal_efficiency=0.9",
        *FILES[:2],
    )
    assert out["params"]["marginal_efficiency"] == 0.9 and out["extra_mass_kg"] == 80.0
    assert {"name": "marginal_efficiency", "kind": "locked", "value": 0.9, "limit": 0.9} in out["bounds"]
    # two trips: a bootstrap over trips cannot give intervals, and says so instead of printing a point as one
    assert out["intervals"] == {} and "at least 3 fitted trips" in out["intervals_note"]
    assert out["epa_autofit"]["params"]["marginal_efficiency"] > 0


def test_predict_defaults_to_the_vehicle_preset_and_reads_raw_files(capsys):
    status, out, err = run_cli(capsys, "logs", "predict", "--vehicle", I3, str(TUM / "raw" / "TripB03.csv"))
    assert status == 0, err
    assert "TripB03.csv" in out and "measured_wh" in out


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["logs", "fit", "--vehicle", I3, "/nonexistent/trip.csv"], "log file 'trip.csv' does not exist"),
        (["logs", "fit", "--vehicle", I3, str(TUM)], "is a directory"),
        (["logs", "fit", "--vehicle", I3, "--lock", "speed=3", FILES[0]], "unknown parameter"),
        (["logs", "fit", "--vehicle", I3, "--lock", "marginal_efficiency=1.5", FILES[0]], "allowed"),
        (["logs", "fit", "--vehicle", I3, "--extra-mass-kg", "-5", FILES[0]], "extra mass -5 kg is out of range"),
        (["logs", "predict", "--vehicle", I3, "--params", FILES[0], FILES[0]], "is not valid JSON"),
        (["logs", "predict", "--vehicle", "nope", FILES[0]], "unknown vehicle"),
        (["logs", "fit", "--vehicle", I3, "x" * 5000], "cannot be read"),
        (["logs", "frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_are_one_line_exit_2(capsys, args, expected):
    status, out, err = run_cli(capsys, *args)
    assert status == 2
    assert expected in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_bad_log_names_its_row_and_column(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_kmh,power_w\n0,0,100\n1,,100\n", encoding="utf-8")
    status, _, err = run_cli(capsys, "logs", "predict", "--vehicle", I3, str(bad))
    assert status == 2 and "bad.csv: row 3, column 'speed_kmh'" in err


def test_deeply_nested_params_are_refused_before_parsing(capsys, tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 19000, encoding="utf-8")
    status, _, err = run_cli(capsys, "logs", "predict", "--vehicle", I3, "--params", str(deep), FILES[0])
    assert status == 2 and "nests 19000 levels deep; at most 20 are allowed" in err
