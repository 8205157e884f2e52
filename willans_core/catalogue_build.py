"""Build the EPA catalogue (``epa_catalogue.csv``, ``epa_excluded.csv``) from EPA's Test Car List releases.

``python -m willans_core catalogue build [--release FILE ...] [--fueleconomy FILE ...] --out DIR``
(or ``python tools/build_catalogue.py``, the same command) reads:

* the **base**: the project's extract of the MY2011-2023 lists, ``epa_test_car_ev_configs.csv``
  (``tools/source_data/``; ``--base`` for another);
* **releases**: EPA's files as published, ``.xlsx`` or ``.csv`` (:mod:`willans_core.testcar`
  reads them), or the extract's CSV form. The shipped ones (``tools/source_data/``: the MY2023
  and MY2024 lists of 2024-05-17) come first, then each ``--release`` in order; a model year
  from a later input replaces that year from an earlier one, so a newer EPA release of a year
  supersedes the older and a new year is added;
* **fueleconomy.gov** labels (default: the two tables in ``assets/vehicles/``, MY2011-2023 and
  MY2024-2026), used only to check values (unit readings, label values in place of results,
  make names) and for the nearest-label gap;
* ``assets/vehicles/thesis_vehicles.csv``: marks the eight thesis vehicles' rows.

It writes the two files into ``--out`` and prints, against the current catalogue (the shipped
one, or ``--against``), what the build added, changed and removed, then the rule counts. The
rules are documented, with their counts, in ``assets/vehicles/CATALOGUE.md``. The output is
deterministic (sorted rows, fixed formatting): the same inputs give the same bytes.
"""

from __future__ import annotations

import argparse
import csv
import re
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from .assets import ASSETS_DIR
from .errors import ParameterError
from .testcar import Release, check_release_path, merge_releases, read_release
from .units import KG_PER_LB, WH_PER_GALLON_EQUIVALENT

REPO_ROOT = Path(__file__).resolve().parent.parent
#: Build inputs kept with the source checkout (tools/source_data/README.md); not in the wheel.
SOURCE_DATA = REPO_ROOT / "tools" / "source_data"
DEFAULT_BASE = SOURCE_DATA / "epa_test_car_ev_configs.csv"
#: EPA's own files the shipped catalogue is built from, applied over the base in this order.
DEFAULT_RELEASES = (SOURCE_DATA / "23-testcar-2024-05-17_0.xlsx", SOURCE_DATA / "24-testcar-2024-05-17_0.xlsx")
VEHICLES = ASSETS_DIR / "vehicles"
DEFAULT_FUELECONOMY = (
    VEHICLES / "fueleconomy_gov_ev_vehicles.csv",
    VEHICLES / "fueleconomy_gov_ev_vehicles_2024_2026.csv",
)
CATALOGUE_NAME = "epa_catalogue.csv"
#: Written beside the catalogue: one row per excluded test, so search can say why a vehicle is not there.
EXCLUDED_NAME = "epa_excluded.csv"
EXCLUDED_COLUMNS = ("vehicle_id", "make", "model", "model_years", "aliases", "rule", "detail", "epa_name")
THESIS_FILE = VEHICLES / "thesis_vehicles.csv"

#: EPA energy content of a gallon of gasoline equivalent [kWh/gal] (docs/METHOD.md §4, Eq. 3.21: 33,700 Wh/gal).
KWH_PER_GALLON_EQUIVALENT = 33.7
#: Fuel-economy values below this are not MPGe (PROVENANCE.md §4 ``fe_suspect``).
MPGE_FLOOR = 50.0
#: A kWh/100 mi reading (or a repaired or later-listed value) is accepted when a fueleconomy.gov
#: vehicle of the same make, model and a listed model year has unadjusted City and Highway MPGe both
#: within this relative difference (CATALOGUE.md rule 10 gives the data behind the value).
CONVERSION_MATCH_TOLERANCE = 0.015
#: A kept row further than this from its own model's nearest fueleconomy.gov label is flagged
#: ``fe_far_from_label`` (CATALOGUE.md "Corrections" gives the data behind the value).
LABEL_FLAG_TOLERANCE = 0.05
#: Printed values within this of a same-model fueleconomy.gov *label* (adjusted) City and Highway while
#: at least :data:`LABEL_BELOW_RESULT` below its unadjusted results on both cycles are the label, not a
#: test result (a label is about 0.7 x the result; CATALOGUE.md rule 7 gives the data behind both values).
LABEL_VALUE_TOLERANCE = 0.08
LABEL_BELOW_RESULT = 0.15
#: Unadjusted MPGe above this is a unit or entry error (the highest verified value is ~225, 2017 Hyundai IONIQ).
MPGE_CEILING = 250.0
#: A value at or above this is a fill value, not a result: the top of the field's three digits, where
#: EPA's 999 sits (the MY2024 Lucid rows print 982.1-999), four times the highest verified value.
PLACEHOLDER_FLOOR = 900.0

