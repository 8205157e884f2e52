"""Build ``assets/vehicles/epa_catalogue.csv`` from the project's EPA Test Car List extract.

Build time only: the product never runs this. Its default inputs are the byte copies in
``tools/source_data/`` (and the assets' fueleconomy.gov table), so nothing reads ``../shared``. Run from the
repository root::

    python tools/build_catalogue.py                       # defaults below
    python tools/build_catalogue.py --source PATH --fueleconomy PATH --out PATH

Inputs (see ``assets/vehicles/PROVENANCE.md`` §4, a copy of the shared data's provenance):

* ``epa_test_car_ev_configs.csv``: one row per (file year, manufacturer code, Test Vehicle ID,
  configuration, coefficient set, ETW) of the MY2011-2023 EPA Test Car Lists, electricity tests only.
* ``fueleconomy_gov_ev_vehicles.csv``: fueleconomy.gov's unadjusted City/Highway MPGe, used only to
  check the kWh/100 mi reading of fuel-economy values below 50 (rule 7).
* ``assets/vehicles/thesis_vehicles.csv`` (in this repository): marks the eight thesis vehicles' rows.

The rules, applied in this order (each row is counted under the first rule that removes it), are
documented with their counts in ``assets/vehicles/CATALOGUE.md``; the script prints the same table.
The output is deterministic (sorted rows, fixed formatting), so a rebuild gives the same bytes.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from collections import Counter
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
#: Byte copies of the shared extract (tools/source_data/README.md), so a checkout rebuilds on its own.
DEFAULT_SOURCE = REPO_ROOT / "tools" / "source_data" / "epa_test_car_ev_configs.csv"
DEFAULT_FUELECONOMY = REPO_ROOT / "assets" / "vehicles" / "fueleconomy_gov_ev_vehicles.csv"
DEFAULT_OUT = REPO_ROOT / "assets" / "vehicles" / "epa_catalogue.csv"
#: Written beside ``--out``: one row per excluded test, so search can say which rule excluded a vehicle.
EXCLUDED_NAME = "epa_excluded.csv"
EXCLUDED_COLUMNS = ("vehicle_id", "make", "model", "model_years", "aliases", "rule", "epa_name")
THESIS_FILE = REPO_ROOT / "assets" / "vehicles" / "thesis_vehicles.csv"

#: EPA energy content of a gallon of gasoline equivalent [kWh/gal] (docs/METHOD.md §4, Eq. 3.21: 33,700 Wh/gal).
KWH_PER_GALLON_EQUIVALENT = 33.7
#: Fuel-economy values below this are not MPGe (PROVENANCE.md §4 ``fe_suspect``).
MPGE_FLOOR = 50.0
#: A kWh/100 mi reading (or a repaired or later-listed value) is accepted when a fueleconomy.gov
#: vehicle of the same make, model and a listed model year has unadjusted City and Highway MPGe both
#: within this relative difference (CATALOGUE.md rule 7 gives the data behind the value).
CONVERSION_MATCH_TOLERANCE = 0.015
#: A kept row further than this from its own model's nearest fueleconomy.gov label is flagged
#: ``fe_far_from_label`` (CATALOGUE.md "Corrections" gives the data behind the value).
LABEL_FLAG_TOLERANCE = 0.05
#: Unadjusted MPGe above this is a unit or entry error (the highest verified value is ~225, 2017 Hyundai IONIQ).
MPGE_CEILING = 250.0

RULES = (
    ("not_bev", "plug-in hybrid or range extender by the source's flags (`likely_bev` false)"),
    ("engine_in_test_group", "engine displacement in the EPA test group is not zero (a PHEV the flags missed)"),
    (
        "carryover",
        "carry-over listing: the same test (test numbers and road load, compared as numbers) in a later "
        "model-year file; its year and id become a listed year and an alias of the first listing's row",
    ),
    ("road_load_missing", "missing ETW or target A, B, C, or ETW, A or C not above zero (B may be negative)"),
    ("fe_missing", "missing or zero CD UDDS or CD HWY fuel economy"),
    (
        "fe_mixed_units",
        "one cycle's fuel economy below 50 and the other's not: no single unit fits both "
        "(unless a dropped leading 1 is confirmed by fueleconomy.gov)",
    ),
    (
        "fe_unverified",
        "fuel economy below 50 (kWh/100 mi?) with no same-model fueleconomy.gov match to prove the conversion",
    ),
    ("fe_implausibly_high", "fuel economy above 250 MPGe (no EV's unadjusted value reaches it; see CATALOGUE.md)"),
    ("out_of_model_range", "outside the model's input ranges (mass 300-10,000 kg, MPGe 10-500, C >= 0)"),
)

#: Flags on kept rows, in the order CATALOGUE.md's table lists them.
FLAGS = (
    "fe_converted_from_kwh_per_100mi",
    "fe_mean_of_repeats",
    "fe_from_later_listing",
    "fe_repaired_dropped_digit",
    "listed_again_printed_differently",
    "fe_far_from_label",
    "thesis_vehicle",
)

#: EPA ``Represented Test Veh Make`` (upper case) -> the make shown to users.
MAKE_NAMES = {
    "AUDI": "Audi",
    "AZURE DYNAMICS": "Azure Dynamics",
    "BLUECAR": "Bluecar",
    "BMW": "BMW",
    "BUGATTI RIMAC": "Bugatti Rimac",
    "BYD": "BYD",
    "CADILLAC": "Cadillac",
    "CANOO": "Canoo",
    "CHEVROLET": "Chevrolet",
    "CODA": "Coda",
    "CRUISE": "Cruise",
    "FARADAY": "Faraday Future",
    "FIAT": "Fiat",
    "FISKER": "Fisker",
    "FORD": "Ford",
    "GENESIS": "Genesis",
    "HONDA": "Honda",
    "HYUNDAI": "Hyundai",
    "JAGUAR": "Jaguar",
    "KANDI": "Kandi",
    "KIA": "Kia",
    "LEXUS": "Lexus",
    "LORDSTOWN MOTORS": "Lordstown Motors",
    "MAZDA": "Mazda",
    "MERCEDES-BENZ": "Mercedes-Benz",
    "MITSUBISHI": "Mitsubishi",
    "NISSAN": "Nissan",
    "POLESTAR": "Polestar",
    "POLESTAR 2": "Polestar",
    "POLESTAR2 DUAL MOTOR": "Polestar",
    "PORSCHE": "Porsche",
    "RIMAC": "Rimac",
    "RIVIAN": "Rivian",
    "SCION": "Scion",
    "SUBARU": "Subaru",
    "TESLA": "Tesla",
    "TOYOTA": "Toyota",
    "VINFAST": "VinFast",
    "VOLKSWAGEN": "Volkswagen",
    "VOLVO": "Volvo",
}
#: Manufacturer codes whose make field holds something else (a model name or a year).
MAKE_BY_MFR_CODE = {"TSL": "Tesla", "LMU": "Lucid"}
#: EPA drive-system code -> drive shown to users (``P`` is part-time 4WD).
DRIVES = {"A": "AWD", "4": "4WD", "P": "4WD", "F": "FWD", "R": "RWD"}

COLUMNS = (
    "vehicle_id",
    "make",
    "model",
    "model_year",
    "model_years",
    "aliases",
    "drive",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "city_mpge",
    "highway_mpge",
    "flags",
    "thesis_vehicle_id",
    "epa_name",
    "epa_make",
    "epa_model",
    "mfr_code",
    "test_vehicle_id",
    "config",
    "test_group",
    "vehicle_type",
    "drive_code",
    "rated_hp",
    "cd_udds_as_printed",
    "cd_hwy_as_printed",
    "fe_listing_id",
    "udds_test_numbers",
    "hwy_test_numbers",
    "fueleconomy_gov_id",
    "label_fueleconomy_gov_id",
    "label_gap_pct",
    "source_file_year",
    "csv_rows",
)


def slug(text: str) -> str:
    """Lower case, every run of other characters replaced by one hyphen."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def vehicle_id(row: dict) -> str:
    """Stable id ``epa-<file year>-<mfr code>-<Test Vehicle ID>-<config>``, e.g. ``epa-2019-tsl-xd219-126944-0``."""
    return f"epa-{row['source_file_year']}-{slug(row['mfr_code'])}-{slug(row['test_vehicle_id'])}-{row['config']}"


