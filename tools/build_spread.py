"""Build the EPA test-to-test spread tables from repeated Charge Depleting UDDS and HWFET tests.

Build time only: the product never runs this. Run from the
repository root::

    python tools/build_spread.py                         # defaults below
    python tools/build_spread.py --source PATH --out-dir PATH

Input: ``tools/source_data/epa_test_car_ev_rows.csv``, a byte copy of the project's reference data
(``assets/vehicles/PROVENANCE.md`` §4): one row per electricity test of the MY2011-2023 EPA Test Car Lists.

Outputs (in ``assets/vehicles``, documented in ``assets/README.md`` and ``docs/METHOD.md``
"Uncertainty"):

* ``epa_repeat_groups.csv``: every group of two or more tests of one vehicle set-up on one cycle,
  with the test numbers, the values as printed, the group's CV and range, and why it is excluded
  (if it is);
* ``epa_repeat_spread.csv``: per scope (all model years; MY2022 alone) and cycle, the number of
  groups, tests, test vehicles and degrees of freedom, the median and the pooled CV, the largest
  range, and the City-Highway correlation of the repeat differences.

Rules, in order:

1. Tests: ``Charge Depleting UDDS`` (City) and ``Charge Depleting Highway`` (HWFET) rows of
   battery-electric vehicles (``likely_bev``) with a fuel-economy value above zero.
2. One test is one ``(manufacturer code, test number, cycle)``: the same test listed again (a
   carry-over listing in a later file, or under a second configuration) counts once.
3. A group is the tests of one set-up: manufacturer code, Test Vehicle ID, ETW and target A, B, C,
   on one cycle. Groups of two or more tests are repeats.
4. A group whose range exceeds :data:`GROSS_RANGE_PCT` of its mean is a recording or unit error,
   not test-to-test spread, and is excluded (counted in the output).
5. Values are read as energy per mile: ``1/value`` for MPGe, ``value`` for the kWh/100 mi readings
   (below 50, PROVENANCE.md §4 ``fe_suspect``). A CV is the same either way to first order, the
   log spread exactly; only the sign of a difference, which the correlation uses, depends on it.
6. CV of a group: sample standard deviation over the mean. The pooled CV is the repeatability
   standard deviation of ISO 5725-2 on the log scale: ``sqrt(Σ_g Σ_i (ln x_gi - mean_g)² /
   Σ_g (n_g - 1))``. It is the spread of one test; the method uses it (the median CV of pairs
   understates a single test's standard deviation: for two tests its expectation is about
   0.67 σ).
7. City-Highway correlation: over the test vehicles with exactly two kept tests on each cycle, the
   Pearson correlation of the log-energy differences (later minus earlier test number).

The output is deterministic (sorted rows, fixed formatting), so a rebuild gives the same bytes.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SOURCE = REPO_ROOT / "tools" / "source_data" / "epa_test_car_ev_rows.csv"  # tools/source_data/README.md
DEFAULT_OUT_DIR = REPO_ROOT / "assets" / "vehicles"
GROUPS_FILE = "epa_repeat_groups.csv"
SPREAD_FILE = "epa_repeat_spread.csv"

#: EPA test procedure -> cycle id of the model.
CYCLES = {"Charge Depleting UDDS": "udds", "Charge Depleting Highway": "hwfet"}
#: A repeat group spanning more than this share of its mean [%] is a recording error (rule 4).
#: The largest range kept is about 6 %; the only group above (a 2013 Coda, 110 vs 268 MPGe
#: City and 97 vs 236 Highway, the same factor 2.43 on both) is not a test-to-test spread.
GROSS_RANGE_PCT = 20.0
#: Values below this are kWh/100 mi readings, not MPGe (PROVENANCE.md §4 ``fe_suspect``).
MPGE_FLOOR = 50.0
#: Scopes of the summary: name -> model years (None: all).
SCOPES = {"all": None, "my2022": {2022}}

GROUP_COLUMNS = (
    "mfr_code",
    "test_vehicle_id",
    "etw_lb",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "cycle",
    "model_years",
    "n_tests",
    "test_numbers",
    "values_as_printed",
    "unit",
    "cv_pct",
    "range_pct",
    "excluded",
)
SPREAD_COLUMNS = (
    "scope",
    "cycle",
    "groups",
    "tests",
    "test_vehicles",
    "dof",
    "median_cv_pct",
    "pooled_cv_pct",
    "max_range_pct",
    "excluded_groups",
    "city_highway_pairs",
    "city_highway_correlation",
)


def read_tests(source: Path) -> list[dict]:
    """Rules 1 and 2: the City and Highway tests of battery-electric vehicles, each test once."""
    with open(source, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    seen, tests = set(), []
    for row in rows:
        cycle = CYCLES.get(row["test_proc"])
        if cycle is None or row["likely_bev"] != "True" or not row["rnd_adj_fe"].strip():
            continue
        value = float(row["rnd_adj_fe"])
        if not value > 0:
            continue
        key = (row["mfr_code"], row["test_number"], cycle)
        if key in seen:
            continue
        seen.add(key)
        tests.append({**row, "cycle": cycle, "value": value})
    return tests


def _setup(row: dict) -> tuple:
    return (
        row["mfr_code"],
        row["test_vehicle_id"],
        row["etw_lb"],
        row["target_a_lbf"],
        row["target_b_lbf_per_mph"],
        row["target_c_lbf_per_mph2"],
    )


def log_energy(value: float) -> float:
    """Rule 5: log energy per mile from a value as printed (MPGe, or kWh/100 mi below 50)."""
    return math.log(value) if value < MPGE_FLOOR else -math.log(value)


def build_groups(tests: list[dict]) -> list[dict]:
    """Rules 3 and 4: repeat groups (two or more tests), each with its CV, range and exclusion."""
    by_group: dict[tuple, list[dict]] = {}
    for t in tests:
        by_group.setdefault((*_setup(t), t["cycle"]), []).append(t)
    groups = []
    for key, members in sorted(by_group.items()):
        if len(members) < 2:
            continue
        members = sorted(members, key=lambda t: t["test_number"])
        values = [t["value"] for t in members]
        mean = statistics.fmean(values)
        range_pct = (max(values) - min(values)) / mean * 100.0
        units = {"kWh/100 mi" if v < MPGE_FLOOR else "MPGe" for v in values}
        excluded = ""
        if range_pct > GROSS_RANGE_PCT:
            excluded = f"range {range_pct:.0f} % > {GROSS_RANGE_PCT:g} %: recording error"
        groups.append(
            {
                "key": key,
                "setup": key[:-1],
                "mfr_code": key[0],
                "test_vehicle_id": key[1],
                "etw_lb": key[2],
                "target_a_lbf": key[3],
                "target_b_lbf_per_mph": key[4],
                "target_c_lbf_per_mph2": key[5],
                "cycle": key[6],
                "model_years": sorted({int(t["model_year"]) for t in members}),
                "n_tests": len(members),
                "test_numbers": [t["test_number"] for t in members],
                "values": values,
                "values_as_printed": [t["rnd_adj_fe"] for t in members],
                "unit": "/".join(sorted(units)),
                "cv_pct": statistics.stdev(values) / mean * 100.0,
                "range_pct": range_pct,
                "excluded": excluded,
            }
        )
    return groups


def summarise(groups: list[dict], model_years: set[int] | None) -> dict[str, dict]:
    """Rules 6 and 7 over the kept groups of a scope: per cycle, the counts and the spread."""
    kept = [g for g in groups if not g["excluded"] and (model_years is None or set(g["model_years"]) <= model_years)]
    dropped = [g for g in groups if g["excluded"] and (model_years is None or set(g["model_years"]) <= model_years)]
    out = {}
    for cycle in CYCLES.values():
        sub = [g for g in kept if g["cycle"] == cycle]
        ss = 0.0
        dof = 0
        for g in sub:
            logs = [log_energy(v) for v in g["values"]]
            m = statistics.fmean(logs)
            ss += sum((x - m) ** 2 for x in logs)
            dof += len(logs) - 1
        out[cycle] = {
            "groups": len(sub),
            "tests": sum(g["n_tests"] for g in sub),
            "test_vehicles": len({(g["mfr_code"], g["test_vehicle_id"]) for g in sub}),
            "dof": dof,
            "median_cv_pct": statistics.median(g["cv_pct"] for g in sub) if sub else math.nan,
            "pooled_cv_pct": 100.0 * math.sqrt(ss / dof) if dof else math.nan,
            "max_range_pct": max((g["range_pct"] for g in sub), default=math.nan),
            "excluded_groups": sum(1 for g in dropped if g["cycle"] == cycle),
        }
    # Rule 7: pairs of differences, City and Highway, of the same set-up.
    by_setup: dict[tuple, dict] = {}
    for g in kept:
        by_setup.setdefault(g["setup"], {})[g["cycle"]] = g
    diffs = []
    for both in by_setup.values():
        if all(c in both and both[c]["n_tests"] == 2 for c in CYCLES.values()):
            diffs.append(
                tuple(log_energy(both[c]["values"][1]) - log_energy(both[c]["values"][0]) for c in CYCLES.values())
            )
    corr = statistics.correlation(*zip(*diffs, strict=True)) if len(diffs) >= 3 else math.nan
    for cycle in out:
        out[cycle]["city_highway_pairs"] = len(diffs)
        out[cycle]["city_highway_correlation"] = corr
    return out


def fmt(value, digits: int = 4) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)


def write(groups: list[dict], summary: dict[str, dict[str, dict]], out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / GROUPS_FILE, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=GROUP_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for g in groups:
            row = {c: g[c] for c in GROUP_COLUMNS}
            row["model_years"] = ";".join(str(y) for y in g["model_years"])
            row["test_numbers"] = ";".join(g["test_numbers"])
            row["values_as_printed"] = ";".join(g["values_as_printed"])
            row["cv_pct"] = fmt(g["cv_pct"])
            row["range_pct"] = fmt(g["range_pct"])
            writer.writerow(row)
    with open(out_dir / SPREAD_FILE, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=SPREAD_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for scope, per_cycle in summary.items():
            for cycle, stats in per_cycle.items():
                writer.writerow({"scope": scope, "cycle": cycle, **{k: fmt(v) for k, v in stats.items()}})


def build(source: Path) -> tuple[list[dict], dict[str, dict[str, dict]]]:
    groups = build_groups(read_tests(source))
    return groups, {scope: summarise(groups, years) for scope, years in SCOPES.items()}


def report(summary: dict[str, dict[str, dict]]) -> str:
    lines = []
    for scope, per_cycle in summary.items():
        for cycle, s in per_cycle.items():
            lines.append(
                f"{scope:7} {cycle:6} groups {s['groups']:3} tests {s['tests']:3} vehicles {s['test_vehicles']:3} "
                f"dof {s['dof']:3}  median CV {s['median_cv_pct']:.3f} %  pooled CV {s['pooled_cv_pct']:.3f} %  "
                f"max range {s['max_range_pct']:.2f} %  excluded {s['excluded_groups']}"
            )
        any_cycle = next(iter(per_cycle.values()))
        lines.append(
            f"{scope:7} City-Highway correlation {any_cycle['city_highway_correlation']:.3f} "
            f"over {any_cycle['city_highway_pairs']} pairs"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=DEFAULT_SOURCE)
    parser.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR)
    args = parser.parse_args(argv)
    if not args.source.is_file():
        print(f"build_spread: {args.source} not found", file=sys.stderr)
        return 2
    groups, summary = build(args.source)
    write(groups, summary, args.out_dir)
    print(f"wrote {len(groups)} repeat groups to {args.out_dir / GROUPS_FILE} and the summary to {SPREAD_FILE}")
    print(report(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