RULES = (
    ("not_bev", "plug-in hybrid or range extender by the source's flags (`likely_bev` false)"),
    ("engine_in_test_group", "engine displacement in the EPA test group is not zero (a PHEV the flags missed)"),
    (
        "carryover",
        "carry-over listing: the same test (test numbers and road load, compared as numbers) in a later "
        "model-year file; its year and id become a listed year and an alias of the first listing's row",
    ),
    ("road_load_missing", "missing ETW or target A, B, C, or ETW, A or C not above zero (B may be negative)"),
    (
        "fe_missing",
        "not both a CD UDDS and a CD HWY result (a cycle blank or zero, or only other tests such as the "
        "Multi-Cycle Test)",
    ),
    ("fe_placeholder", "a fill value, not a result: fuel economy of 900 or more (EPA's 999 and just below)"),
    (
        "fe_label_values",
        "label (adjusted) MPGe printed where the unadjusted result belongs: within 8 % of the same model's "
        "fueleconomy.gov label and at least 15 % below its unadjusted results on both cycles",
    ),
    (
        "fe_mixed_units",
        "one cycle's fuel economy below 50 and the other's not: no single unit fits both "
        "(unless a dropped leading 1 is confirmed by fueleconomy.gov)",
    ),
    (
        "fe_unverified",
        "fuel economy below 50 (kWh/100 mi?) and fueleconomy.gov has no label of the same model to check the reading",
    ),
    (
        "fe_unit_unexplained",
        "fuel economy below 50 that no known conversion brings to its own model's fueleconomy.gov values "
        "(read as kWh/100 mi it is more than 1.5 % off)",
    ),
    (
        "fe_below_road_load",
        "fuel economy that leaves less energy per mile than the road load alone dissipates on the cycle "
        "(an efficiency above 100 %): the road load or the fuel economy is wrong",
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
    "make_not_a_make",
    "thesis_vehicle",
)

#: Spellings of EPA ``Represented Test Veh Make`` values (upper case) as the makers write them. A make
#: not here takes fueleconomy.gov's spelling, else its own (title case when EPA prints it in capitals).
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
    "source_release",
)