def make_and_model(row: dict) -> tuple[str, str]:
    """The make and model shown to users; see CATALOGUE.md "Names"."""
    epa_make, model = row["make"].strip(), row["model"].strip()
    upper = epa_make.upper()
    prefix = ""
    if row["mfr_code"] in MAKE_BY_MFR_CODE:
        make = MAKE_BY_MFR_CODE[row["mfr_code"]]
        if upper.startswith("TESLA "):
            prefix = epa_make[len("TESLA ") :]  # "Tesla Model S" / "85D" -> "Model S 85D"
        elif upper.startswith("MODEL "):
            prefix = epa_make  # "Model S" / "S2" -> "Model S S2"
    else:
        try:
            make = MAKE_NAMES[upper]
        except KeyError:
            raise SystemExit(
                f"build_catalogue: no display name for EPA make {epa_make!r}; add it to MAKE_NAMES"
            ) from None
    if model.upper().startswith("MINI ") and make == "BMW":
        make = "MINI"
    if model.upper().startswith(make.upper() + " "):
        model = model[len(make) + 1 :]  # "NISSAN LEAF S" -> "LEAF S", "Lucid Air Touring" -> "Air Touring"
    if prefix:
        model = f"{prefix} {model}"
    return make, re.sub(r"\s+", " ", model)


