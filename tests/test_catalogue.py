"""Tests for the EPA catalogue (willans_core.catalogue), its build script and the fleet CLI.

Sources: assets/vehicles/CATALOGUE.md (the rules and counts), assets/vehicles/thesis_vehicles.csv
(the thesis vehicles' EPA road load, copied from the Test Car List), docs/METHOD.md §4, Eq. (3.21)-(3.25).
The rebuild test runs the build on its default inputs, the byte copies in tools/source_data/.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from support import load_tool, read_csv, run_cli

from willans_core import catalogue as cat
from willans_core import fleet as fl
from willans_core import search
from willans_core.cycles import load_cycle
from willans_core.errors import AssetError, ParameterError, UnknownIdError
from willans_core.fitting import autofit
from willans_core.netline import epa_net_line
from willans_core.simulation import simulate
from willans_core.units import KG_PER_LB
from willans_core.vehicles import DEFAULT_CHARGE_EFFICIENCY, all_vehicles, load_vehicle, vehicle_ids

REPO_ROOT = Path(__file__).resolve().parent.parent
BUILD_SCRIPT = REPO_ROOT / "tools" / "build_catalogue.py"
SOURCE = REPO_ROOT / "tools" / "source_data" / "epa_test_car_ev_configs.csv"
CATALOGUE_MD = REPO_ROOT / "assets" / "vehicles" / "CATALOGUE.md"
THESIS_FILE = REPO_ROOT / "assets" / "vehicles" / "thesis_vehicles.csv"
#: Kept rows, CATALOGUE.md "Exclusion rules and counts".
KEPT = 442  # MY2011-2024: the base extract plus EPA's MY2023 (2024-05-17) and MY2024 releases
ID_PATTERN = re.compile(r"^epa-(\d{4})-([a-z0-9]+(?:-[a-z0-9]+)*)-(\d)$")
#: Words that name a plug-in hybrid or range extender (none may remain).
PHEV_WORDS = re.compile(r"phev|plug-in|\brex\b|energi|e-hybrid|hybrid|\bt8\b|a3 e-tron|volt\b|prius", re.I)


@pytest.fixture(scope="module")
def build():
    from willans_core import catalogue_build

    return catalogue_build


run = run_cli


# --------------------------------------------------------------------------------------
# The asset
# --------------------------------------------------------------------------------------


def test_catalogue_loads_with_unique_stable_ids(rows, build):
    assert len(rows) == KEPT
    ids = [r["vehicle_id"] for r in rows]
    assert len(set(ids)) == len(ids)
    for r in rows:
        assert ID_PATTERN.match(r["vehicle_id"]), r["vehicle_id"]
        # The id is a function of the EPA row's identity only (file year, mfr code, Test Vehicle ID, config).
        assert r["vehicle_id"] == build.vehicle_id(r), r["vehicle_id"]
    assert "epa-2019-tsl-xd219-126944-0" in ids  # the brief's example: the thesis Model X
    assert cat.catalogue_ids() == ids


def test_every_kept_row_is_a_valid_battery_electric_vehicle(rows, build):
    for r in rows:
        where = r["vehicle_id"]
        assert r["etw_lb"] > 0, where
        for key in ("target_a_lbf", "target_b_lbf_per_mph", "target_c_lbf_per_mph2"):
            assert math.isfinite(r[key]), where
        assert r["target_a_lbf"] > 0 and r["target_c_lbf_per_mph2"] > 0, where
        # MPGe, not kWh/100 mi (rule 7), and below the 250 MPGe ceiling (rule 8).
        assert 50.0 <= r["city_mpge"] <= 250.0 and 50.0 <= r["highway_mpge"] <= 250.0, where
        # BEV only: no engine in the test group (rule 2), no PHEV/REx name (rule 1).
        assert build.engine_displacement_l(r["test_group"]) in (0.0, None), where
        assert not PHEV_WORDS.search(f"{r['make']} {r['model']} {r['epa_model']}"), where
        assert r["drive"] in cat.DRIVES, where
        assert 2011 <= r["model_year"] <= 2024, where
        assert r["source_file_year"] == str(r["model_year"]) and r["csv_rows"], where
    assert len(cat.catalogue_vehicles()) == KEPT  # each row is a valid Vehicle


def test_flagged_fuel_economy_is_derived_as_documented(rows):
    converted = [r for r in rows if "fe_converted_from_kwh_per_100mi" in r["flags"]]
    repeats = [r for r in rows if "fe_mean_of_repeats" in r["flags"]]
    assert len(converted) == 47 and len(repeats) == 23  # CATALOGUE.md flag table
    for r in converted:
        # MPGe = 33.7 kWh/gal × 100 / (mean kWh/100 mi), Eq. (3.21); confirmed by a fueleconomy.gov id.
        for printed, used in ((r["cd_udds_as_printed"], r["city_mpge"]), (r["cd_hwy_as_printed"], r["highway_mpge"])):
            kwh = [float(x) for x in printed.split(";")]
            assert used == pytest.approx(3370.0 / (sum(kwh) / len(kwh)), abs=5e-4)
        assert r["fueleconomy_gov_id"].isdigit()
    for r in repeats:
        if "fe_converted_from_kwh_per_100mi" in r["flags"]:
            continue
        for printed, used in ((r["cd_udds_as_printed"], r["city_mpge"]), (r["cd_hwy_as_printed"], r["highway_mpge"])):
            mpge = [float(x) for x in printed.split(";")]
            assert used == pytest.approx(len(mpge) / sum(1.0 / m for m in mpge), abs=5e-4)  # mean energy per mile
    plain = [r for r in rows if not r["flags"] or r["flags"] == ("thesis_vehicle",)]
    for r in plain:
        assert r["city_mpge"] == float(r["cd_udds_as_printed"]) and r["highway_mpge"] == float(r["cd_hwy_as_printed"])


def test_thesis_vehicles_in_the_catalogue_carry_the_thesis_road_load(rows):
    thesis = {r["vehicle_id"]: r for r in read_csv(THESIS_FILE)}
    linked = {r["thesis_vehicle_id"]: r for r in rows if r["thesis_vehicle_id"]}
    assert set(linked) == set(thesis) == set(vehicle_ids())
    assert cat.thesis_vehicle_ids_in_catalogue() == {k: r["vehicle_id"] for k, r in linked.items()}
    for vid, t in thesis.items():
        c = linked[vid]
        assert f"MY{c['source_file_year']} {c['test_vehicle_id']}" == t["epa_test_vehicle"]
        assert c["etw_lb"] == float(t["etw_lb"])
        assert c["target_a_lbf"] == float(t["target_a_lbf"])
        assert c["target_b_lbf_per_mph"] == float(t["target_b_lbf_per_mph"])
        assert c["target_c_lbf_per_mph2"] == float(t["target_c_lbf_per_mph2"])
        # The thesis's fuel economy is the Test Car List's, rounded (PROVENANCE.md §2; the Leaf differs).
        if vid != "nissan-leaf-2016":
            assert round(c["city_mpge"]) == round(float(t["city_mpge"]))
        # ...and the thesis vehicle keeps its own charging efficiency and preset.
        thesis_vehicle, catalogue_vehicle = load_vehicle(vid), load_vehicle(c["vehicle_id"])
        assert catalogue_vehicle.road_load_si == pytest.approx(thesis_vehicle.road_load_si, rel=1e-12)
        assert catalogue_vehicle.test_mass_kg == pytest.approx(thesis_vehicle.test_mass_kg, rel=1e-12)
        assert catalogue_vehicle.charge_efficiency == DEFAULT_CHARGE_EFFICIENCY
        assert thesis_vehicle.preset != cat.CATALOGUE_PRESET


def test_rebuild_gives_the_same_bytes(tmp_path, capsys):
    # The base extract plus EPA's own MY2023 and MY2024 workbooks (the defaults), through the tools script.
    out = tmp_path / "epa_catalogue.csv"
    assert load_tool("build_catalogue").main(["--base", str(SOURCE), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert out.read_bytes() == cat.CATALOGUE_FILE.read_bytes()
    assert (tmp_path / "epa_excluded.csv").read_bytes() == cat.EXCLUDED_FILE.read_bytes()
    # CATALOGUE.md's counts table is the one the build prints.
    doc = CATALOGUE_MD.read_text(encoding="utf-8")
    for line in printed.splitlines():
        match = re.match(r"\| (\d+) \| `(\w+)`: .* \| (\d+) \|$", line)
        if match:
            number, rule, count = match.groups()
            assert re.search(rf"\| {number} \| `{rule}`: .* \| {count} \|", doc), line
    assert f"| – | **kept** | **{KEPT}** |" in printed and f"| – | **kept** | **{KEPT}** |" in doc


def test_build_refuses_missing_source(tmp_path, capsys):
    assert load_tool("build_catalogue").main(["--base", str(tmp_path / "none.csv"), "--out", str(tmp_path / "x")]) == 2
    assert "not found" in capsys.readouterr().err


def test_ids_do_not_depend_on_row_order(build):
    row = {"source_file_year": "2019", "mfr_code": "TSL", "test_vehicle_id": "XD219-126944", "config": "0"}
    assert build.vehicle_id(row) == "epa-2019-tsl-xd219-126944-0"
    assert build.vehicle_id({**row, "test_vehicle_id": "AU373-6-0813/16"}) == "epa-2019-tsl-au373-6-0813-16-0"


def test_missing_or_corrupt_catalogue_names_the_file(tmp_path):
    with pytest.raises(AssetError, match=r"none\.csv"):
        cat.load_catalogue(tmp_path / "none.csv")
    original = cat.CATALOGUE_FILE.read_text(encoding="utf-8").splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([original[0], original[1].replace(",6000,", ",heavy,", 1)]) + "\n", encoding="utf-8")
    with pytest.raises(AssetError, match=r"bad\.csv is corrupt: line 2 .*etw_lb"):
        cat.load_catalogue(bad)
    short = tmp_path / "short.csv"
    short.write_text("vehicle_id,make\nx,y\n", encoding="utf-8")
    with pytest.raises(AssetError, match=r"short\.csv is corrupt: missing columns"):
        cat.load_catalogue(short)
    dupe = tmp_path / "dupe.csv"
    dupe.write_text("\n".join([original[0], original[1], original[1]]) + "\n", encoding="utf-8")
    with pytest.raises(AssetError, match="repeated id"):
        cat.load_catalogue(dupe)


# --------------------------------------------------------------------------------------
# Vehicles, load_vehicle and search
# --------------------------------------------------------------------------------------


def test_catalogue_vehicles_use_the_documented_defaults():
    v = cat.catalogue_vehicle("epa-2019-tsl-xd219-126944-0")
    assert v.charge_efficiency == DEFAULT_CHARGE_EFFICIENCY == 0.88
    assert v.preset == cat.CATALOGUE_PRESET
    p = cat.CATALOGUE_PRESET
    assert (p.marginal_efficiency, p.offset_w, p.accessory_w, p.regen_fraction) == (0.92, 500.0, 575.0, 0.94)
    assert p.cutoff_mph == pytest.approx(5.0) and math.isinf(p.max_regen_w)
    assert v.test_mass_kg == pytest.approx(6000 * KG_PER_LB, rel=1e-12)
    assert v.mpge("udds") == 132.1 and v.mpge("hwfet") == 124.8
    # The user can change the charging efficiency.
    assert cat.catalogue_vehicles(0.9)[0].charge_efficiency == 0.9
    with pytest.raises(ParameterError, match="charge_efficiency"):
        cat.catalogue_vehicles(88)


def test_load_vehicle_resolves_catalogue_ids_and_keeps_thesis_ids():
    assert load_vehicle("epa-2019-tsl-xd219-126944-0") is cat.catalogue_vehicle("epa-2019-tsl-xd219-126944-0")
    assert [load_vehicle(v).vehicle_id for v in vehicle_ids()] == vehicle_ids()
    assert load_vehicle("bmw-i3-2017").preset.marginal_efficiency == 0.92  # thesis Table 4.6, unchanged
    with pytest.raises(UnknownIdError, match=r"allowed: bmw-i3-2017.*vehicles --search"):
        load_vehicle("bmw-i3-2018")
    with pytest.raises(UnknownIdError, match=r"did you mean epa-2019-tsl-xd219-126944-0.*--search"):
        load_vehicle("epa-2019-tsl-xd219-126944-9")


@pytest.mark.parametrize(
    ("text", "expected_first"),
    [
        ("mach-e", "ford-mach-e-sr-2021"),
        ("MODEL 3", "epa-2017-tsl-3r217-r00012-0"),
        ("xd219", "epa-2019-tsl-xd219-126944-0"),
        ("aycan", "porsche-taycan-turbo-2020"),  # part of a word, three letters or more
        ("leaf 2016", "nissan-leaf-2016"),
        ("ioniq 6 standard", "epa-2023-hyx-ce1u465ea113r-0"),
        ("epa-2019-tsl-xd219-126944-0", "epa-2019-tsl-xd219-126944-0"),
    ],
)
def test_search_finds_vehicles_by_part_of_their_name(text, expected_first):
    found = search.search_vehicles(text, limit=None)
    assert found and found[0].vehicle_id == expected_first


def test_search_rules():
    # Thesis vehicles first, then the catalogue; every word must match.
    bolt = [v.vehicle_id for v in search.search_vehicles("bolt", limit=None)]
    assert bolt[0] == "chevrolet-bolt-2020" and all(v.startswith("epa-") for v in bolt[1:]) and len(bolt) > 3
    # A year matches any model year the test is listed under (carry-overs included).
    assert all(2022 in v.model_years for v in search.search_vehicles("bolt 2022", limit=None))
    # A one-character word must begin a word: "3" does not match every 2013 vehicle.
    assert all("3" in v.model.split() or "3" in v.name.split() for v in search.search_vehicles("tesla 3", limit=None))
    assert search.search_vehicles("no such car zzz") == []
    assert len(search.search_vehicles("", limit=None)) == 8 + KEPT
    assert len(search.search_vehicles("tesla", limit=5)) == 5
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ParameterError, match="limit"):
            search.search_vehicles("tesla", limit=bad)
    rows = search.search_rows("model x 2019", limit=3)
    assert [r["source"] for r in rows] == ["thesis", "catalogue", "catalogue"]
    assert set(rows[0]) == {
        "id",
        "name",
        "label",
        "source",
        "make",
        "model",
        "model_year",
        "model_years",
        "drive",
        "test_mass_kg",
        "city_mpge",
        "highway_mpge",
    }
    labels = [r["label"] for r in search.search_rows("", limit=None)]
    assert len(set(labels)) == len(labels)  # unique, for a select box


def test_every_catalogue_vehicle_is_found_by_its_name():
    """Done means: a user finds any battery-electric vehicle by typing part of its name."""
    for v in cat.catalogue_vehicles():
        for text in (v.name, f"{v.make} {v.model.split()[0]}", v.vehicle_id):
            assert v in search.search_vehicles(text, limit=None), (v.vehicle_id, text)


def test_facets_and_filters():
    facets = cat.catalogue_facets()
    assert facets["years"] == list(range(2011, 2025))
    assert "Tesla" in facets["makes"] and "Lucid" in facets["makes"] and "2022" not in facets["makes"]
    assert facets["drives"] == ["AWD", "4WD", "FWD", "RWD"]
    vehicles = cat.catalogue_vehicles()
    teslas = search.filter_vehicles(vehicles, make="tesla")
    assert teslas and all(v.make == "Tesla" for v in teslas)
    assert search.filter_vehicles(vehicles, make="mercedes") == search.filter_vehicles(vehicles, make="Mercedes-Benz")
    both = search.filter_vehicles(vehicles, year=[2021, 2022], drive="rwd")
    assert both and all({2021, 2022} & set(v.model_years) and v.drive == "RWD" for v in both)
    assert search.filter_vehicles(vehicles, year="2020") == search.filter_vehicles(vehicles, year=2020)
    assert search.filter_vehicles(vehicles, year=2011, make="tesla") == []  # valid values, no vehicle
    with pytest.raises(UnknownIdError, match="years here: 2011-2024"):
        search.filter_vehicles(vehicles, year=1999)
    with pytest.raises(ParameterError, match="whole number"):
        search.filter_vehicles(vehicles, year=2020.5)
    with pytest.raises(UnknownIdError, match="makes here: Acura, Audi"):
        search.filter_vehicles(vehicles, make="zonda")
    with pytest.raises(UnknownIdError, match="allowed: AWD, 4WD, FWD, RWD"):
        search.filter_vehicles(vehicles, drive="2WD")


# --------------------------------------------------------------------------------------
# Fleet results
# --------------------------------------------------------------------------------------


def test_fleet_results_cover_every_vehicle_with_finite_values(fleet):
    assert len(fleet) == KEPT and fleet.vehicle_ids == cat.catalogue_ids()
    cols = fleet.columns()
    assert list(cols) == list(fl.FLEET_COLUMNS)
    for key, values in cols.items():
        assert len(values) == KEPT, key
        text = ("vehicle_id", "name", "make", "model", "drive", "fit_status", "fit_class", "fit_class_text")
        lists_or_text = ("model_years", "data_flags", "eta_window", "eta_window_low_limit", "eta_window_high_limit")
        if key in ("eta_window_min", "eta_window_max"):  # None where there is no window
            assert all(v is None or math.isfinite(v) for v in values), key
        elif key not in text + lists_or_text + ("binding_bound",):
            assert np.all(np.isfinite(np.asarray(values, dtype=float))), key
    counts = fleet.counts()
    assert counts["vehicles"] == KEPT
    assert counts["plausible_exact"] + counts["without_plausible_exact"] == KEPT
    assert 0 < counts["plausible_exact"] < KEPT
    # Exact fits hit both EPA points (checked by simulation with the fitted parameters).
    assert np.abs(fleet.residual_pct[fleet.exact]).max() < 0.01
    assert not fleet.marginal_efficiency.flags.writeable
    rows = fleet.rows()
    assert set(rows[0]) == set(fl.FLEET_COLUMNS)
    json.dumps(rows, allow_nan=False)


def test_epa_net_line_and_powers_equal_the_single_vehicle_functions(fleet):
    # docs/METHOD.md §4 via willans_core.netline: the batch line equals the one-vehicle line.
    for i in range(0, KEPT, 23):
        v = fleet.vehicles[i]
        line = epa_net_line(v)
        assert fleet.marginal_efficiency_net[i] == pytest.approx(line.marginal_efficiency_net, rel=1e-9)
        assert fleet.offset_net_kw[i] == pytest.approx(line.offset_net_kw, rel=1e-9, abs=1e-12)
        for k, cycle_id in enumerate(("udds", "hwfet")):
            energies = simulate(v, load_cycle(cycle_id)).energies
            assert fleet.tractive_kw[i, k] == pytest.approx(float(energies.tractive_kw_cycle_avg), rel=1e-9)
            assert fleet.battery_kw[i, k] == pytest.approx(line.points[k].battery_kw, rel=1e-12)


def _sample(fleet) -> list[int]:
    """Every 10th vehicle plus the first two of each fit status: 35 or so of 310."""
    status = fleet.status
    picks = set(range(0, KEPT, 10))
    for s in set(status):
        picks.update([i for i, x in enumerate(status) if x == s][:2])
    return sorted(picks)


def test_the_fleet_fit_equals_autofit_on_a_sample(fleet):
    """batch equals single: same pick rule and grid as fitting.autofit.

    Tolerance: ME and RF within 1e-6, offset and accessory within 1e-3 W, residuals within
    1e-6 percentage points, the same exact and plausible flags. (The brief allows grid-sized
    differences with residuals under 0.1 %; the batch reproduces autofit to rounding.)
    """
    for i in _sample(fleet):
        v = fleet.vehicles[i]
        single = autofit(v, with_family=False)
        p = single.params
        assert fleet.marginal_efficiency[i] == pytest.approx(p.marginal_efficiency, abs=1e-6), v.vehicle_id
        assert fleet.regen_fraction[i] == pytest.approx(p.regen_fraction, abs=1e-6), v.vehicle_id
        assert fleet.offset_w[i] == pytest.approx(p.offset_w, abs=1e-3), v.vehicle_id
        assert fleet.accessory_w[i] == pytest.approx(p.accessory_w, abs=1e-3), v.vehicle_id
        assert (bool(fleet.exact[i]), bool(fleet.plausible[i])) == (single.exact, single.plausible), v.vehicle_id
        residual = [single.residual_pct["udds"], single.residual_pct["hwfet"]]
        assert fleet.residual_pct[i] == pytest.approx(residual, abs=1e-6), v.vehicle_id
        assert fleet.fit_params(v.vehicle_id).cutoff_mps == v.preset.cutoff_mps


def test_the_fleet_fit_equals_autofit_for_the_thesis_vehicles():
    # Their presets carry a regen power limit (the motor power), applied exactly in both.
    result = fl.fleet_results(all_vehicles())
    assert result.vehicle_ids == vehicle_ids()
    for v in result.vehicles:
        p = autofit(v, with_family=False).params
        got = result.fit_params(v.vehicle_id)
        assert got.max_regen_w == v.preset.max_regen_w
        for name, tol in (
            ("marginal_efficiency", 1e-6),
            ("offset_w", 1e-3),
            ("accessory_w", 1e-3),
            ("regen_fraction", 1e-6),
        ):
            assert getattr(got, name) == pytest.approx(getattr(p, name), abs=tol), (v.vehicle_id, name)
    assert result.exact.all()


def test_fleet_filters_and_charge_efficiency(fleet):
    teslas = fl.fleet_results(make="tesla", year=2021)
    assert teslas.vehicle_ids == [v.vehicle_id for v in fleet.vehicles if v.make == "Tesla" and v.model_year == 2021]
    assert len(fl.fleet_results(year=2011, make="tesla")) == 0
    # EPA battery power scales with the charging efficiency, Eq. (3.22).
    lower = fl.fleet_results(make="kia", charge_efficiency=0.85)
    kia = [i for i, v in enumerate(fleet.vehicles) if v.make == "Kia"]
    assert lower.battery_kw == pytest.approx(fleet.battery_kw[kia] * 0.85 / 0.88, rel=1e-12)
    with pytest.raises(UnknownIdError, match="no vehicle of make"):
        fl.fleet_results(make="zonda")


# --------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------


def test_cli_fleet_json_lists_every_vehicle(capsys):
    status, out, _ = run(capsys, "fleet", "--json")
    assert status == 0
    rows = json.loads(out)  # allow_nan=False in the CLI: every value is finite
    assert [r["vehicle_id"] for r in rows] == cat.catalogue_ids()
    assert set(rows[0]) == set(fl.FLEET_COLUMNS)


def test_cli_fleet_csv_table_and_filters(capsys):
    status, out, _ = run(capsys, "fleet", "--csv", "--make", "porsche", "--year", "2020")
    assert status == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    assert rows and all(r["make"] == "Porsche" and r["model_year"] == "2020" for r in rows)
    assert list(rows[0]) == list(fl.FLEET_COLUMNS)
    status, out, _ = run(capsys, "fleet", "--drive", "fwd", "--year", "2013")
    assert status == 0 and "ME_net" in out and re.search(r"\d+ vehicles: \d+ with a plausible exact fit", out)
    status, out, _ = run(capsys, "fleet", "--json", "--make", "kia", "--charge-efficiency", "0.9")
    assert status == 0 and all(r["charge_efficiency"] == 0.9 for r in json.loads(out))


def test_cli_vehicles_search_and_listing(capsys):
    status, out, _ = run(capsys, "vehicles", "--json", "--search", "model x 2019")
    assert status == 0
    rows = json.loads(out)
    assert rows[0]["id"] == "tesla-model-x-lr-2019" and "epa-2019-tsl-xd219-126944-0" in [r["id"] for r in rows]
    status, out, _ = run(capsys, "vehicles", "--search", "taycan", "--limit", "2")
    assert status == 0 and len(out.strip().splitlines()) == 3  # header and two rows
    status, out, _ = run(capsys, "vehicles", "--search", "zzz")
    assert status == 0 and "no vehicle matches" in out
    status, out, _ = run(capsys, "vehicles")
    assert status == 0 and f"plus {KEPT} EPA catalogue vehicles" in out and "--search" in out
    assert [r["id"] for r in json.loads(run(capsys, "vehicles", "--json")[1])] == vehicle_ids()


def test_cli_catalogue_vehicle_works_in_other_commands(capsys):
    status, out, _ = run(capsys, "fit", "--json", "--vehicle", "epa-2019-tsl-xd219-126944-0")
    assert status == 0 and json.loads(out)["vehicle"] == "epa-2019-tsl-xd219-126944-0"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["fleet", "--year", "1999"], "model year 1999"),
        (["fleet", "--year", "abc"], "not a model year"),
        (["fleet", "--make", "zonda"], "make 'zonda'"),
        (["fleet", "--drive", "2wd"], "unknown drive"),
        (["fleet", "--json", "--csv"], "one of --json and --csv"),
        (["fleet", "--charge-efficiency", "88"], "not percent"),
        (["vehicles", "--search", ""], "--search needs"),
        (["vehicles", "--search", "tesla", "--limit", "0"], "at least 1"),
        (["vehicles", "--limit", "3"], "--limit applies to --search"),
        (["simulate", "--vehicle", "epa-2019-tsl-xd219-126944-9", "--cycle", "udds"], "unknown catalogue vehicle"),
    ],
)
def test_cli_bad_arguments_exit_2_with_one_line(capsys, argv, needle):
    status, out, err = run(capsys, *argv)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err