def slug(text: str) -> str:
    """Lower case, every run of other characters replaced by one hyphen."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def vehicle_id(row: dict) -> str:
    """Stable id ``epa-<file year>-<mfr code>-<Test Vehicle ID>-<config>``, e.g. ``epa-2019-tsl-xd219-126944-0``."""
    return f"epa-{row['source_file_year']}-{slug(row['mfr_code'])}-{slug(row['test_vehicle_id'])}-{row['config']}"


def compact(text: str) -> str:
    """Lower case letters and digits only: ``"Mach-E"`` -> ``"mache"``."""
    return re.sub(r"[^0-9a-z]", "", text.casefold())


class Makes:
    """What is a make, from fueleconomy.gov's EV table and the Test Car List itself (no list of bad names).

    * a **known make** is one fueleconomy.gov lists (compared letters and digits only: ``Rolls Royce``
      = ``Rolls-Royce``), or one the Test Car List prints in the make column where that passes the
      tests below;
    * a make field is **not a make** when it is a year (``2024``), holds a digit (``Polestar 2``,
      ``C40 Recharge Twin``), is one of fueleconomy.gov's model names (``Model S``), is a known make
      followed by one of that make's model names (``Tesla Model S``), or names a make under which
      fueleconomy.gov lists no model of the row while another make of the row's manufacturer code
      lists it (``BMW`` for the Rolls-Royce Spectre);
    * the make then comes, in this order, from a known make the field or the model begins with,
      from the make of the row's manufacturer code whose fueleconomy.gov models include the row's
      model, or from the code's only (else most listed) make.
    """

    def __init__(self, rows: Sequence[dict], fueleconomy: Sequence[dict]):
        self.spelling: dict[str, str] = {}
        self.fe_spelled: set[str] = set()
        self.models: dict[str, set[str]] = {}
        self.by_code: dict[str, Counter] = {}
        for fe in fueleconomy:
            key = compact(fe["make"])
            self.spelling.setdefault(key, fe["make"].strip())
            self.fe_spelled.add(key)
            self.models.setdefault(key, set()).add(compact(fe["baseModel"]))
            if fe.get("mfrCode"):
                self.by_code.setdefault(fe["mfrCode"], Counter())[key] += 1
        self.all_models = {m for ms in self.models.values() for m in ms if m}
        self.listed: dict[str, Counter] = {}
        for row in rows:
            field = row["make"].strip()
            if field and not self._shape_fault(field):
                self.listed.setdefault(row["mfr_code"], Counter())[compact(field)] += 1
                self.spelling.setdefault(compact(field), field)

    def _shape_fault(self, field: str) -> str | None:
        key = compact(field)
        if re.fullmatch(r"\d+", key):
            return "a year"
        if re.search(r"\d", field):
            return "a model name"
        for make, models in self.models.items():
            rest = key[len(make) :]
            if key.startswith(make) and rest and rest in models:
                return "a make and model"
        if any(make.startswith(key) for make in self.models):
            return None  # the start of a make's full name ("CODA" of "CODA Automotive")
        if key in self.all_models:
            return "a model name"
        return None

    def _names_model(self, make_key: str, model: str) -> bool:
        text = compact(model)
        return any(len(m) >= 2 and m in text for m in self.models.get(make_key, ()))

    def resolve(self, row: dict) -> tuple[str, str | None]:
        """(make key, fault or None) of a Test Car List row's make field."""
        field, model, code = row["make"].strip(), row["model"].strip(), row["mfr_code"]
        key = compact(field)
        fault = self._shape_fault(field)
        if fault is None and key in self.models and not self._names_model(key, f"{field} {model}"):
            owners = [m for m in self.by_code.get(code, ()) if m != key and self._names_model(m, model)]
            if len(owners) == 1 and key not in self.by_code.get(code, ()):
                return owners[0], "another brand's name"
        if fault is None:
            return key, None
        text = compact(f"{field} {model}")
        starts = sorted((m for m in {*self.models, *self.listed_keys()} if m and text.startswith(m)), key=len)
        if starts:
            return starts[-1], fault
        code_makes = sorted({*self.by_code.get(code, ()), *self.listed.get(code, ())})
        owners = [m for m in code_makes if self._names_model(m, model)]
        if len(owners) == 1:
            return owners[0], fault
        if len(code_makes) == 1:
            return code_makes[0], fault
        counts = self.listed.get(code) or self.by_code.get(code)
        if counts:
            return max(sorted(counts), key=lambda m: counts[m]), fault
        return key, fault

    def listed_keys(self) -> set[str]:
        return {m for c in self.listed.values() for m in c}

    def display(self, key: str, field: str) -> str:
        """The make as shown: :data:`MAKE_NAMES`, else fueleconomy.gov's or EPA's spelling (capitals undone)."""
        for upper, name in MAKE_NAMES.items():
            if compact(upper) == key:
                return name
        name = self.spelling.get(key, field)
        if key not in self.fe_spelled and name.isupper() and len(name) > 3:
            return name.title()  # EPA's capitals ("MULLEN"); fueleconomy.gov's spelling stays ("MINI")
        return name


def make_and_model(row: dict, makes: Makes) -> tuple[str, str, str | None]:
    """The make and model shown to users, and why the make field is not a make (None if it is); see CATALOGUE.md "Names"."""
    field, model = row["make"].strip(), row["model"].strip()
    key, fault = makes.resolve(row)
    make = makes.display(key, field)
    prefix = ""
    if fault in ("a model name", "a make and model") and not compact(model).startswith(compact(field)):
        rest = field
        if compact(field).startswith(key):
            rest = re.sub(r"^\W*", "", field[_prefix_length(field, key) :])
        prefix = rest  # "Tesla Model S" / "85D" -> "Model S 85D"; "Model S" / "S2" -> "Model S S2"
    for other in sorted(makes.by_code.get(row["mfr_code"], ()), key=len, reverse=True):
        cut = _prefix_length(model, other)
        if other != key and compact(model).startswith(other) and model[cut : cut + 1] in (" ", "-"):
            make = makes.display(other, model.split()[0])  # MINI COOPER SE filed under BMW
            key = other
            break
    if model.upper().startswith(make.upper() + " "):
        model = model[len(make) + 1 :]  # "NISSAN LEAF S" -> "LEAF S", "Lucid Air Touring" -> "Air Touring"
    if prefix:
        model = f"{prefix} {model}"
    return make, re.sub(r"\s+", " ", model).strip(), fault


def _prefix_length(text: str, key: str) -> int:
    """Characters of ``text`` that spell ``key`` (letters and digits only)."""
    n = 0
    for i, ch in enumerate(text):
        if n == len(key):
            return i
        if re.match(r"[0-9A-Za-z]", ch):
            n += 1
    return len(text)


def spellings(rows: list[dict], fueleconomy: list[dict], makes: Makes) -> dict[tuple[str, str], str]:
    """Map (make, WORD) to the most common spelling of that word that is not all capitals.

    Capitalised spellings come first, from EPA's or fueleconomy.gov's model names of that make
    (``("Chevrolet", "BOLT")`` -> ``"Bolt"``).
    """
    seen: dict[tuple[str, str], Counter] = {}
    names = [(make_and_model(r, makes)[0], r["model"]) for r in rows]
    names += [(fe["make"].strip(), fe["model"]) for fe in fueleconomy]
    for make, model in names:
        for word in re.findall(r"[A-Za-z]+", model):
            if word.upper() != word and len(word) >= 3:
                seen.setdefault((make.casefold(), word.upper()), Counter())[word] += 1
    return {key: _most_used(counts) for key, counts in seen.items()}


