"""The catalogue: every listed model year, aliases, forgiving search, the corrections, fleet classes, browsing.

Expected values come from the catalogue's own source rows (``assets/vehicles/epa_catalogue.csv``,
built from the EPA Test Car List, columns ``model_years`` and ``aliases``), from fueleconomy.gov
labels named in ``CATALOGUE.md`` and from hand-worked arithmetic stated beside each check.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from streamlit.testing.v1 import AppTest

from willans_core import catalogue as cat
from willans_core import fleet as fl
from willans_core import load_vehicle, search_vehicles
from willans_core.cli import main
from willans_core.errors import AssetError, UnknownIdError
from willans_core.search import filter_vehicles, models_by_year, search

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the Fleet page imports ui from the repository root
    sys.path.insert(0, str(ROOT))


@pytest.fixture(scope="module")
def build_module():
    from willans_core import catalogue_build

    return catalogue_build


def names(text: str) -> list[str]:
    return [v.name for v in search_vehicles(text, limit=None)]


# ---- every listed model year --------------------------------------------------------------------------------------


def test_every_listed_year_and_alias_finds_its_row(rows):
    """Each row answers to each model year EPA listed its test under, and to each carry-over id."""
    by_id = {r["vehicle_id"]: r for r in rows}
    assert sum(len(r["model_years"]) for r in rows) == 725  # CATALOGUE.md counts table
    assert sum(len(r["aliases"]) for r in rows) == 283
    for r in rows:
        assert r["model_years"] == tuple(sorted(r["model_years"])) and r["model_year"] == r["model_years"][0]
        vehicles = cat.catalogue_vehicles()
        for year in r["model_years"]:
            found = search_vehicles(f"{r['make']} {r['model']} {year}", limit=None)
            assert r["vehicle_id"] in [v.vehicle_id for v in found], (r["vehicle_id"], year)
            assert all(year in v.model_years for v in found if v.vehicle_id.startswith("epa-"))
        for alias in r["aliases"]:
            # An alias is the carry-over listing's own id, in a later year's file, and loads the row.
            assert int(alias[4:8]) in r["model_years"] and alias not in by_id
            assert load_vehicle(alias).vehicle_id == r["vehicle_id"]
            assert cat.canonical_id(alias) == r["vehicle_id"]
    assert len(vehicles) == len(rows)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # The four queries that found nothing: each is a carry-over listing of an earlier test.
        ("2023 model y", "Tesla Model Y"),
        ("2022 nissan leaf", "Nissan Leaf"),
        ("2021 chevrolet bolt", "Chevrolet Bolt EV"),
        ("2023 hyundai kona", "Hyundai Kona Electric"),
        ("2023 f-150 lightning", "Ford F-150 Lightning"),
        ("2021 leaf", "Nissan Leaf"),
    ],
)
def test_carry_over_years_are_found(text, expected):
    found = names(text)
    assert found and any(expected in n for n in found), (text, found)


def test_year_filters_match_any_listed_year_and_statistics_count_each_test_once(fleet):
    vehicles = cat.catalogue_vehicles()
    kona = [v for v in vehicles if v.vehicle_id == "epa-2019-hyx-os9f6eu03ac-0"][0]
    assert kona.model_years == (2019, 2020, 2021, 2022, 2023)
    for year in kona.model_years:
        assert kona in filter_vehicles(vehicles, year=year)
    # The CLI's --year and the fleet: each test once (ids unique), found under a carry-over year.
    f2023 = fl.fleet_results(year=2023)
    assert "epa-2019-hyx-os9f6eu03ac-0" in f2023.vehicle_ids
    assert len(set(f2023.vehicle_ids)) == len(f2023)
    assert len(fleet) == len(set(fleet.vehicle_ids)) == 442
    assert cat.catalogue_facets()["years"] == list(range(2011, 2025))


def test_fleet_cli_year_filter_uses_listed_years(capsys):
    assert main(["fleet", "--year", "2023", "--make", "hyundai", "--json"]) == 0
    import json

    rows = json.loads(capsys.readouterr().out)
    assert "epa-2019-hyx-os9f6eu03ac-0" in [r["vehicle_id"] for r in rows]  # the 2019 Kona test, listed for 2023
    assert all(2023 in r["model_years"] for r in rows)


# ---- forgiving search ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("ioniq5", "Hyundai Ioniq 5"),
        ("f150", "Ford F-150 Lightning"),
        ("etron", "Audi e-tron"),
        ("ipace", "Jaguar I-Pace"),
        ("modelx", "Tesla Model X"),
        ("ev 6", "Kia EV6"),
        ("id4", "Volkswagen ID.4"),
        ("chevy bolt", "Chevrolet Bolt"),
        ("vw id4", "Volkswagen ID.4"),
        ("porche taycan", "Porsche Taycan"),
        ("niro ev", "Kia Niro Electric"),
        ("kona ev", "Hyundai Kona Electric"),
        ("mustang mach-e 2021", "Ford Mustang Mach-E"),
        ("polestar 2", "Polestar 2"),
    ],
)
def test_forgiving_spellings(text, expected):
    found = names(text)
    assert found and any(expected in n for n in found), (text, found[:3])


def test_mustang_finds_every_mach_e_row():
    mach_e = [v for v in cat.catalogue_vehicles() if "mach-e" in v.model.casefold()]
    # 17 Mach-E rows: the MY2011-2023 extract's 13, the two PGW1 configs the 2024-05-17 MY2023 release added
    # and two MY2024 tests (PROVENANCE_2024.md §3; of the other four, three have only the Multi-Cycle Test and
    # one prints a road load no fuel economy can meet, see CATALOGUE.md rule 11).
    assert len(mach_e) == 17
    found = search_vehicles("mustang", limit=None)
    assert all(v in found for v in mach_e)
    assert all(v.model.startswith("Mustang Mach-E") for v in mach_e)  # display name, EPA's kept in a column


def test_close_match_fallback_says_what_it_did():
    result = search("porche taycan", limit=None)
    assert result.query_used == "porsche taycan" and result.vehicles
    assert "showing results for 'porsche taycan'" in result.notes("porche taycan")[0]
    assert search("tesla", limit=None).query_used is None  # no correction when the query matches
    assert search("qqqqqq zzzzzz").vehicles == ()


@pytest.mark.parametrize(
    ("text", "rule"),
    [
        ("rivian", {"fe_unit_unexplained", "fe_missing"}),
        ("rav4 ev", {"fe_unit_unexplained"}),
        ("volt", {"not_bev"}),
        ("2014 p85d", {"fe_unit_unexplained"}),
        ("lucid 2024", {"fe_placeholder"}),
        ("silverado 2024", {"fe_label_values"}),
    ],
)
def test_excluded_vehicles_name_their_rule(text, rule):
    result = search(text, limit=None)
    assert result.excluded and {e["rule"] for e in result.excluded} == rule
    note = " ".join(result.notes(text))
    assert all(cat.EXCLUSION_RULES[r] in note for r in rule)
    if not result.vehicles:
        assert note.startswith("not in the catalogue, because ")


def test_cli_search_prints_the_excluded_rule(capsys):
    assert main(["vehicles", "--search", "rivian r1t"]) == 0
    out = capsys.readouterr().out
    # Every Rivian R1T test is excluded (PROVENANCE_2024.md §5: its values are not kWh/100 mi; MY2024 has MCT only).
    assert "no vehicle matches 'rivian r1t'" in out and "rule 10" in out and "Rivian R1T" in out
    assert "not in the catalogue, because its fuel economy is in a unit no known conversion explains" in out
    # Three MY2023 R1S tests read as kWh/100 mi match fueleconomy.gov within 1.5 % (CATALOGUE.md rule 10:
    # 28.8 / 32.5 -> 3370 / 28.8 = 117.0, 3370 / 32.5 = 103.7 MPGe against 47891's 115.6 / 104.4): listed
    # first, the excluded R1S tests after them.
    assert main(["vehicles", "--search", "rivian"]) == 0
    out = capsys.readouterr().out
    listed, _, after = out.partition("also matched, not in the catalogue: ")
    for vehicle_id in ("epa-2023-riv-r1s0054r20c-0", "epa-2023-riv-r1s0396r20-1", "epa-2023-riv-r1s0054r22ap-0"):
        assert vehicle_id in listed
    assert "no vehicle matches" not in out and "Rivian R1S" in after and "rule 10" in after


def test_display_names_are_clean_and_epa_names_kept(rows):
    for r in rows:
        assert r["epa_name"].strip()  # EPA's own make and model, kept
        name = f"{r['make']} {r['model']}"
        assert "  " not in name
        # "Polestar Polestar2 ..." is gone (a model that is only its make, "Bluecar", stays)
        assert r["model"].casefold() == r["make"].casefold() or not r["model"].casefold().startswith(
            r["make"].casefold()
        )
    models = {r["model"] for r in rows}
    assert "MINI COOPER SE HARDTOP 2 DOOR" not in models and "Cooper SE Hardtop 2 door" in models
    assert "BOLT EV" not in models and "Bolt EV" in models
    assert "2 Dual Motor" in models  # Polestar2 Dual Motor under make Polestar
    assert any(r["epa_model"] == "BOLT EV" and r["model"] == "Bolt EV" for r in rows)


# ---- corrections --------------------------------------------------------------------------------------------------


def test_leaf_duplicate_merged_by_value_not_string(rows):
    """epa-2012-nsx-klc221-0/1 repeat the 2011 LEAF tests (A printed 33.780 and 33.78): one row each, ids kept."""
    ids = {r["vehicle_id"] for r in rows}
    assert "epa-2012-nsx-klc221-0" not in ids and "epa-2012-nsx-klc221-1" not in ids
    for config in ("0", "1"):
        row = cat.catalogue_row(f"epa-2012-nsx-klc221-{config}")
        assert row["vehicle_id"] == f"epa-2011-nsx-klc221-{config}" and row["model_years"] == (2011, 2012)
        assert "listed_again_printed_differently" in row["flags"]


@pytest.mark.parametrize(
    ("vehicle_id", "alias", "printed", "label"),
    [
        # 2016 listing of the same test: 26.6 / 24 kWh/100 mi -> 3370/26.6 = 126.69, 3370/24 = 140.42 MPGe;
        # fueleconomy.gov 36009 (2015 Model S AWD - 85D): 126.4 / 140.6.
        ("epa-2015-tsl-ds315-l2s-0", "epa-2016-tsl-ds315-l2s-0", ("26.6", "24"), (126.4, 140.6)),
        # 27.8 / 25.5 -> 121.22 / 132.16; fueleconomy.gov 36008 (2015 Model S AWD - P85D): 121.1 / 132.3.
        ("epa-2015-tsl-dp315-l2s-0", "epa-2016-tsl-dp315-l2s-0", ("27.8", "25.5"), (121.1, 132.3)),
    ],
)
def test_later_listing_corrects_the_2015_model_s(vehicle_id, alias, printed, label):
    row = cat.catalogue_row(vehicle_id)
    assert "fe_from_later_listing" in row["flags"] and row["fe_listing_id"] == alias
    assert (row["cd_udds_as_printed"], row["cd_hwy_as_printed"]) == printed
    assert row["city_mpge"] == pytest.approx(3370.0 / float(printed[0]), abs=5e-4)
    assert row["highway_mpge"] == pytest.approx(3370.0 / float(printed[1]), abs=5e-4)
    for used, published in zip((row["city_mpge"], row["highway_mpge"]), label, strict=True):
        assert abs(used / published - 1) < 0.0025  # the issue: within 0.25 % of fueleconomy.gov


def test_eqs_450_plus_highway_repaired():
    # Printed UDDS 138, HWY 38.1; fueleconomy.gov 44785 (2022 EQS 450 Plus): UCity 138.0, UHighway 138.1.
    row = cat.catalogue_row("epa-2022-mbx-v297ed245r-z2290-0")
    assert row["cd_hwy_as_printed"] == "38.1" and row["highway_mpge"] == 138.1 and row["city_mpge"] == 138.0
    assert "fe_repaired_dropped_digit" in row["flags"] and row["label_fueleconomy_gov_id"] == "44785"


def test_kwh_match_requires_the_model_name(build_module):
    gv70 = {"make": "Genesis", "model": "Electrified GV70"}
    gv60 = {"make": "Genesis", "baseModel": "GV60"}
    assert not build_module.same_model(gv70, "Genesis", gv60)
    mach_e = {"make": "Ford", "model": "Mach-E GT Base"}
    assert build_module.same_model(mach_e, "Ford", {"make": "Ford", "baseModel": "Mustang Mach-E"})
    smart = {"make": "Mercedes-Benz", "model": "smart fortwo electric drive"}
    assert not build_module.same_model(
        smart, "Mercedes-Benz", {"make": "Mercedes-Benz", "baseModel": "B-Class Electric Drive"}
    )
    # Every converted row's confirming label names its own model, within the 1.5 % tolerance.
    for r in cat.load_catalogue():
        if "fe_converted_from_kwh_per_100mi" in r["flags"]:
            assert r["fueleconomy_gov_id"] and abs(float(r["label_gap_pct"])) <= 1.5


def test_rows_far_from_their_label_are_flagged_and_shown(rows, fleet):
    # The 2023 EQS 450 4MATIC prints 125.4 / 130.5 MPGe; fueleconomy.gov 46009 (2023 EQS 450 4Matic): 141.2 / 147.0,
    # so City -11.19 % and Highway -11.22 %, the larger kept.
    eqs = cat.catalogue_row("epa-2023-mbx-v297ed140f245r-z2388-0")
    assert "fe_far_from_label" in eqs["flags"] and float(eqs["label_gap_pct"]) == pytest.approx(
        100 * (130.5 / 147.0 - 1), abs=0.01
    )
    flagged = [r for r in rows if "fe_far_from_label" in r["flags"]]
    assert len(flagged) == 20  # CATALOGUE.md flag table
    assert all(abs(float(r["label_gap_pct"])) > 5.0 for r in flagged)
    assert all(abs(float(r["label_gap_pct"])) <= 5.0 for r in rows if r["label_gap_pct"] and r not in flagged)
    i = fleet.vehicle_ids.index("epa-2023-mbx-v297ed140f245r-z2388-0")
    assert "fe_far_from_label" in fleet.rows()[i]["data_flags"]
    # The 2022 Bolt EV, flagged at -30.9 % before, prints its label (129 / 109 against fueleconomy.gov 43955's
    # label 131 / 109; unadjusted 186.6 / 155.7): excluded by the label-values rule now.
    bolt = next(e for e in cat.excluded_tests() if e["vehicle_id"] == "epa-2022-gmx-1nfv5831-0")
    assert bolt["rule"] == "fe_label_values" and "131 / 109" in bolt["detail"]


def test_catalogue_md_lists_each_correction():
    doc = (ROOT / "assets" / "vehicles" / "CATALOGUE.md").read_text(encoding="utf-8")
    for text in (
        "epa-2012-nsx-klc221-0",
        "fe_from_later_listing",
        "fe_repaired_dropped_digit",
        "fe_far_from_label",
        "epa-2023-fmx-pma00006-0",
        "GV70",
        "| – | **kept** | **442** |",
    ):
        assert text in doc, text


def test_excluded_list_is_checked(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("vehicle_id,make,model,model_years,aliases,rule,epa_name\nepa-1,A,B,2020,,no_such_rule,A B\n")
    with pytest.raises(AssetError, match="unknown rule"):
        cat.excluded_tests(bad)
    with pytest.raises(AssetError, match="cannot be read"):
        cat.excluded_tests(tmp_path / "none.csv")


# ---- fleet classes ------------------------------------------------------------------------------------------------


def test_fleet_classes_windows_and_bounds(fleet):
    counts = fleet.counts()["classes"]
    assert sum(counts.values()) == len(fleet)
    assert counts["fits"] == fleet.counts()["plausible_exact"]
    cls = fleet.fit_class
    eta = np.array([v.charge_efficiency for v in fleet.vehicles])
    for i, c in enumerate(cls):
        lo, hi = fleet.eta_min[i], fleet.eta_max[i]
        if c == "fits":
            assert lo <= eta[i] <= hi
        elif c == "needs_lower_eta":
            assert hi < eta[i] and fleet.binding_bounds[i]
        elif c == "needs_higher_eta":
            assert lo > eta[i] and fleet.binding_bounds[i]
        elif c == "beyond_model":
            assert math.isnan(lo)
    assert counts["needs_lower_eta"] > 0 and counts["needs_higher_eta"] > 0 and counts["beyond_model"] > 0


def test_eta_window_is_right_at_its_ends():
    """At the window's ends a plausible exact fit exists; a little outside, the fit is not plausible and exact."""
    base = fl.fleet_results(make="volkswagen")
    i = next(i for i, c in enumerate(base.fit_class) if c == "needs_lower_eta")
    v = base.vehicles[i]
    lo, hi = base.eta_min[i], base.eta_max[i]
    inside = fl.fleet_results([v], charge_efficiency=float(0.5 * (lo + hi)))
    assert inside.exact[0] and inside.plausible[0]
    above = fl.fleet_results([v], charge_efficiency=float(min(hi + 0.01, 1.0)))
    assert not (above.exact[0] and above.plausible[0])
    assert base.eta_high_limit[i] in (
        "offset_w ≥ 0 W",
        "offset_w ≤ 1000 W",
        "accessory_w ≥ 300 W",
        "accessory_w ≤ 850 W",
    )