def spellings(rows: list[dict], fueleconomy: list[dict]) -> dict[tuple[str, str], str]:
    """(make, WORD) -> the most common spelling of that word that is not all capitals (capitalised
    first), in EPA's or fueleconomy.gov's model names of that make (``("Chevrolet", "BOLT")`` -> ``"Bolt"``)."""
    seen: dict[tuple[str, str], Counter] = {}
    names = [(MAKE_NAMES.get(r["make"].strip().upper(), r["make"].strip()), r["model"]) for r in rows]
    names += [(fe["make"].strip(), fe["model"]) for fe in fueleconomy]
    for make, model in names:
        for word in re.findall(r"[A-Za-z]+", model):
            if word.upper() != word and len(word) >= 3:
                seen.setdefault((make.casefold(), word.upper()), Counter())[word] += 1
    return {key: max(sorted(c), key=lambda w, c=c: (w[0].isupper(), c[w])) for key, c in seen.items()}


def clean_model(make: str, model: str, spelled: dict) -> str:
    """A model name without EPA's capitals and repeats, using only spellings found in the data.

    Each all-capital word of 3 or more letters takes the spelling EPA or fueleconomy.gov uses
    elsewhere for that make (``BOLT EV`` -> ``Bolt EV``, ``I-PACE`` -> ``I-Pace``; ``ARIYA`` has
    no other spelling and stays); a model that starts with its make drops it (``Polestar2 Dual
    Motor`` -> ``2 Dual Motor``); Ford's ``Mach-E`` rows carry the name Ford sells them under,
    ``Mustang Mach-E``, as two of them print it.
    """

    def respell(match: re.Match) -> str:
        word = match.group(0)
        if word.upper() != word or len(word) < 3:
            return word
        return spelled.get((make.casefold(), word), word)

    out = re.sub(r"(?<![0-9])[A-Za-z]+(?![0-9])", respell, model)  # not 4MATIC, e-4ORCE
    if out.casefold().startswith(make.casefold()) and len(out) > len(make):
        out = out[len(make) :].lstrip(" -")
    if make == "Ford" and out.casefold().startswith("mach-e"):
        out = "Mustang " + out
    return re.sub(r"\s+", " ", out).strip()


def values(text: str) -> list[float]:
    """The ``;``-joined repeat values of a fuel-economy cell (empty list when blank)."""
    return [float(part) for part in text.split(";") if part.strip()]


def engine_displacement_l(test_group: str) -> float | None:
    """Displacement [L] from an EPA test group (characters 6-9, e.g. ``GVVXT02.0P3T`` -> 2.0), or None."""
    try:
        return float(test_group[5:9])
    except ValueError:
        return None