def _most_used(counts: Counter) -> str:
    """The most used spelling, a capitalised one first; ties go to the first in sorted order."""
    best = ""
    for word in sorted(counts):
        if not best or (word[0].isupper(), counts[word]) > (best[0].isupper(), counts[best]):
            best = word
    return best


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
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            return list(csv.DictReader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ParameterError(f"{path} cannot be read: {exc}") from None


def thesis_rows() -> dict[tuple[str, str, str], str]:
    """(file year, Test Vehicle ID, config) -> thesis vehicle id; all eight use configuration 0."""
    out = {}
    for row in read_csv(THESIS_FILE):
        year, tvid = row["epa_test_vehicle"].split(" ", 1)
        out[(year.removeprefix("MY"), tvid, "0")] = row["vehicle_id"]
    return out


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


class Labels:
    """fueleconomy.gov's rows by (make, year), for the same-model look-ups of the rules."""

    def __init__(self, fueleconomy: Sequence[dict]):
        self.rows = list(fueleconomy)
        self.by_make_year: dict[tuple[str, str], list[dict]] = {}
        for fe in self.rows:
            self.by_make_year.setdefault((fe["make"].strip().upper(), fe["year"]), []).append(fe)

    def same_model(self, row: dict, make: str, years: set[str]) -> list[dict]:
        out = []
        for year in sorted(years):
            out += [fe for fe in self.by_make_year.get((make.upper(), year), ()) if same_model(row, make, fe)]
        return out


def _nearest(candidates: list[dict], city: float, highway: float, keys: tuple[str, str]):
    best = None
    for fe in candidates:
        try:
            fe_city, fe_highway = float(fe[keys[0]]), float(fe[keys[1]])
        except ValueError:
            continue
        if fe_city <= 0 or fe_highway <= 0:
            continue
        signed = (city / fe_city - 1.0, highway / fe_highway - 1.0)
        gap = max(abs(signed[0]), abs(signed[1]))
        if best is None or gap < best[0]:
            best = (gap, signed, fe)
    return best


def label_match(row: dict, make: str, years: set[str], city: float, highway: float, labels: Labels):
    """(worst relative gap, signed gaps (city, highway), fueleconomy.gov row) of the nearest same-model label, or None.

    Nearest over fueleconomy.gov vehicles of the same make and model (:func:`same_model`) in any
    of ``years``, by their unadjusted City and Highway; the gap is the larger relative difference.
    """
    return _nearest(labels.same_model(row, make, years), city, highway, ("ucity_unadj_mpge", "uhighway_unadj_mpge"))


def printed_label_match(row: dict, make: str, years: set[str], city: float, highway: float, labels: Labels):
    """As :func:`label_match`, against fueleconomy.gov's *label* (adjusted) City and Highway MPGe."""
    return _nearest(labels.same_model(row, make, years), city, highway, ("city_label_mpge", "highway_label_mpge"))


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
    out: list = []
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


def _fe_name(fe: dict) -> str:
    return f"{fe['fueleconomy_gov_id']} {fe['model']} ({fe['year']})"


def read_fuel_economy(row: dict, make: str, years: set[str], labels: Labels) -> dict:
    """The fuel-economy rules on one listing: ``rule`` (None if kept), ``detail``, ``city``, ``highway``, ``flags``, ``match``."""
    udds, hwy = values(row["cd_udds_unadj_mpge"]), values(row["cd_hwy_unadj_mpge"])
    out: dict = {"rule": None, "detail": "", "city": None, "highway": None, "flags": [], "match": None}
    out.update(udds=udds, hwy=hwy)
    printed = f"CD UDDS {row['cd_udds_unadj_mpge'] or 'none'} / CD HWY {row['cd_hwy_unadj_mpge'] or 'none'}"
    if not udds or not hwy or min(udds + hwy) <= 0:
        out["rule"] = "fe_missing"
        tests = row.get("test_procedures", "")
        out["detail"] = printed + (f"; its tests: {tests.replace(';', ', ')}" if tests else "")
        return out
    if max(udds + hwy) >= PLACEHOLDER_FLOOR:
        out.update(rule="fe_placeholder", detail=f"{printed}: fill values, not results")
        return out
    city, highway = mean_energy_mpge(udds), mean_energy_mpge(hwy)
    label = printed_label_match(row, make, years, city, highway, labels)
    if label is not None and label[0] <= LABEL_VALUE_TOLERANCE:
        result = label_match(row, make, years, city, highway, labels)
        if result is not None and max(result[1]) <= -LABEL_BELOW_RESULT:
            fe = label[2]
            out["rule"] = "fe_label_values"
            out["detail"] = (
                f"{printed}: fueleconomy.gov {_fe_name(fe)} prints label {fe['city_label_mpge']} / "
                f"{fe['highway_label_mpge']} MPGe; its unadjusted results are {fe['ucity_unadj_mpge']} / "
                f"{fe['uhighway_unadj_mpge']}"
            )
            return out
    if all(v < MPGE_FLOOR for v in udds + hwy):
        # Read as kWh/100 mi; combine repeats by mean energy, then MPGe = 3370 / (kWh/100 mi).
        city = 100.0 * KWH_PER_GALLON_EQUIVALENT / (sum(udds) / len(udds))
        highway = 100.0 * KWH_PER_GALLON_EQUIVALENT / (sum(hwy) / len(hwy))
        found = label_match(row, make, years, city, highway, labels)
        if found is None:
            out.update(rule="fe_unverified", detail=f"{printed}; fueleconomy.gov lists no label of this model")
            return out
        if found[0] > CONVERSION_MATCH_TOLERANCE:
            fe = found[2]
            out["rule"] = "fe_unit_unexplained"
            out["detail"] = (
                f"{printed}; read as kWh/100 mi {fmt(city)} / {fmt(highway)} MPGe, {100 * found[0]:.1f} % from "
                f"fueleconomy.gov {_fe_name(fe)} {fe['ucity_unadj_mpge']} / {fe['uhighway_unadj_mpge']}"
            )
            return out
        out.update(city=city, highway=highway, match=found[2])
        out["flags"].append("fe_converted_from_kwh_per_100mi")
        return out
    if any(v < MPGE_FLOOR for v in udds + hwy):
        repaired = repair_dropped_digit(row, make, years, udds, hwy, labels)
        if repaired is None:
            out.update(rule="fe_mixed_units", detail=printed)
            return out
        city, highway, match = repaired
        out.update(city=city, highway=highway, match=match)
        out["flags"].append("fe_repaired_dropped_digit")
        return out
    out.update(city=city, highway=highway)
    return out


def repair_dropped_digit(row, make, years, udds, hwy, labels):
    """A single value under 50 beside MPGe on the other cycle, read with a leading 1 (38.1 -> 138.1).

    Accepted only when fueleconomy.gov's same-model label confirms both values within
    :data:`CONVERSION_MATCH_TOLERANCE`; returns (city, highway, fueleconomy.gov row) or None.
    """
    if len(udds) != 1 or len(hwy) != 1 or (udds[0] < MPGE_FLOOR) == (hwy[0] < MPGE_FLOOR):
        return None
    city, highway = (v + 100.0 if v < MPGE_FLOOR else v for v in (udds[0], hwy[0]))
    found = label_match(row, make, years, city, highway, labels)
    if found is None or found[0] > CONVERSION_MATCH_TOLERANCE:
        return None
    return city, highway, found[2]


def road_load_wh_per_mi(row: dict) -> dict[str, float]:
    """Energy the road load (A + Bv + Cv², no inertia) dissipates per mile on the UDDS and HWFET [Wh/mi].

    Over a cycle that starts and ends at rest the inertial work sums to zero, so this is what the
    battery must deliver at least, at any efficiency (docs/METHOD.md §3).
    """
    import numpy as np

    from .cycles import load_cycle
    from .units import J_PER_WH, M_PER_MI, road_load_to_si

    a, b, c = road_load_to_si(
        float(row["target_a_lbf"]), float(row["target_b_lbf_per_mph"]), float(row["target_c_lbf_per_mph2"])
    )
    out = {}
    for key, cycle_id in (("city", "udds"), ("highway", "hwfet")):
        cycle = load_cycle(cycle_id)
        v = 0.5 * (cycle.speed_mps[:-1] + cycle.speed_mps[1:])
        dt = np.diff(cycle.time_s) * cycle.step_mask
        energy_j = float(np.sum((a + b * v + c * v * v) * v * dt))
        miles = float(np.sum(v * dt)) / M_PER_MI
        out[key] = energy_j / J_PER_WH / miles
    return out


def source_release(row: dict, release: Release | None) -> str:
    """The input a row came from: EPA's file name, or the extract's own ``source`` (its last part)."""
    if release is not None and release.kind != "configs":
        return release.path.name
    source = row.get("source", "")
    return source.rsplit(":", 1)[-1] if source else (release.path.name if release else "")


def build(rows: list[dict], fueleconomy: list[dict], origins: dict[int, Release] | None = None):
    """Apply the rules to configuration rows.

    Returns the kept rows in output order, the removed count per rule, the flag counts and the
    excluded tests.
    """
    origins = origins or {}
    labels = Labels(fueleconomy)
    makes = Makes(rows, fueleconomy)
    thesis = thesis_rows()
    spelled = spellings(rows, fueleconomy, makes)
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
            excluded.append(excluded_row(row, [row], rule, "", makes, spelled))
            continue
        groups.setdefault(test_key(row), []).append(row)
    kept = []
    for listings in groups.values():
        listings.sort(key=lambda r: int(r["source_file_year"]))  # stable: file order within a year
        first, later = listings[0], listings[1:]
        removed["carryover"] += len(later)  # later listings of one test: model years and aliases of its row
        years = {r["model_year"] for r in listings}
        make, model, make_fault = make_and_model(first, makes)
        model = clean_model(make, model, spelled)
        road = [first[k] for k in ("etw_lb", "target_a_lbf", "target_b_lbf_per_mph", "target_c_lbf_per_mph2")]
        if any(v.strip() == "" for v in road) or min(float(road[0]), float(road[1]), float(road[3])) <= 0:
            removed["road_load_missing"] += 1
            excluded.append(excluded_row(first, listings, "road_load_missing", "", makes, spelled))
            continue
        reading = read_fuel_economy(first, make, years, labels)
        used = first
        base_fe = numbers((first["cd_udds_unadj_mpge"], first["cd_hwy_unadj_mpge"]))
        for other in later:
            if numbers((other["cd_udds_unadj_mpge"], other["cd_hwy_unadj_mpge"])) == base_fe:
                continue
            alt = read_fuel_economy(other, make, years, labels)
            if alt["rule"] is not None:
                continue
            alt_label = label_match(first, make, years, alt["city"], alt["highway"], labels)
            if alt_label is None or alt_label[0] > CONVERSION_MATCH_TOLERANCE:
                continue  # a later listing is used only where fueleconomy.gov confirms it
            if reading["rule"] is None:
                base_label = label_match(first, make, years, reading["city"], reading["highway"], labels)
                if base_label is not None and base_label[0] <= alt_label[0]:
                    continue
            reading, used = alt, other
            reading["flags"] = ["fe_from_later_listing", *reading["flags"]]
            break
        rule, detail = reading["rule"], reading["detail"]
        if rule is None:
            need = road_load_wh_per_mi(first)
            short = [k for k in ("city", "highway") if WH_PER_GALLON_EQUIVALENT / reading[k] < need[k]]
            if short:
                rule = "fe_below_road_load"
                detail = "; ".join(
                    f"{k} {fmt(reading[k])} MPGe = {WH_PER_GALLON_EQUIVALENT / reading[k]:.0f} Wh/mi at the wall, "
                    f"the road load alone takes {need[k]:.0f} Wh/mi"
                    for k in short
                )
        if rule is None and max(reading["city"], reading["highway"]) > MPGE_CEILING:
            rule, detail = "fe_implausibly_high", f"{fmt(reading['city'])} / {fmt(reading['highway'])} MPGe"
        if rule is None:
            city, highway = reading["city"], reading["highway"]
            mass_kg = float(first["etw_lb"]) * KG_PER_LB
            if (
                not (300 <= mass_kg <= 10_000 and 10 <= city <= 500 and 10 <= highway <= 500)
                or float(first["target_c_lbf_per_mph2"]) < 0
            ):
                rule = "out_of_model_range"
        if rule is not None:
            removed[rule] += 1
            excluded.append(excluded_row(first, listings, rule, detail, makes, spelled))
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
        label = label_match(first, make, years, city, highway, labels)
        if label is not None and label[0] > LABEL_FLAG_TOLERANCE:
            flags.append("fe_far_from_label")
        if make_fault is not None:
            flags.append("make_not_a_make")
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
                "source_release": source_release(first, origins.get(int(first["source_file_year"]))),
            }
        )
    flags_seen = +flags_seen
    ids = Counter(r["vehicle_id"] for r in kept)
    ids.update(a for r in kept for a in r["aliases"].split(";") if a)
    dupes = [k for k, n in ids.items() if n > 1]
    if dupes:
        raise ParameterError(f"catalogue build: duplicate ids {dupes[:5]}")
    kept.sort(key=lambda r: (r["make"].lower(), r["model"].lower(), int(r["model_year"]), r["vehicle_id"]))
    excluded.sort(key=lambda r: (r["make"].lower(), r["model"].lower(), r["model_years"], r["vehicle_id"]))
    return kept, removed, flags_seen, excluded