def test_beyond_model_vehicles_are_outside_their_ratio_band_or_need_eta_outside_the_range(fleet):
    """η scales City and Highway alike: the model's City/Highway ratio band does not depend on it."""
    ratio = fleet.city_highway_ratio
    inside_band = (ratio >= fleet.ratio_min - 1e-9) & (ratio <= fleet.ratio_max + 1e-9)
    for i, c in enumerate(fleet.fit_class):
        if c in ("fits", "needs_lower_eta", "needs_higher_eta"):
            assert inside_band[i], fleet.vehicles[i].name
    other = fl.fleet_results(charge_efficiency=0.8)
    assert np.allclose(other.ratio_min, fleet.ratio_min) and np.allclose(other.city_highway_ratio, ratio)


def test_platform_clusters(fleet):
    summary = {row["platform"]: row for row in fl.platform_summary(fleet)}
    for platform in ("VW MEB", "Toyota e-TNGA", "Volvo / Polestar", "Audi e-tron (SUV)", "Hyundai E-GMP"):
        assert summary[platform]["needs_lower_eta"] > summary[platform]["needs_higher_eta"]
        assert summary[platform]["median_eta_max"] < 0.88
    assert summary["Mercedes EQS / EQE"]["needs_higher_eta"] > summary["Mercedes EQS / EQE"]["needs_lower_eta"]
    assert summary["Mercedes EQS / EQE"]["median_eta_min"] > 0.88