def fmt(value: float) -> str:
    """Fixed formatting of a derived number (3 decimals, trailing zeros dropped)."""
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return text or "0"


def mean_energy_mpge(mpge: list[float]) -> float:
    """Combine repeat tests by their mean energy per mile: the harmonic mean of the MPGe values."""
    return len(mpge) / sum(1.0 / v for v in mpge)


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def thesis_rows() -> dict[tuple[str, str, str], str]:
    """(file year, Test Vehicle ID, config) -> thesis vehicle id; all eight use configuration 0."""
    out = {}
    for row in read_csv(THESIS_FILE):
        year, tvid = row["epa_test_vehicle"].split(" ", 1)
        out[(year.removeprefix("MY"), tvid, "0")] = row["vehicle_id"]
    return out


def compact(text: str) -> str:
    """Lower case letters and digits only: ``"Mach-E"`` -> ``"mache"``."""
    return re.sub(r"[^0-9a-z]", "", text.casefold())


def same_model(row: dict, make: str, fe: dict) -> bool:
    """True when a fueleconomy.gov vehicle is the Test Car List row's make and model.

    The make must be equal; fueleconomy.gov's ``baseModel`` (``"GV60"``, ``"Model S"``,
    ``"Mustang Mach-E"``) must appear in the row's EPA make and model, letters and digits only, or,
    for a two-word base model, its second word when that has 4 or more characters (``"Mach-E"``
    for EPA's ``"Mach-E GT Base"``). So GV70 never matches GV60 (the near miss of the first build).
    """
    if fe["make"].strip().upper() != make.upper():
        return False
    text = compact(f"{row['make']} {row['model']}")
    words = fe["baseModel"].split()
    whole = compact(fe["baseModel"])
    if len(whole) >= 2 and whole in text:
        return True
    return len(words) == 2 and len(compact(words[1])) >= 4 and compact(words[1]) in text


def label_match(row: dict, make: str, years: set[str], city: float, highway: float, fueleconomy: list[dict]):
    """(worst relative gap, signed gaps (city, highway), fueleconomy.gov row) of the nearest same-model label, or None.

    Nearest over fueleconomy.gov vehicles of the same make and model (:func:`same_model`) in any
    of ``years``; the gap is the larger of the City and Highway relative differences.
    """
    best = None
    for fe in fueleconomy:
        if fe["year"] not in years or not same_model(row, make, fe):
            continue
        try:
            fe_city, fe_highway = float(fe["ucity_unadj_mpge"]), float(fe["uhighway_unadj_mpge"])
        except ValueError:
            continue
        signed = (city / fe_city - 1.0, highway / fe_highway - 1.0)
        gap = max(abs(signed[0]), abs(signed[1]))
        if best is None or gap < best[0]:
            best = (gap, signed, fe)
    return best


#: The cells a carry-over repeats (compared as numbers: one test printed ``33.780`` and ``33.78``).
PRINTED_VALUES = (
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "cd_udds_unadj_mpge",
    "cd_hwy_unadj_mpge",
)


def numbers(texts) -> tuple:
    """Cells as numbers (None for blank): carry-overs are compared by value, never by string (33.780 == 33.78)."""
    out = []
    for text in texts:
        text = text.strip()
        out.append(tuple(values(text)) if ";" in text else float(text) if text else None)
    return tuple(out)


def test_key(row: dict) -> tuple:
    """What identifies one test: test numbers and road load (as numbers); without test numbers, every value."""
    road = numbers(row[k] for k in ("etw_lb", "target_a_lbf", "target_b_lbf_per_mph", "target_c_lbf_per_mph2"))
    if row["udds_test_numbers"].strip() or row["hwy_test_numbers"].strip():
        return (
            "tests",
            row["mfr_code"],
            row["test_vehicle_id"],
            row["udds_test_numbers"],
            row["hwy_test_numbers"],
            road,
        )
    fe = numbers((row["cd_udds_unadj_mpge"], row["cd_hwy_unadj_mpge"]))
    return ("values", row["mfr_code"], row["test_vehicle_id"], row["config"], road, fe)