def excluded_row(first: dict, listings: list[dict], rule: str, detail: str, makes: Makes, spelled: dict) -> dict:
    """One excluded test for the search's "not in the catalogue, because ..." answer."""
    make, model, _ = make_and_model(first, makes)
    model = clean_model(make, model, spelled)
    return {
        "vehicle_id": vehicle_id(first),
        "make": make,
        "model": model,
        "model_years": ";".join(sorted({r["model_year"] for r in listings})),
        "aliases": ";".join(vehicle_id(r) for r in listings[1:]),
        "rule": rule,
        "detail": detail,
        "epa_name": f"{first['make'].strip()} {first['model'].strip()}",
    }


def render(rows: list[dict], columns=COLUMNS) -> str:
    """The CSV text of rows (fixed column order, newline line ends): what :func:`write` writes."""
    import io

    handle = io.StringIO()
    writer = csv.DictWriter(handle, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return handle.getvalue()


def write(rows: list[dict], out: Path, columns=COLUMNS) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as handle:
        handle.write(render(rows, columns))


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


#: Columns whose change a diff reports (the rest follow from them or are bookkeeping).
DIFF_COLUMNS = (
    "make",
    "model",
    "model_years",
    "drive",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "city_mpge",
    "highway_mpge",
    "flags",
)


def diff(old: Sequence[dict], new: Sequence[dict], excluded: Sequence[dict] = ()) -> dict:
    """What a build added, changed and removed against an older catalogue, by vehicle id.

    ``added`` and ``removed`` are rows; ``changed`` is ``(row, {column: (old, new)})`` over
    :data:`DIFF_COLUMNS`. A removed row carries ``why``: its rule in ``excluded`` (with the detail),
    or ``"not in the inputs"``.
    """
    old_by = {r["vehicle_id"]: r for r in old}
    new_by = {r["vehicle_id"]: r for r in new}
    why = {}
    for r in excluded:
        for vid in (r["vehicle_id"], *[a for a in r["aliases"].split(";") if a]):
            why[vid] = r["rule"] + (f" ({r['detail']})" if r.get("detail") else "")
    aliases = {a: r["vehicle_id"] for r in new for a in r["aliases"].split(";") if a}
    added = [r for vid, r in new_by.items() if vid not in old_by]
    removed = []
    for vid, r in old_by.items():
        if vid in new_by:
            continue
        reason = why.get(vid) or (
            f"now a carry-over listing of {aliases[vid]}" if vid in aliases else "not in the inputs"
        )
        removed.append({**r, "why": reason})
    changed = []
    for vid, r in new_by.items():
        if vid in old_by:
            delta = {
                c: (old_by[vid].get(c, ""), r.get(c, ""))
                for c in DIFF_COLUMNS
                if old_by[vid].get(c, "") != r.get(c, "")
            }
            if delta:
                changed.append((r, delta))
    return {"added": added, "changed": changed, "removed": removed}


def _name(row: dict) -> str:
    return f"{row['model_year']} {row['make']} {row['model']} ({row['vehicle_id']})"


def diff_text(change: dict, against: str, limit: int | None = None) -> str:
    """The printed difference: counts, then one line per added, changed and removed vehicle."""
    added, changed, removed = change["added"], change["changed"], change["removed"]
    lines = [f"against {against}: {len(added)} added, {len(changed)} changed, {len(removed)} removed"]

    def listed(rows, show):
        shown = rows if limit is None else rows[:limit]
        lines.extend(show(r) for r in shown)
        if len(shown) < len(rows):
            lines.append(f"  ... and {len(rows) - len(shown)} more")

    listed(added, lambda r: f"+ {_name(r)}: {r['city_mpge']} / {r['highway_mpge']} MPGe")
    listed(
        changed,
        lambda rc: f"~ {_name(rc[0])}: " + "; ".join(f"{c} {o!r} -> {n!r}" for c, (o, n) in rc[1].items()),
    )
    listed(removed, lambda r: f"- {_name(r)}: {r['why']}")
    return "\n".join(lines)


def load_releases(base: Path, releases: Sequence[Path]) -> tuple[list[dict], dict[int, Release], int]:
    """Read the base and the releases and merge them by model year; also return the number of source rows."""
    for path in releases:
        check_release_path(path)  # a wrong name fails before any workbook is read
    later = [read_release(p) for p in reversed(releases)][::-1]  # the user's (last) first: a bad file fails fast
    inputs = [read_release(base)]
    rows, origins = merge_releases(inputs, later)
    return rows, origins, len(rows)


def run(
    out_dir: Path,
    *,
    base: Path = DEFAULT_BASE,
    releases: Sequence[Path] = (),
    fueleconomy: Sequence[Path] = DEFAULT_FUELECONOMY,
    against: Path | None = None,
    defaults: bool = True,
    limit: int | None = None,
) -> tuple[dict, str]:
    """Build into ``out_dir``; return a summary (counts, ids added, changed and removed) and what to print.

    Raises
    ------
    ParameterError
        If an input is missing or unreadable (the message names it and what is expected).
    """
    base = Path(base)
    if not base.is_file():
        raise ParameterError(
            f"base list {base} not found: give --base with the MY2011-2023 configs extract "
            "(epa_test_car_ev_configs.csv, in tools/source_data/ of the source checkout)"
        )
    for path in fueleconomy:
        if not Path(path).is_file():
            raise ParameterError(f"fueleconomy.gov table {path} not found")
    given = {Path(p).resolve() for p in releases}
    # The shipped workbooks live in the source checkout; an installed package has only the user's releases.
    shipped = [d for d in DEFAULT_RELEASES if defaults and d.is_file() and d.resolve() not in given]
    chosen = [*shipped, *releases]
    rows, origins, total = load_releases(base, [Path(p) for p in chosen])
    labels = [r for path in fueleconomy for r in read_csv(Path(path))]
    kept, removed, flags, excluded = build(rows, labels, origins)
    against = Path(against) if against is not None else VEHICLES / CATALOGUE_NAME
    old = read_csv(against) if against.is_file() else []
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write(kept, out_dir / CATALOGUE_NAME)
    write(excluded, out_dir / EXCLUDED_NAME, EXCLUDED_COLUMNS)
    years = sorted(origins)
    sources = ", ".join(f"MY{y} {origins[y].path.name}" for y in years if origins[y].path != base)
    change = diff(old, kept, excluded)
    summary = {
        "catalogue": str(out_dir / CATALOGUE_NAME),
        "excluded": str(out_dir / EXCLUDED_NAME),
        "vehicles": len(kept),
        "excluded_tests": len(excluded),
        "model_years": [years[0], years[-1]],
        "inputs": {str(y): origins[y].path.name for y in years},
        "against": str(against),
        "added": [r["vehicle_id"] for r in change["added"]],
        "changed": {r["vehicle_id"]: {c: list(v) for c, v in d.items()} for r, d in change["changed"]},
        "removed": {r["vehicle_id"]: r["why"] for r in change["removed"]},
        "removed_by_rule": {key: removed.get(key, 0) for key, _ in RULES},
        "flags": {key: flags.get(key, 0) for key in FLAGS},
    }
    lines = [
        f"wrote {len(kept)} vehicles to {out_dir / CATALOGUE_NAME} and {len(excluded)} excluded tests to "
        f"{out_dir / EXCLUDED_NAME} (MY{years[0]}-{years[-1]}; base {base.name}"
        + (f"; {sources})" if sources else ")"),
        diff_text(change, str(against) if old else f"{against} (none yet)", limit),
        report(total, kept, removed, flags),
    ]
    return summary, "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The build's options (shared by the CLI's ``catalogue build`` and ``tools/build_catalogue.py``)."""
    parser.add_argument(
        "--release",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="an EPA Test Car List as EPA publishes it (.xlsx or .csv) or the configs extract (.csv); repeat for "
        "several; each model year replaces that year of the earlier inputs",
    )
    parser.add_argument(
        "--fueleconomy",
        type=Path,
        action="append",
        default=None,
        metavar="FILE",
        help="fueleconomy.gov EV table(s) in the assets' columns (default: both shipped tables, MY2011-2026)",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder to write the two CSV files in")
    parser.add_argument("--base", type=Path, default=DEFAULT_BASE, help="configs extract of the earlier years")
    parser.add_argument(
        "--no-default-releases",
        action="store_true",
        help="use only the base and the --release files, not the shipped MY2023/MY2024 EPA files",
    )
    parser.add_argument(
        "--against",
        type=Path,
        default=None,
        help="catalogue to print the difference against (default: the shipped one)",
    )


def run_args(args: argparse.Namespace) -> tuple[dict, str]:
    """Run the build from the CLI's parsed arguments (``catalogue build``)."""
    return run(
        args.out,
        base=args.base,
        releases=args.release,
        fueleconomy=args.fueleconomy or DEFAULT_FUELECONOMY,
        against=args.against,
        defaults=not args.no_default_releases,
    )


def register_cli(add) -> None:
    """Add ``catalogue build`` to the command line (``add`` is :func:`willans_core.cli.build_parser`'s helper)."""
    parser = add(
        "catalogue", None, "build the EPA catalogue from EPA Test Car List releases ('catalogue build --help')"
    )
    sub = parser.add_subparsers(dest="catalogue_command", metavar="build", required=True, parser_class=type(parser))
    build_parser = sub.add_parser(
        "build",
        help="read EPA's files (.xlsx or .csv), apply the catalogue's rules, write the two CSV files, print the difference",
        description=__doc__.splitlines()[0] if __doc__ else None,
    )
    add_arguments(build_parser)
    build_parser.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="print JSON instead")
    build_parser.set_defaults(func=run_args)


__all__ = [
    "DEFAULT_RELEASES",
    "RULES",
    "add_arguments",
    "build",
    "diff",
    "diff_text",
    "register_cli",
    "run",
    "run_args",
]