def test_fleet_json_and_csv_carry_window_bound_and_class(capsys):
    import csv
    import io
    import json

    assert main(["fleet", "--make", "bugatti", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)[0]
    assert row["fit_class"] == "beyond_model" and row["eta_window"] == "none in 0.70-1.00"
    assert row["eta_window_min"] is None and row["binding_bound"]
    assert main(["fleet", "--make", "polestar", "--csv"]) == 0
    table = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert {"eta_window", "eta_window_low_limit", "eta_window_high_limit", "binding_bound", "fit_class"} <= set(
        table[0]
    )
    assert all(r["fit_class"] == "needs_lower_eta" for r in table)


# ---- browsing ------------------------------------------------------------------------------------------------------


def test_models_by_year_lists_carry_over_years_with_their_ids():
    kona = [r for r in models_by_year("hyundai") if r["model"] == "Kona Electric"]
    assert [r["model_year"] for r in kona] == [2019, 2020, 2021, 2022, 2023]
    assert kona[0]["listing"] == "tested" and kona[-1]["listing"] == "carry-over of the MY2019 test"
    assert kona[-1]["open_id"] == "epa-2023-hyx-os9f6eu03ac-0"
    assert load_vehicle(kona[-1]["open_id"]).vehicle_id == "epa-2019-hyx-os9f6eu03ac-0"
    assert models_by_year("chevy") == models_by_year("Chevrolet")
    with pytest.raises(UnknownIdError):
        models_by_year("zonda")


def _fleet_page() -> AppTest:
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=120)
    at.run()
    at.switch_page("pages/7_Fleet.py").run()
    assert not at.exception, [e.message for e in at.exception]
    return at