def read_fuel_economy(row: dict, make: str, years: set[str], fueleconomy: list[dict]) -> dict:
    """Rules 5-8 on one listing's fuel economy: ``rule`` (None if kept), ``city``, ``highway``, ``flags``, ``match``."""
    udds, hwy = values(row["cd_udds_unadj_mpge"]), values(row["cd_hwy_unadj_mpge"])
    out = {"rule": None, "city": None, "highway": None, "flags": [], "match": None, "udds": udds, "hwy": hwy}
    if not udds or not hwy or min(udds + hwy) <= 0:
        out["rule"] = "fe_missing"
        return out
    if all(v < MPGE_FLOOR for v in udds + hwy):
        # Read as kWh/100 mi; combine repeats by mean energy, then MPGe = 3370 / (kWh/100 mi).
        city = 100.0 * KWH_PER_GALLON_EQUIVALENT / (sum(udds) / len(udds))
        highway = 100.0 * KWH_PER_GALLON_EQUIVALENT / (sum(hwy) / len(hwy))
        found = label_match(row, make, years, city, highway, fueleconomy)
        if found is None or found[0] > CONVERSION_MATCH_TOLERANCE:
            out["rule"] = "fe_unverified"
            return out
        out.update(city=city, highway=highway, match=found[2])
        out["flags"].append("fe_converted_from_kwh_per_100mi")
        return out
    if any(v < MPGE_FLOOR for v in udds + hwy):
        repaired = repair_dropped_digit(row, make, years, udds, hwy, fueleconomy)
        if repaired is None:
            out["rule"] = "fe_mixed_units"
            return out
        city, highway, match = repaired
        out.update(city=city, highway=highway, match=match)
        out["flags"].append("fe_repaired_dropped_digit")
        return out
    out.update(city=mean_energy_mpge(udds), highway=mean_energy_mpge(hwy))
    return out


def repair_dropped_digit(row, make, years, udds, hwy, fueleconomy):
    """A single value under 50 beside MPGe on the other cycle, read with a leading 1 (38.1 -> 138.1).

    Accepted only when fueleconomy.gov's same-model label confirms both values within
    :data:`CONVERSION_MATCH_TOLERANCE`; returns (city, highway, fueleconomy.gov row) or None.
    """
    if len(udds) != 1 or len(hwy) != 1 or (udds[0] < MPGE_FLOOR) == (hwy[0] < MPGE_FLOOR):
        return None
    city, highway = (v + 100.0 if v < MPGE_FLOOR else v for v in (udds[0], hwy[0]))
    found = label_match(row, make, years, city, highway, fueleconomy)
    if found is None or found[0] > CONVERSION_MATCH_TOLERANCE:
        return None
    return city, highway, found[2]


