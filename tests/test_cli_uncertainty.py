"""Tests for the CLI's ``--uncertainty`` (fit, predict, fleet).

Bad arguments must exit 2 with exactly one line on stderr. Expected numbers come from
willans_core.uncertainty itself only where the CLI must pass them through unchanged; the
method's own checks are in test_uncertainty.py and test_uncertainty_calibration.py.
Sources: docs/METHOD.md §9 Table 4.7 (the Model X's measured US06 City 353 DC Wh/mi).
"""

from __future__ import annotations

import csv
import io
import json

import pytest
from support import run_cli

from willans_core.uncertainty import QUANTITIES

BMW = "bmw-i3-2017"
TESLA = "tesla-model-x-lr-2019"


run = run_cli


def test_fit_uncertainty_json_has_the_issue_keys(capsys):
    code, out, err = run(capsys, "fit", "--vehicle", BMW, "--uncertainty", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["level"] == 0.9
    assert set(data["intervals"]) == set(QUANTITIES)
    assert all(low < high for low, high in data["intervals"].values())
    assert data["spread_pct"] == {"udds": pytest.approx(2.3088, abs=1e-4), "hwfet": pytest.approx(1.4687, abs=1e-4)}
    assert data["correlation"]["offset_w"]["offset_w"] == pytest.approx(1.0)
    assert data["uncertainty"]["seed"] == 0 and data["uncertainty"]["accepted"] > 100
    # The point fit is unchanged by --uncertainty.
    _, plain, _ = run(capsys, "fit", "--vehicle", BMW, "--json")
    assert json.loads(plain)["params"] == data["params"]


def test_fit_uncertainty_level_seed_and_spread(capsys):
    _, a, _ = run(capsys, "fit", "--vehicle", BMW, "--uncertainty", "--json", "--level", "0.8", "--seed", "3")
    _, b, _ = run(capsys, "fit", "--vehicle", BMW, "--uncertainty", "--json", "--level", "0.8", "--seed", "3")
    assert json.loads(a)["intervals"] == json.loads(b)["intervals"]  # deterministic for a seed
    _, wide, _ = run(capsys, "fit", "--vehicle", BMW, "--uncertainty", "--json", "--spread-pct", "5,3")
    _, base, _ = run(capsys, "fit", "--vehicle", BMW, "--uncertainty", "--json")
    w = json.loads(wide)["intervals"]["offset_net_kw"]
    n = json.loads(base)["intervals"]["offset_net_kw"]
    assert w[1] - w[0] > n[1] - n[0]
    assert json.loads(wide)["spread_pct"] == {"udds": 5.0, "hwfet": 3.0}


def test_fit_uncertainty_text_and_three_points(capsys):
    code, out, _ = run(capsys, "fit", "--vehicle", TESLA, "--uncertainty", "--points", "udds,hwfet,us06")
    assert code == 0
    assert "90 % intervals" in out and "with us06" in out and "ME_net" in out


def test_predict_uncertainty_model_x_us06_city(capsys):
    code, out, err = run(capsys, "predict", "--vehicle", TESLA, "--cycle", "us06-city", "--uncertainty", "--json")
    assert code == 0 and err == ""
    interval = json.loads(out)["prediction_interval"]
    assert interval["measured_wh_per_mi"] == pytest.approx(353, rel=0.01)  # Table 4.7
    low, high = interval["interval_wh_per_mi"]
    assert low < interval["median_wh_per_mi"] < high
    _, text, _ = run(capsys, "predict", "--vehicle", TESLA, "--cycle", "us06-city", "--uncertainty")
    assert "90 % interval" in text and "a single measurement" in text


def test_fleet_uncertainty_adds_interval_columns(capsys):
    code, out, err = run(capsys, "fleet", "--make", "tesla", "--year", "2019", "--uncertainty", "--csv")
    assert code == 0 and err == ""
    rows = list(csv.DictReader(io.StringIO(out)))
    assert rows and {"marginal_efficiency_low", "offset_net_kw_high", "accepted"} <= set(rows[0])
    _, text, _ = run(capsys, "fleet", "--make", "tesla", "--year", "2019", "--uncertainty")
    assert "ME_int" in text and "90 % intervals for" in text


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["fit", "--vehicle", BMW, "--uncertainty", "--level", "1.5"], "--level"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--level", "90"], "not percent"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--spread-pct", "2"], "CITY,HIGHWAY"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--spread-pct", "2,40"], "out of range"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--samples", "10"], "--samples"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--seed", "-1"], "--seed"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--lock", "offset_w=100"], "--lock"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--points", "hwfet,udds"], "udds,hwfet"),
        (["fit", "--vehicle", BMW, "--uncertainty", "--points", "udds,hwfet,us06"], "us06"),
        (["fit", "--vehicle", BMW, "--level", "0.8"], "--uncertainty"),
        (["predict", "--vehicle", BMW, "--cycle", "udds", "--samples", "5000"], "--uncertainty"),
        (["fleet", "--uncertainty", "--level", "0.1"], "--level"),
    ],
)
def test_bad_uncertainty_arguments_exit_2_with_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err
