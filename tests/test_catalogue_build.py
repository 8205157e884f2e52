"""The catalogue built from EPA's own Test Car List files (willans_core.testcar, willans_core.catalogue_build).

Sources: EPA's MY2023 and MY2024 Test Car Lists as published on 2024-05-17 (the two workbooks in
tools/source_data/, sha256 in assets/vehicles/CATALOGUE.md "Source"); the project's independent extract
of the same workbooks, tools/source_data/epa_test_car_ev_configs_2023r_2024.csv (made with openpyxl,
PROVENANCE_2024.md §2); the rules and counts in assets/vehicles/CATALOGUE.md; the faults of the new
data in PROVENANCE_2024.md §5. Every expected value below is either one of those files' cells or a count
CATALOGUE.md documents.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import pytest
from support import run_cli

from willans_core import catalogue as cat
from willans_core import catalogue_build as cb
from willans_core.search import search
from willans_core.testcar import CONFIG_COLUMNS, cell_text, read_release

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "tools" / "source_data"
BASE = SOURCE / "epa_test_car_ev_configs.csv"
XLSX_2023, XLSX_2024 = cb.DEFAULT_RELEASES
EXTRACT = SOURCE / "epa_test_car_ev_configs_2023r_2024.csv"
#: CATALOGUE.md counts table: kept rows of MY2011-2024.
KEPT = 442


@pytest.fixture(scope="module")
def releases():
    return read_release(XLSX_2023), read_release(XLSX_2024)


@pytest.fixture(scope="module")
def base():
    return read_release(BASE)


def test_cell_text_follows_nrels_conversion():
    assert [cell_text(v) for v in (32.65, 4750.0, 0.0, None, "0.0BEV", -0.27305, 1e-05)] == [
        "32.65",
        "4750",
        "0",
        "",
        "0.0BEV",
        "-0.27305",
        "1e-05",
    ]


def test_xlsx_reader_reproduces_the_independent_extract(releases):
    """Every configuration and every column equals the extract made with openpyxl (PROVENANCE_2024.md §2-3)."""
    expected = list(csv.DictReader(EXTRACT.open(encoding="utf-8", newline="")))
    got = [row for release in releases for row in release.configs]
    assert [r.years for r in releases] == [(2023,), (2024,)]
    assert len(got) == len(expected) == 436  # PROVENANCE_2024.md §3: 186 + 250 configs
    assert [r.electricity_rows for r in releases] == [430, 557]  # §3: electricity rows by year
    for mine, theirs in zip(got, expected, strict=True):
        assert {c: mine[c] for c in CONFIG_COLUMNS} == {c: theirs[c] for c in CONFIG_COLUMNS}, theirs["csv_rows"]


def test_build_from_the_two_workbooks_and_the_base_gives_the_shipped_bytes(tmp_path, capsys):
    argv = ["catalogue", "build", "--no-default-releases", "--base", str(BASE)]
    argv += ["--release", str(XLSX_2023), "--release", str(XLSX_2024), "--out", str(tmp_path)]
    status, out, err = run_cli(capsys, *argv)
    assert status == 0, err
    assert (tmp_path / cb.CATALOGUE_NAME).read_bytes() == cat.CATALOGUE_FILE.read_bytes()
    assert (tmp_path / cb.EXCLUDED_NAME).read_bytes() == cat.EXCLUDED_FILE.read_bytes()
    assert ": 0 added, 0 changed, 0 removed" in out
    assert f"| – | **kept** | **{KEPT}** |" in out


def _release_csv(path: Path, rows: list[list[str]]) -> Path:
    handle = io.StringIO()
    csv.writer(handle, lineterminator="\n").writerows(rows)
    path.write_text(handle.getvalue(), encoding="utf-8")
    return path


def test_build_from_a_modified_release_prints_the_difference(tmp_path, capsys):
    """EPA's MY2024 list as a .csv with one configuration removed, one value changed and one test added."""
    from willans_core.testcar import _sheet_rows

    table = _sheet_rows(XLSX_2024)
    header = table[0]
    col = {name: header.index(name) for name in ("Test Vehicle ID", "Test Veh Configuration #", "RND_ADJ_FE")}
    col["test"], col["proc"] = header.index("Test Number"), header.index("Test Procedure Description")

    def config(row, tvid, cfg):
        return row[col["Test Vehicle ID"]] == tvid and row[col["Test Veh Configuration #"]] == cfg

    # Removed: the EV9 Standard Range RWD (MV-U367EA140R cfg 0). Changed: the 2024 Model 3 RWD's CD UDDS
    # 199.5 -> 197.5. Added: the Model 3 RWD's two tests again under a new Test Vehicle ID.
    rows = [r for r in table[1:] if not config(r, "MV-U367EA140R", "0")]
    assert len(rows) == len(table) - 1 - 2
    model_3 = [r for r in rows if config(r, "3R124-649670", "0")]
    assert len(model_3) == 2
    for r in model_3:
        if r[col["proc"]] == "Charge Depleting UDDS":
            assert r[col["RND_ADJ_FE"]] == "199.5"
            r[col["RND_ADJ_FE"]] = "197.5"
    added = [list(r) for r in model_3]
    for r in added:
        r[col["Test Vehicle ID"]] = "TEST-NEW-1"
        r[col["test"]] += "X"
        if r[col["proc"]] == "Charge Depleting UDDS":
            r[col["RND_ADJ_FE"]] = "199.5"
    release = _release_csv(tmp_path / "24-testcar-modified.csv", [header, *rows, *added])
    status, out, err = run_cli(capsys, "catalogue", "build", "--release", str(release), "--out", str(tmp_path / "out"))
    assert status == 0, err
    lines = out.splitlines()
    assert f"against {cat.CATALOGUE_FILE}: 1 added, 1 changed, 1 removed" in lines
    assert "+ 2024 Tesla Model 3 RWD (epa-2024-tsl-test-new-1-0): 199.5 / 178 MPGe" in lines
    assert "~ 2024 Tesla Model 3 RWD (epa-2024-tsl-3r124-649670-0): city_mpge '199.5' -> '197.5'" in lines
    assert "- 2024 Kia EV9 Standard Range RWD (epa-2024-kmx-mv-u367ea140r-0): not in the inputs" in lines
    rebuilt = {r["vehicle_id"]: r for r in csv.DictReader((tmp_path / "out" / cb.CATALOGUE_NAME).open())}
    assert rebuilt["epa-2024-tsl-3r124-649670-0"]["source_release"] == "24-testcar-modified.csv"
    assert rebuilt["epa-2023-tsl-3d223-556179-0"]["source_release"] == XLSX_2023.name