def build(source: Path, fueleconomy_path: Path) -> tuple[list[dict], Counter, Counter, list[dict]]:
    """Apply the rules; return (kept rows in output order, removed count per rule, flag counts, excluded tests)."""
    rows = read_csv(source)
    fueleconomy = read_csv(fueleconomy_path)
    thesis = thesis_rows()
    spelled = spellings(rows, fueleconomy)
    removed: Counter = Counter()
    flags_seen: Counter = Counter()
    excluded = []
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        displacement = engine_displacement_l(row["test_group"])
        rule = None
        if row["likely_bev"] != "True":
            rule = "not_bev"
        elif displacement is not None and displacement > 0:
            rule = "engine_in_test_group"
        if rule is not None:
            removed[rule] += 1
            excluded.append(excluded_row(row, [row], rule))
            continue
        groups.setdefault(test_key(row), []).append(row)
    kept = []
    for listings in groups.values():
        listings.sort(key=lambda r: int(r["source_file_year"]))  # stable: file order within a year
        first, later = listings[0], listings[1:]
        removed["carryover"] += len(later)  # later listings of one test: model years and aliases of its row
        years = {r["model_year"] for r in listings}
        make, model = make_and_model(first)
        model = clean_model(make, model, spelled)
        road = [first[k] for k in ("etw_lb", "target_a_lbf", "target_b_lbf_per_mph", "target_c_lbf_per_mph2")]
        if any(v.strip() == "" for v in road) or min(float(road[0]), float(road[1]), float(road[3])) <= 0:
            removed["road_load_missing"] += 1
            excluded.append(excluded_row(first, listings, "road_load_missing"))
            continue
        reading = read_fuel_economy(first, make, years, fueleconomy)
        used = first
        base_fe = numbers((first["cd_udds_unadj_mpge"], first["cd_hwy_unadj_mpge"]))
        for other in later:
            if numbers((other["cd_udds_unadj_mpge"], other["cd_hwy_unadj_mpge"])) == base_fe:
                continue
            alt = read_fuel_economy(other, make, years, fueleconomy)
            if alt["rule"] is not None:
                continue
            alt_label = label_match(first, make, years, alt["city"], alt["highway"], fueleconomy)
            if alt_label is None or alt_label[0] > CONVERSION_MATCH_TOLERANCE:
                continue  # a later listing is used only where fueleconomy.gov confirms it
            if reading["rule"] is None:
                base_label = label_match(first, make, years, reading["city"], reading["highway"], fueleconomy)
                if base_label is not None and base_label[0] <= alt_label[0]:
                    continue
            reading, used = alt, other
            reading["flags"] = ["fe_from_later_listing", *reading["flags"]]
            break
        rule = reading["rule"]
        if rule is None and max(reading["city"], reading["highway"]) > MPGE_CEILING:
            rule = "fe_implausibly_high"
        if rule is None:
            city, highway = reading["city"], reading["highway"]
            mass_kg = float(first["etw_lb"]) * 0.45359237
            if (
                not (300 <= mass_kg <= 10_000 and 10 <= city <= 500 and 10 <= highway <= 500)
                or float(first["target_c_lbf_per_mph2"]) < 0
            ):
                rule = "out_of_model_range"
        if rule is not None:
            removed[rule] += 1
            excluded.append(excluded_row(first, listings, rule))
            continue
        flags = list(reading["flags"])
        udds, hwy = reading["udds"], reading["hwy"]
        if len(udds) > 1 or len(hwy) > 1:
            flags.append("fe_mean_of_repeats")
        if any(
            [r[k] for k in PRINTED_VALUES] != [first[k] for k in PRINTED_VALUES]
            and numbers(r[k] for k in PRINTED_VALUES) == numbers(first[k] for k in PRINTED_VALUES)
            for r in later
        ):
            flags.append("listed_again_printed_differently")  # e.g. 33.780 vs 33.78: one test, not two
        label = label_match(first, make, years, city, highway, fueleconomy)
        if label is not None and label[0] > LABEL_FLAG_TOLERANCE:
            flags.append("fe_far_from_label")
        thesis_id = thesis.get((first["source_file_year"], first["test_vehicle_id"], first["config"]), "")
        if thesis_id:
            flags.append("thesis_vehicle")
        flags_seen.update(flags)
        derived = len(udds) > 1 or len(hwy) > 1 or reading["match"] is not None
        worst = "" if label is None else fmt(100.0 * max(label[1], key=abs))
        kept.append(
            {
                "vehicle_id": vehicle_id(first),
                "make": make,
                "model": model,
                "model_year": first["model_year"],
                "model_years": ";".join(sorted(years)),
                "aliases": ";".join(vehicle_id(r) for r in later),
                "drive": DRIVES[first["drive_code"]],
                "etw_lb": first["etw_lb"],
                "target_a_lbf": first["target_a_lbf"],
                "target_b_lbf_per_mph": first["target_b_lbf_per_mph"],
                "target_c_lbf_per_mph2": first["target_c_lbf_per_mph2"],
                "city_mpge": fmt(city) if derived else used["cd_udds_unadj_mpge"],
                "highway_mpge": fmt(highway) if derived else used["cd_hwy_unadj_mpge"],
                "flags": ";".join(flags),
                "thesis_vehicle_id": thesis_id,
                "epa_name": f"{first['make'].strip()} {first['model'].strip()}",
                "epa_make": first["make"],
                "epa_model": first["model"],
                "mfr_code": first["mfr_code"],
                "test_vehicle_id": first["test_vehicle_id"],
                "config": first["config"],
                "test_group": first["test_group"],
                "vehicle_type": first["vehicle_type"],
                "drive_code": first["drive_code"],
                "rated_hp": first["rated_hp"],
                "cd_udds_as_printed": used["cd_udds_unadj_mpge"],
                "cd_hwy_as_printed": used["cd_hwy_unadj_mpge"],
                "fe_listing_id": vehicle_id(used),
                "udds_test_numbers": first["udds_test_numbers"],
                "hwy_test_numbers": first["hwy_test_numbers"],
                "fueleconomy_gov_id": reading["match"]["fueleconomy_gov_id"] if reading["match"] else "",
                "label_fueleconomy_gov_id": label[2]["fueleconomy_gov_id"] if label else "",
                "label_gap_pct": worst,
                "source_file_year": first["source_file_year"],
                "csv_rows": first["csv_rows"],
            }
        )
    ids = Counter(r["vehicle_id"] for r in kept)
    ids.update(a for r in kept for a in r["aliases"].split(";") if a)
    dupes = [k for k, n in ids.items() if n > 1]
    if dupes:
        raise SystemExit(f"build_catalogue: duplicate ids {dupes[:5]}")
    kept.sort(key=lambda r: (r["make"].lower(), r["model"].lower(), int(r["model_year"]), r["vehicle_id"]))
    excluded.sort(key=lambda r: (r["make"].lower(), r["model"].lower(), r["model_years"], r["vehicle_id"]))
    return kept, removed, flags_seen, excluded