def test_fleet_page_classes_filters_and_no_refit_on_a_click(monkeypatch, fleet):
    import streamlit as st

    calls = []
    real = fl.fleet_results

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    st.cache_data.clear()
    monkeypatch.setattr(fl, "fleet_results", counting)
    at = _fleet_page()
    metrics = {m.label: m.value for m in at.metric}
    assert metrics["vehicles shown"] == f"{len(fleet)} of {len(fleet)}"
    for key, words in fl.FIT_CLASSES.items():
        assert metrics[words] == str(fleet.counts()["classes"][key])
    [classes] = [w for w in at.multiselect if w.key == "w_fleet_classes"]
    classes.set_value(["needs_higher_eta"]).run()
    [colour] = [w for w in at.radio if w.key == "w_fleet_color"]
    colour.set_value("make").run()
    metrics = {m.label: m.value for m in at.metric}
    n = fleet.counts()["classes"]["needs_higher_eta"]
    assert metrics["vehicles shown"] == f"{n} of {len(fleet)}"
    assert len(calls) == 1  # the filters never re-fit the catalogue
    assert not at.exception


def test_fleet_page_opens_a_carry_over_year_on_tune():
    at = _fleet_page()
    [make] = [w for w in at.selectbox if w.key == "w_fleet_browse_make"]
    make.set_value("Hyundai").run()
    [pick] = [w for w in at.selectbox if w.key == "w_fleet_browse_vehicle"]
    kona_2023 = next(i for i, o in enumerate(pick.options) if o.startswith("2023 Hyundai Kona Electric"))
    pick.set_value(kona_2023).run()
    [button] = [b for b in at.button if b.key == "w_fleet_browse_open"]
    button.click().run()
    assert not at.exception, [e.message for e in at.exception]
    assert at.session_state["wl_vehicle_id"] == "epa-2023-hyx-os9f6eu03ac-0"
    assert at.title[0].value == "Tune"


def test_vehicle_page_search_box_forgives_and_explains():
    at = AppTest.from_file(str(ROOT / "app.py"), default_timeout=120)
    at.run()
    at.switch_page("pages/1_Vehicle_and_cycle.py").run()
    [box] = [w for w in at.text_input if w.key == "w_vehicle_search"]
    box.set_value("porche taycan").run()
    assert any("showing results for 'porsche taycan'" in c.value for c in at.caption)
    box.set_value("rivian").run()
    assert any("rule 10" in c.value for c in at.caption)
    box.set_value("2023 kona").run()
    [pick] = [w for w in at.selectbox if w.key == "w_vehicle"]
    assert any(o.endswith("epa-2019-hyx-os9f6eu03ac-0") for o in pick.options)  # the 2019 test, listed for 2023
    pick.set_value("epa-2019-hyx-os9f6eu03ac-0").run()
    assert at.session_state["wl_vehicle_id"] == "epa-2019-hyx-os9f6eu03ac-0" and not at.exception