def test_the_catalogue_reaches_my2024_without_placeholders_or_label_values():
    rows = list(csv.DictReader(cat.CATALOGUE_FILE.open(encoding="utf-8", newline="")))
    assert len(rows) == KEPT and sum(r["model_year"] == "2024" for r in rows) == 118  # CATALOGUE.md by year
    labels = cb.Labels([r for p in cb.DEFAULT_FUELECONOMY for r in cb.read_csv(p)])
    for r in rows:
        city, highway = float(r["city_mpge"]), float(r["highway_mpge"])
        assert max(city, highway) < cb.PLACEHOLDER_FLOOR, r["vehicle_id"]
        source = {"make": r["epa_make"], "model": r["epa_model"]}
        years = set(r["model_years"].split(";"))
        label = cb.printed_label_match(source, r["make"], years, city, highway, labels)
        result = cb.label_match(source, r["make"], years, city, highway, labels)
        is_label = label and label[0] <= cb.LABEL_VALUE_TOLERANCE and max(result[1]) <= -cb.LABEL_BELOW_RESULT
        assert not is_label, r["vehicle_id"]
        need = cb.road_load_wh_per_mi(r)
        assert 33_700 / city >= need["city"] and 33_700 / highway >= need["highway"], r["vehicle_id"]
    # PROVENANCE_2024.md §5: the Lucid placeholders and the GM label values are out, each with its rule.
    excluded = {e["vehicle_id"]: e for e in cat.excluded_tests()}
    lucid = [e for e in excluded.values() if e["make"] == "Lucid" and e["model_years"] == (2024,)]
    assert len(lucid) == 9 and {e["rule"] for e in lucid} == {"fe_placeholder"}
    assert excluded["epa-2024-gmx-rn1b4810-0"]["rule"] == "fe_label_values"  # Silverado 72 / 62 = its label
    assert "label 72 / 62" in excluded["epa-2024-gmx-rn1b4810-0"]["detail"]