def excluded_row(first: dict, listings: list[dict], rule: str) -> dict:
    """One excluded test for the search's "excluded by rule" answer."""
    try:
        make, model = make_and_model(first)
    except SystemExit:
        make, model = first["make"].strip(), first["model"].strip()
    return {
        "vehicle_id": vehicle_id(first),
        "make": make,
        "model": model,
        "model_years": ";".join(sorted({r["model_year"] for r in listings})),
        "aliases": ";".join(vehicle_id(r) for r in listings[1:]),
        "rule": rule,
        "epa_name": f"{first['make'].strip()} {first['model'].strip()}",
    }


def write(rows: list[dict], out: Path, columns=COLUMNS) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def report(total: int, kept: list[dict], removed: Counter, flags: Counter) -> str:
    """The counts table of CATALOGUE.md."""
    lines = ["| # | rule | rows removed |", "|---|---|---|", f"| – | source rows | {total} |"]
    for i, (key, text) in enumerate(RULES, start=1):
        lines.append(f"| {i} | `{key}`: {text} | {removed.get(key, 0)} |")
    lines.append(f"| – | **kept** | **{len(kept)}** |")
    years = sum(len(r["model_years"].split(";")) for r in kept)
    lines.append(f"| – | listed model years of the kept rows (one row per test) | {years} |")
    lines.append(
        f"| – | alias ids (carry-over listings of kept rows) | {sum(bool(a) for r in kept for a in r['aliases'].split(';'))} |"
    )
    lines.append("")
    lines.append("| flag on kept rows | rows |")
    lines.append("|---|---|")
    for key in FLAGS:
        lines.append(f"| `{key}` | {flags.get(key, 0)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=DEFAULT_SOURCE, help="epa_test_car_ev_configs.csv")
    parser.add_argument(
        "--fueleconomy",
        type=Path,
        default=None,
        help="fueleconomy_gov_ev_vehicles.csv (default: beside --source, else the assets copy)",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="catalogue CSV to write")
    args = parser.parse_args(argv)
    beside = args.source.with_name(DEFAULT_FUELECONOMY.name)
    fueleconomy = args.fueleconomy or (beside if beside.is_file() else DEFAULT_FUELECONOMY)
    for path in (args.source, fueleconomy):
        if not path.is_file():
            print(f"build_catalogue: {path} not found", file=sys.stderr)
            return 2
    total = len(read_csv(args.source))
    kept, removed, flags, excluded = build(args.source, fueleconomy)
    write(kept, args.out)
    write(excluded, args.out.with_name(EXCLUDED_NAME), EXCLUDED_COLUMNS)
    print(f"wrote {len(kept)} vehicles to {args.out} and {len(excluded)} excluded tests to {EXCLUDED_NAME}")
    print(report(total, kept, removed, flags))
    return 0


if __name__ == "__main__":
    sys.exit(main())
