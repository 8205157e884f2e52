"""CLI tests of ``label`` and ``cold``: JSON layout, what-ifs, and one-line exit-2 errors.

Reference: docs/METHOD.md "Label values and range", the 2017 BMW i3 label 129 / 106 City / Highway, 118 combined (Table 4.6 parameters give
the thesis's City/Highway energy within 1 %, so the rounded label agrees); Table 4.1 label range 114 mi.
"""

from __future__ import annotations

import math

import pytest
from support import run_cli, run_cli_json

BMW = "bmw-i3-2017"


run, run_json = run_cli, run_cli_json


def test_label_json_layout_and_values(capsys):
    out = run_json(capsys, "label", "--vehicle", BMW)
    for part in ("city", "highway", "combined"):
        assert {"unadjusted_mpge", "label_mpge", "label_kwh_per_100mi"} <= set(out[part])
    assert round(out["city"]["label_mpge"]) == 129
    assert round(out["highway"]["label_mpge"]) == 106
    assert round(out["combined"]["label_mpge"]) == 118
    assert out["method"] == "0.7 cap"
    assert out["range_mi"] == pytest.approx(114.0, rel=0.03)  # Table 4.1, within the band of tests/test_label.py


def test_label_range_null_without_usable_energy_and_given_with_it(capsys):
    vid = "epa-2019-tsl-xd219-126944-0"
    out = run_json(capsys, "label", "--vehicle", vid)
    assert out["range_mi"] is None and out["combined"]["range_mi"] is None
    given = run_json(capsys, "label", "--vehicle", vid, "--usable-kwh", "98")
    assert given["range_mi"] == pytest.approx(98_000.0 / given["combined"]["adjusted_dc_wh_per_mi"], rel=1e-12)


def test_label_parameter_flags_and_mass_what_if(capsys):
    base = run_json(capsys, "label", "--vehicle", BMW)
    better = run_json(capsys, "label", "--vehicle", BMW, "--offset-w", "0")
    assert better["combined"]["label_mpge"] > base["combined"]["label_mpge"]
    heavier = run_json(capsys, "label", "--vehicle", BMW, "--mass-delta-kg", "100")
    assert heavier["range_mi"] < base["range_mi"]
    assert heavier["baseline"]["range_mi"] == pytest.approx(base["range_mi"], rel=1e-12)
    assert heavier["delta"]["combined"]["range_mi"] == pytest.approx(heavier["range_mi"] - base["range_mi"], rel=1e-9)
    assert "what-if" in heavier["what_if_note"]


def test_label_table_text(capsys):
    status, out, err = run(capsys, "label", "--vehicle", BMW, "--extra-load-w", "1000")
    assert status == 0 and err == ""
    assert "what-if" in out and "combined" in out


def test_cold_lists_vehicles_without_id(capsys):
    rows = run_json(capsys, "cold")
    assert len(rows) == 23
    assert sum(r["used"] for r in rows) == 20
    status, out, _ = run(capsys, "cold")
    assert status == 0 and "epa-2019-tsl-xd219-126944-0" in out and "20 of 23" in out


def test_cold_one_vehicle(capsys):
    out = run_json(capsys, "cold", "--vehicle", "tesla-model-x-lr-2019")
    assert out["cold_kwh_per_100mi"] == pytest.approx(30.8)
    assert 0 < out["heating_w"] < 3000
    assert out["cold_range_mi"] == pytest.approx(98_000.0 / out["cold_dc_wh_per_mi"])
    cat = run_json(capsys, "cold", "--vehicle", "epa-2021-tsl-yr121-033006-0")  # usable energy from its label
    assert cat["usable_source"] == "implied by the fueleconomy.gov label" and cat["cold_range_mi"] > 0
    vinfast = run_json(capsys, "cold", "--vehicle", "epa-2023-vtp-c-03-0")  # no fueleconomy.gov match
    assert vinfast["cold_range_mi"] is None and math.isfinite(vinfast["heating_w"])
    given = run_json(capsys, "cold", "--vehicle", "epa-2023-vtp-c-03-0", "--usable-kwh", "82")
    assert (
        given["cold_range_mi"] == pytest.approx(82_000.0 / given["cold_dc_wh_per_mi"])
        and given["usable_source"] == "given"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ("label", "--vehicle", "nope"),
        ("label",),
        ("label", "--vehicle", BMW, "--usable-kwh", "-3"),
        ("label", "--vehicle", BMW, "--usable-kwh", "nan"),
        ("label", "--vehicle", BMW, "--scale-a", "0"),
        ("label", "--vehicle", BMW, "--mass-delta-kg", "-1400"),
        ("label", "--vehicle", BMW, "--marginal-efficiency", "92"),
        ("label", "--vehicle", BMW, "--method", "magic"),
        ("label", "--vehicle", BMW, "--extra-load-w", "-5"),
        ("cold", "--vehicle", BMW),
        ("cold", "--vehicle", "epa-2023-hyx-ce1u467ea114r-1"),
        ("cold", "--usable-kwh", "50"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "Traceback" not in err


def test_label_tornado_and_per_100w(capsys):
    out = run_json(capsys, "label", "--vehicle", BMW, "--tornado")
    names = [r["name"] for r in out["tornado"]]
    assert names[0] == "marginal_efficiency" and len(names) == 9
    assert out["accessory_per_100w"]["range_mi"]["combined"] < 0
    status, text, _ = run(capsys, "label", "--vehicle", BMW, "--tornado")
    assert status == 0 and "+100 W of accessory load" in text


def test_label_notes_parameters_that_miss_epa(capsys):
    """The catalogue preset is not fitted: the output says so and gives EPA's own label (0.7 × unadjusted)."""
    out = run_json(capsys, "label", "--vehicle", "epa-2021-tsl-yr121-033006-0")
    assert "fit them first" in out["note"]
    assert out["epa_measured_label_mpge"]["city"] == pytest.approx(0.7 * 190.8, rel=1e-9)  # CATALOGUE row: 190.8
    assert "note" not in run_json(capsys, "label", "--vehicle", BMW)  # Table 4.6 values hit EPA within 1 %