def test_the_unit_rule_is_decided_row_by_row():
    """CATALOGUE.md rule 10: a reading confirmed by its own model's label stays although most of its maker's
    readings in the file fail. MY2023 Rivian R1S 20in prints 28.8 / 32.5: 3370 / 28.8 = 117.01 and
    3370 / 32.5 = 103.69 MPGe, +1.2 % / -0.7 % from fueleconomy.gov 47891's UCity / UHighway 115.6 / 104.4
    (fueleconomy_gov_ev_vehicles_2024_2026.csv), inside the 1.5 % tolerance."""
    rows = {r["vehicle_id"]: r for r in csv.DictReader(cat.CATALOGUE_FILE.open(encoding="utf-8", newline=""))}
    kept = {
        "epa-2023-riv-r1s0054r20c-0": "47891",
        "epa-2023-riv-r1s0396r20-1": "47887",
        "epa-2023-riv-r1s0054r22ap-0": "47886",
    }
    for vehicle_id, fe_id in kept.items():
        row = rows[vehicle_id]
        assert "fe_converted_from_kwh_per_100mi" in row["flags"] and row["fueleconomy_gov_id"] == fe_id
        assert abs(float(row["label_gap_pct"])) <= 100 * cb.CONVERSION_MATCH_TOLERANCE
    assert float(rows["epa-2023-riv-r1s0054r20c-0"]["city_mpge"]) == pytest.approx(117.014, abs=5e-4)
    failed = [
        e
        for e in cat.excluded_tests()
        if e["vehicle_id"].startswith("epa-2023-riv-") and e["rule"] == "fe_unit_unexplained"
    ]
    assert len(failed) == 13 > len(kept)  # 13 of the 16 checkable Rivian MY2023 readings fail on their own


def test_every_removed_my2024_config_has_a_reason(releases):
    kept = {vid for row in cat.load_catalogue() for vid in (row["vehicle_id"], *row["aliases"])}
    why = {vid: e for e in cat.excluded_tests() for vid in (e["vehicle_id"], *e["aliases"])}
    for row in releases[1].configs:
        vid = cb.vehicle_id(row)
        assert vid in kept or vid in why, vid
        if vid not in kept:
            assert why[vid]["rule"] in cat.EXCLUSION_RULES and why[vid]["reason"], vid
            assert why[vid]["detail"], vid  # the values that broke the rule


def test_every_name_and_year_epa_lists_is_findable(releases, base):
    """Search finds each (make, model, model year) EPA prints: as a vehicle, or as an excluded test with its reason."""
    from willans_core.testcar import merge_releases

    rows, _ = merge_releases([base], releases)  # MY2023 from its 2024-05-17 release, which supersedes the older
    pairs = sorted({(f"{r['make'].strip()} {r['model'].strip()}", r["model_year"]) for r in rows})
    assert len(pairs) > 700
    missing = []
    for name, year in pairs:
        found = search(f"{name} {year}", limit=1)
        if not (found.vehicles or found.excluded):
            missing.append((name, year))
    assert missing == []


