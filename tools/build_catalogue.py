"""Build ``assets/vehicles/epa_catalogue.csv`` from the project's EPA Test Car List extract.

Build time only: the product never runs this and never reads ``../shared``. Run from the
repository root::

    python tools/build_catalogue.py                       # defaults below
    python tools/build_catalogue.py --source PATH --fueleconomy PATH --out PATH

Inputs (see ``../shared/data/vehicles/PROVENANCE.md`` §4):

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
SHARED_VEHICLES = REPO_ROOT.parent / "shared" / "data" / "vehicles"
DEFAULT_SOURCE = SHARED_VEHICLES / "epa_test_car_ev_configs.csv"
DEFAULT_FUELECONOMY = SHARED_VEHICLES / "fueleconomy_gov_ev_vehicles.csv"
DEFAULT_OUT = REPO_ROOT / "assets" / "vehicles" / "epa_catalogue.csv"
THESIS_FILE = REPO_ROOT / "assets" / "vehicles" / "thesis_vehicles.csv"

#: EPA energy content of a gallon of gasoline equivalent [kWh/gal] (docs/METHOD.md §4, Eq. 3.21: 33,700 Wh/gal).
KWH_PER_GALLON_EQUIVALENT = 33.7
#: Fuel-economy values below this are not MPGe (PROVENANCE.md §4 ``fe_suspect``).
MPGE_FLOOR = 50.0
#: A kWh/100 mi reading is accepted when a fueleconomy.gov vehicle of the same model year and make
#: has unadjusted City and Highway MPGe both within this relative difference of the converted values.
#: The Test Car List prints these values to 0.1 kWh/100 mi, i.e. to 0.2-0.7 % at 15-50 kWh/100 mi.
CONVERSION_MATCH_TOLERANCE = 0.01
#: Unadjusted MPGe above this is a unit or entry error (the highest verified value is ~225, 2017 Hyundai IONIQ).
MPGE_CEILING = 250.0

RULES = (
    ("not_bev", "plug-in hybrid or range extender by the source's flags (`likely_bev` false)"),
    ("engine_in_test_group", "engine displacement in the EPA test group is not zero (a PHEV the flags missed)"),
    ("carryover", "carry-over listing: the same test repeated in a later model-year file (first listing kept)"),
    ("road_load_missing", "missing ETW or target A, B, C, or ETW, A or C not above zero (B may be negative)"),
    ("fe_missing", "missing or zero CD UDDS or CD HWY fuel economy"),
    ("fe_mixed_units", "one cycle's fuel economy below 50 and the other's not: no single unit fits both"),
    ("fe_unverified", "fuel economy below 50 (kWh/100 mi?) with no fueleconomy.gov match to prove the conversion"),
    ("fe_implausibly_high", "fuel economy above 250 MPGe (no EV's unadjusted value reaches it; see CATALOGUE.md)"),
    ("out_of_model_range", "outside the model's input ranges (mass 300-10,000 kg, MPGe 10-500, C >= 0)"),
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
    "drive",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "city_mpge",
    "highway_mpge",
    "flags",
    "thesis_vehicle_id",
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
    "udds_test_numbers",
    "hwy_test_numbers",
    "fueleconomy_gov_id",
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


def conversion_match(row: dict, make: str, city: float, highway: float, fueleconomy: list[dict]) -> dict | None:
    """The fueleconomy.gov vehicle that confirms a kWh/100 mi reading, or None (rule 7)."""
    best = None
    for fe in fueleconomy:
        if fe["year"] != row["model_year"] or fe["make"].strip().upper() != make.upper():
            continue
        try:
            fe_city, fe_highway = float(fe["ucity_unadj_mpge"]), float(fe["uhighway_unadj_mpge"])
        except ValueError:
            continue
        gap = max(abs(city / fe_city - 1.0), abs(highway / fe_highway - 1.0))
        if gap <= CONVERSION_MATCH_TOLERANCE and (best is None or gap < best[0]):
            best = (gap, fe)
    return None if best is None else best[1]


def thesis_rows() -> dict[tuple[str, str, str], str]:
    """(file year, Test Vehicle ID, config) -> thesis vehicle id; all eight use configuration 0."""
    out = {}
    for row in read_csv(THESIS_FILE):
        year, tvid = row["epa_test_vehicle"].split(" ", 1)
        out[(year.removeprefix("MY"), tvid, "0")] = row["vehicle_id"]
    return out


def build(source: Path, fueleconomy_path: Path) -> tuple[list[dict], Counter, Counter]:
    """Apply the rules; return (kept rows in output order, removed count per rule, flag counts)."""
    rows = read_csv(source)
    fueleconomy = read_csv(fueleconomy_path)
    thesis = thesis_rows()
    removed: Counter = Counter()
    flags_seen: Counter = Counter()
    kept = []
    for row in rows:
        rule = None
        flags = []
        displacement = engine_displacement_l(row["test_group"])
        road = [row[k] for k in ("etw_lb", "target_a_lbf", "target_b_lbf_per_mph", "target_c_lbf_per_mph2")]
        udds, hwy = values(row["cd_udds_unadj_mpge"]), values(row["cd_hwy_unadj_mpge"])
        city = highway = None
        match = None
        if row["likely_bev"] != "True":
            rule = "not_bev"
        elif displacement is not None and displacement > 0:
            rule = "engine_in_test_group"
        elif row["is_carryover_listing"] == "True":
            rule = "carryover"
        else:
            make, model = make_and_model(row)
        if rule is not None:
            pass
        elif any(v.strip() == "" for v in road) or min(float(road[0]), float(road[1]), float(road[3])) <= 0:
            rule = "road_load_missing"
        elif not udds or not hwy or min(udds + hwy) <= 0:
            rule = "fe_missing"
        elif all(v < MPGE_FLOOR for v in udds + hwy):
            # Read as kWh/100 mi; combine repeats by mean energy, then MPGe = 3370 / (kWh/100 mi).
            city = 100.0 * KWH_PER_GALLON_EQUIVALENT / (sum(udds) / len(udds))
            highway = 100.0 * KWH_PER_GALLON_EQUIVALENT / (sum(hwy) / len(hwy))
            match = conversion_match(row, make, city, highway, fueleconomy)
            if match is None:
                rule = "fe_unverified"
            else:
                flags.append("fe_converted_from_kwh_per_100mi")
        elif any(v < MPGE_FLOOR for v in udds + hwy):
            rule = "fe_mixed_units"
        else:
            city, highway = mean_energy_mpge(udds), mean_energy_mpge(hwy)
        if rule is None and max(city, highway) > MPGE_CEILING:
            rule = "fe_implausibly_high"
        if rule is None:
            mass_kg = float(row["etw_lb"]) * 0.45359237
            if (
                not (300 <= mass_kg <= 10_000 and 10 <= city <= 500 and 10 <= highway <= 500)
                or float(row["target_c_lbf_per_mph2"]) < 0
            ):
                rule = "out_of_model_range"
        if rule is not None:
            removed[rule] += 1
            continue
        if len(udds) > 1 or len(hwy) > 1:
            flags.append("fe_mean_of_repeats")
        thesis_id = thesis.get((row["source_file_year"], row["test_vehicle_id"], row["config"]), "")
        if thesis_id:
            flags.append("thesis_vehicle")
        flags_seen.update(flags)
        kept.append(
            {
                "vehicle_id": vehicle_id(row),
                "make": make,
                "model": model,
                "model_year": row["model_year"],
                "drive": DRIVES[row["drive_code"]],
                "etw_lb": row["etw_lb"],
                "target_a_lbf": row["target_a_lbf"],
                "target_b_lbf_per_mph": row["target_b_lbf_per_mph"],
                "target_c_lbf_per_mph2": row["target_c_lbf_per_mph2"],
                "city_mpge": fmt(city) if len(udds) > 1 or match else row["cd_udds_unadj_mpge"],
                "highway_mpge": fmt(highway) if len(hwy) > 1 or match else row["cd_hwy_unadj_mpge"],
                "flags": ";".join(flags),
                "thesis_vehicle_id": thesis_id,
                "epa_make": row["make"],
                "epa_model": row["model"],
                "mfr_code": row["mfr_code"],
                "test_vehicle_id": row["test_vehicle_id"],
                "config": row["config"],
                "test_group": row["test_group"],
                "vehicle_type": row["vehicle_type"],
                "drive_code": row["drive_code"],
                "rated_hp": row["rated_hp"],
                "cd_udds_as_printed": row["cd_udds_unadj_mpge"],
                "cd_hwy_as_printed": row["cd_hwy_unadj_mpge"],
                "udds_test_numbers": row["udds_test_numbers"],
                "hwy_test_numbers": row["hwy_test_numbers"],
                "fueleconomy_gov_id": match["fueleconomy_gov_id"] if match else "",
                "source_file_year": row["source_file_year"],
                "csv_rows": row["csv_rows"],
            }
        )
    ids = Counter(r["vehicle_id"] for r in kept)
    dupes = [k for k, n in ids.items() if n > 1]
    if dupes:
        raise SystemExit(f"build_catalogue: duplicate ids {dupes[:5]}")
    kept.sort(key=lambda r: (r["make"].lower(), r["model"].lower(), int(r["model_year"]), r["vehicle_id"]))
    return kept, removed, flags_seen


def write(rows: list[dict], out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def report(total: int, kept: list[dict], removed: Counter, flags: Counter) -> str:
    """The counts table of CATALOGUE.md."""
    lines = ["| # | rule | rows removed |", "|---|---|---|", f"| – | source rows | {total} |"]
    for i, (key, text) in enumerate(RULES, start=1):
        lines.append(f"| {i} | `{key}`: {text} | {removed.get(key, 0)} |")
    lines.append(f"| – | **kept** | **{len(kept)}** |")
    lines.append("")
    lines.append("| flag on kept rows | rows |")
    lines.append("|---|---|")
    for key in ("fe_converted_from_kwh_per_100mi", "fe_mean_of_repeats", "thesis_vehicle"):
        lines.append(f"| `{key}` | {flags.get(key, 0)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=DEFAULT_SOURCE, help="epa_test_car_ev_configs.csv")
    parser.add_argument(
        "--fueleconomy", type=Path, default=None, help="fueleconomy_gov_ev_vehicles.csv (default: beside --source)"
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="catalogue CSV to write")
    args = parser.parse_args(argv)
    fueleconomy = args.fueleconomy or args.source.with_name(DEFAULT_FUELECONOMY.name)
    for path in (args.source, fueleconomy):
        if not path.is_file():
            print(f"build_catalogue: {path} not found", file=sys.stderr)
            return 2
    total = len(read_csv(args.source))
    kept, removed, flags = build(args.source, fueleconomy)
    write(kept, args.out)
    print(f"wrote {len(kept)} vehicles to {args.out}")
    print(report(total, kept, removed, flags))
    return 0


if __name__ == "__main__":
    sys.exit(main())