def test_search_forgives_generic_words_and_keeps_the_notice_after_a_match(capsys):
    for text, expected in (
        ("kia ev9 electric", "2024 Kia EV9"),
        ("ioniq 5 bev", "Hyundai Ioniq 5"),
        ("bev equinox", "2024 Chevrolet Equinox EV"),
        ("honda prologue electric", "2024 Honda Prologue"),
        ("rolls royce spectre ev", "Rolls-Royce"),
        ("kona electric 2024", "2024 Hyundai Kona Electric"),
    ):
        found = search(text, limit=None).vehicles
        assert found and all(expected in v.name for v in found[:1]), (text, [v.name for v in found[:3]])
    assert search("ev", limit=None).vehicles  # a generic word alone still matches what holds it
    # "bmw i3 2014": the 2014 i3 BEV is listed first, the excluded 2014 i3 REX after it, as "also matched".
    status, out, _ = run_cli(capsys, "vehicles", "--search", "bmw i3 2014")
    lines = out.splitlines()
    assert status == 0 and lines[0].startswith("id ") and "2014 BMW I3 BEV" in lines[1]
    assert not any(line.startswith("not in the catalogue") for line in lines)
    assert lines[-1].startswith("also matched, not in the catalogue: 2014 BMW I3 REX, because it is a plug-in")


def test_makes_are_found_by_rule_not_by_name():
    """A year, a model name or another brand in EPA's make column (PROVENANCE_2024.md §5), on made-up names."""
    fueleconomy = [
        {"make": "Zeta", "baseModel": "Arrow", "mfrCode": "ZZX"},
        {"make": "Zeta", "baseModel": "Z9", "mfrCode": "ZZX"},
        {"make": "Omega", "baseModel": "Comet", "mfrCode": "OMX"},
        {"make": "Omega Luxe", "baseModel": "Halo", "mfrCode": "OLX"},
    ]
    rows = [
        {"make": "2031", "model": "Arrow Long Range", "mfr_code": "ZZX"},
        {"make": "Zeta Z9", "model": "Sport", "mfr_code": "ZZX"},
        {"make": "Omega", "model": "Halo Black (23in)", "mfr_code": "OLX"},
        {"make": "OMEGA", "model": "Comet", "mfr_code": "OMX"},
        {"make": "Zeta", "model": "Arrow", "mfr_code": "ZZX"},
    ]
    makes = cb.Makes(rows, fueleconomy)
    got = [cb.make_and_model(r, makes) for r in rows]
    assert got == [
        ("Zeta", "Arrow Long Range", "a year"),
        ("Zeta", "Z9 Sport", "a model name"),
        ("Omega Luxe", "Halo Black (23in)", "another brand's name"),
        ("Omega", "Comet", None),
        ("Zeta", "Arrow", None),
    ]


def _row(udds: str, hwy: str, model: str = "Arrow") -> dict:
    return {"make": "Zeta", "model": model, "cd_udds_unadj_mpge": udds, "cd_hwy_unadj_mpge": hwy}


LABELS = cb.Labels(
    [
        {
            "fueleconomy_gov_id": "1",
            "year": "2031",
            "make": "Zeta",
            "model": "Arrow AWD",
            "baseModel": "Arrow",
            "ucity_unadj_mpge": "140.0",
            "uhighway_unadj_mpge": "120.0",
            "city_label_mpge": "98",
            "highway_label_mpge": "84",
        }
    ]
)


@pytest.mark.parametrize(
    ("row", "rule"),
    [
        (_row("999", "987.5"), "fe_placeholder"),
        (_row("98", "84"), "fe_label_values"),  # the label, 30 % below the results
        (_row("98", "84", model="Bolt"), None),  # no label of the same model: kept as printed
        (_row("140.2", "119.8"), None),  # a result
        (_row("24.1", "28.1"), None),  # kWh/100 mi: 3370 / 24.1 = 139.8, 3370 / 28.1 = 119.9
        (_row("28.0", "33.0"), "fe_unit_unexplained"),  # read so, 14-15 % off the label's results
        (_row("28.0", "33.0", model="Bolt"), "fe_unverified"),
        (_row("", "120.6"), "fe_missing"),
    ],
)
def test_fuel_economy_rules_on_made_up_rows(row, rule):
    assert cb.read_fuel_economy(row, "Zeta", {"2031"}, LABELS)["rule"] == rule


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--release", "/nonexistent/24-testcar.xlsx"], "not found"),
        (["--release", str(ROOT / "README.md")], "give EPA's .xlsx or .csv"),
        (["--release", str(ROOT / "assets" / "vehicles" / "thesis_vehicles.csv")], "not an EPA Test Car List"),
        (["--base", "/nonexistent/base.csv"], "--base"),
    ],
)
def test_bad_inputs_exit_2_with_one_line(tmp_path, capsys, argv, needle):
    status, out, err = run_cli(capsys, "catalogue", "build", *argv, "--out", str(tmp_path))
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1 and needle in err, err
    assert not (tmp_path / cb.CATALOGUE_NAME).exists()


def test_catalogue_md_states_the_shipped_counts_and_checksums():
    doc = (ROOT / "assets" / "vehicles" / "CATALOGUE.md").read_text(encoding="utf-8")
    import hashlib

    for path in (XLSX_2023, XLSX_2024, BASE, *cb.DEFAULT_FUELECONOMY):
        assert hashlib.sha256(path.read_bytes()).hexdigest() in doc, path.name
    assert re.search(rf"\*\*{KEPT} battery-electric vehicles\*\*", doc)


# ---- MY2024 everywhere a vehicle appears --------------------------------------------------------------------------

MODEL_3_2024 = "epa-2024-tsl-3r124-649670-0"  # 2024 Tesla Model 3 RWD: 199.5 / 178 MPGe (EPA MY2024 list)


def test_my2024_in_the_fleet_the_label_check_and_the_cli(capsys):
    import json

    from willans_core.label_check import label_check

    status, out, _ = run_cli(capsys, "fleet", "--year", "2024", "--json")
    rows = json.loads(out)
    assert status == 0 and len(rows) == 192  # CATALOGUE.md: 192 rows listed for MY2024
    assert MODEL_3_2024 in [r["vehicle_id"] for r in rows]
    # The label check reaches MY2024 (fueleconomy_gov_ev_vehicles_2024_2026.csv): the 2024 Model 3 RWD matches
    # id 47909 "Model 3 RWD", label 140 / 125 MPGe = 0.7 x its 199.5 / 178 (139.65 / 124.6) rounded.
    checked = {r.vehicle_id: r for r in label_check()}
    assert sum(v.startswith("epa-2024-") for v in checked) >= 60
    match = checked[MODEL_3_2024]
    assert (match.fueleconomy_gov_id, match.fueleconomy_model) == ("47909", "2024 Tesla Model 3 RWD")
    assert (match.label_city_mpge, match.label_highway_mpge) == (140.0, 125.0)
    status, out, err = run_cli(capsys, "label", "--vehicle", MODEL_3_2024, "--json")
    assert status == 0, err
    measured = json.loads(out)["epa_measured_label_mpge"]
    assert measured["city"] == pytest.approx(0.7 * 199.5, abs=1e-9)
    assert measured["highway"] == pytest.approx(0.7 * 178, abs=1e-9)


@pytest.mark.parametrize("page", ["pages/8_Label_and_range.py", "pages/5_Compare.py"])
def test_pages_run_with_a_my2024_vehicle(page, tmp_path, monkeypatch):
    import sys

    from streamlit.testing.v1 import AppTest

    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    monkeypatch.setenv("WILLANS_TUNINGS_DB", str(tmp_path / "tunings.sqlite"))
    at = AppTest.from_file(str(ROOT / page), default_timeout=120)
    at.query_params["vehicle"] = MODEL_3_2024
    at.run()
    assert not at.exception and not at.error, [e.message for e in at.exception] + [e.value for e in at.error]
    text = " ".join(str(e.value) for e in [*at.markdown, *at.caption, *at.title, *at.subheader])
    if page.endswith("Compare.py"):
        assert MODEL_3_2024 in at.multiselect[0].value
    else:
        assert "fueleconomy.gov prints for 2024 Tesla Model 3" in text, text[:2000]
