"""Command line: ``python -m willans_core COMMAND ...``.

A readable table by default, JSON with ``--json``. Efficiencies and fractions
are fractions (0.92), never percent. Bad arguments exit with status 2 and one
line naming the bad value and what is allowed.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from dataclasses import replace
from typing import Any

from . import catalogue_build
from . import uncertainty as unc
from .catalogue import catalogue_facets, catalogue_ids
from .cli_logs import LogUsageError, add_logs_parser
from .cold import LABEL_IMPLIED, cold_fit, cold_tests, label_implied_usable_kwh
from .cycles import BUILT_IN_CYCLES, load_cycle, load_cycle_or_file
from .epa import epa_dc_wh_per_mi
from .errors import AssetError, CycleDataError, FitError, ParameterError, UnknownIdError
from .fitting import autofit
from .fleet import FIT_CLASSES, FLEET_COLUMNS, fleet_results
from .label import METHODS, label_from_unadjusted, vehicle_label
from .netline import epa_points, fit_line, model_points
from .params import NO_LIMIT, REGISTRY, from_public
from .powertrain import TUNED_PARAMETERS, PowertrainParams
from .prediction import predict
from .roadload import GRADE_LIMITS_PCT
from .search import search, vehicle_row
from .sensitivity import sweep
from .simulation import params_to_public, simulate
from .vehicles import DEFAULT_CHARGE_EFFICIENCY, all_vehicles, load_vehicle
from .whatif import TORNADO_FRACTION, WhatIf, accessory_curve, tornado, whatif_label


class UsageError(Exception):
    """A command-line argument is wrong; the message says what is allowed."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no traceback
        raise UsageError(message)


def _float_arg(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _whole_number(text: str, minimum: int, words: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{text!r} must be {words}")
    return value


def _positive_int(text: str) -> int:
    return _whole_number(text, 1, "at least 1")


def _seed_arg(text: str) -> int:
    return _whole_number(text, 0, "0 or more")


def _year_arg(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a model year (a whole number such as 2021)") from None


def _add_param_flags(parser: argparse.ArgumentParser, grade: bool = True) -> None:
    """One flag per registry parameter (``willans_core.params``), in its public unit."""
    group = parser.add_argument_group("parameters (left out: the vehicle's preset)")
    for spec in REGISTRY:
        unit = "a fraction" if spec.public_unit == "fraction" else f"[{spec.public_unit}]"
        extra = f" or {NO_LIMIT!r}" if spec.none_is_inf else ""
        group.add_argument(
            spec.cli_flag,
            dest=spec.public_name,
            type=str if spec.none_is_inf else _float_arg,
            help=f"{spec.label} ({spec.symbol}), {unit}{extra}: {spec.help}".replace("%", "%%"),
        )
    if grade:
        group.add_argument("--grade-pct", dest="grade_pct", type=_float_arg, default=0.0, help="road grade [%%]")


def _params_from(args, vehicle) -> PowertrainParams:
    """The vehicle's preset with the flags given on the command line."""
    given = {
        s.public_name: getattr(args, s.public_name) for s in REGISTRY if getattr(args, s.public_name, None) is not None
    }
    try:
        changes = from_public(given, sources={s.public_name: s.cli_flag for s in REGISTRY})
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    return replace(vehicle.preset, **changes)


def _grade(args) -> float:
    grade = getattr(args, "grade_pct", 0.0) or 0.0
    low, high = GRADE_LIMITS_PCT
    if not low <= grade <= high:
        raise UsageError(f"--grade-pct {grade:g} is out of range; allowed {low:g} to {high:g}")
    return grade


def _cycle_list(text: str, *, minimum: int = 2) -> list[str]:
    ids = [part.strip() for part in text.split(",") if part.strip()]
    unknown = [cid for cid in ids if cid not in BUILT_IN_CYCLES]
    if unknown:
        raise UsageError(f"--points: unknown cycle {unknown[0]!r}; allowed: {', '.join(BUILT_IN_CYCLES)}")
    if len(ids) < minimum or len(set(ids)) != len(ids):
        raise UsageError(
            f"--points needs at least {minimum} different cycles separated by commas, e.g. udds,hwfet,us06"
        )
    return ids


def _values_list(text: str) -> list[float]:
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise UsageError(f"--values {text!r}: give numbers separated by commas, e.g. 0.86,0.9,0.94") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise UsageError(f"--values {text!r}: give finite numbers separated by commas, e.g. 0.86,0.9,0.94")
    return values


def _locks(items: list[str]) -> dict[str, float]:
    locks = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep:
            raise UsageError(f"--lock {item!r}: write NAME=VALUE, e.g. regen_fraction=0.94")
        name = name.strip().replace("-", "_")
        if name not in TUNED_PARAMETERS:
            raise UsageError(f"--lock {item!r}: unknown parameter {name!r}; allowed: {', '.join(TUNED_PARAMETERS)}")
        try:
            locks[name] = float(value)
        except ValueError:
            raise UsageError(f"--lock {item!r}: {value!r} is not a number") from None
    return locks


def _add_uncertainty_flags(parser: argparse.ArgumentParser, what: str) -> None:
    group = parser.add_argument_group('uncertainty (docs/METHOD.md "Uncertainty")')
    group.add_argument("--uncertainty", action="store_true", help=what)
    group.add_argument(
        "--level", type=_float_arg, default=None, help="interval level, a fraction (default 0.9; allowed 0.5 to 0.99)"
    )
    group.add_argument(
        "--spread-pct",
        metavar="CITY,HIGHWAY",
        help="test-to-test spread of one EPA test [%%] (default: measured, City 2.31, Highway 1.47)",
    )
    group.add_argument("--samples", type=_positive_int, help="Monte Carlo draws per vehicle")
    group.add_argument("--seed", type=_seed_arg, default=0, help="random seed (default 0; results repeat for a seed)")


def _uncertainty_options(args) -> dict:
    """Checked keyword arguments for willans_core.uncertainty from the flags (only with --uncertainty)."""
    given = [
        f
        for f, v in (("--level", args.level), ("--spread-pct", args.spread_pct), ("--samples", args.samples))
        if v is not None
    ]
    if not args.uncertainty:
        if given or args.seed != 0:
            raise UsageError(f"{(given or ['--seed'])[0]} applies to --uncertainty; add --uncertainty")
        return {}
    out: dict = {"seed": args.seed}
    if args.level is not None:
        low, high = unc.LEVEL_LIMITS
        if not low <= args.level <= high:
            raise UsageError(
                f"--level {args.level:g} is out of range; allowed {low:g} to {high:g} (a fraction, not percent)"
            )
        out["level"] = args.level
    if args.samples is not None:
        low, high = unc.SAMPLE_LIMITS
        if not low <= args.samples <= high:
            raise UsageError(f"--samples {args.samples} is out of range; allowed {low:,} to {high:,}")
        out["samples"] = args.samples
    if args.spread_pct is not None:
        parts = [p.strip() for p in args.spread_pct.split(",")]
        try:
            city, highway = (float(p) for p in parts)
        except ValueError:
            raise UsageError(
                f"--spread-pct {args.spread_pct!r}: give two percentages CITY,HIGHWAY, e.g. 2.3,1.5"
            ) from None
        low, high = unc.SPREAD_LIMITS_PCT
        if not all(math.isfinite(x) and low <= x <= high for x in (city, highway)):
            raise UsageError(f"--spread-pct {args.spread_pct!r} is out of range; each allowed {low:g} to {high:g} (%)")
        measured = unc.measured_spread()
        out["spread"] = unc.Spread(
            city_pct=city, highway_pct=highway, correlation=measured.correlation, source="command line (--spread-pct)"
        )
    return out


def _interval_lines(result) -> list[str]:
    if not result.identified:
        return [
            f"uncertainty: too few plausible exact fits within the spread ({result.accepted} of {result.samples:,} "
            "draws kept); no intervals"
        ]
    level = f"{result.level * 100:g} %"
    lines = [
        f"{level} intervals (EPA test spread City {result.spread.city_pct:.2f} %, Highway "
        f"{result.spread.highway_pct:.2f} %"
        + (
            f"; charging efficiency {result.charge_efficiency_band[0]:.3f}-{result.charge_efficiency_band[1]:.3f}"
            if result.charge_efficiency_band
            else ""
        )
        + (f"; with {', '.join(result.extra_cycles)}" if result.extra_cycles else "")
        + f"; {result.accepted:,} of {result.samples:,} draws kept, seed {result.seed}"
        + ("; each the shortest that contains the fit" if result.point is not None else "; equal-tailed")
        + "):"
    ]
    for name in unc.QUANTITIES:
        low, high = result.intervals[name]
        lines.append(f"  {unc.LABELS[name]:<18} {low:.4g} to {high:.4g} (median {result.medians[name]:.4g})")
    return lines


# ---- commands -----------------------------------------------------------------------------------------------------


_VEHICLE_COLUMNS = ["id", "name", "test_mass_kg", "city_mpge", "highway_mpge"]


def cmd_vehicles(args):
    if args.search is not None:
        if not any(ch.isalnum() for ch in args.search):
            raise UsageError("--search needs some text, e.g. --search 'model 3' or --search leaf")
        found = search(args.search, limit=args.limit)
        rows = [vehicle_row(v) for v in found.vehicles]
        shown = [{**row, "model_years": ";".join(str(y) for y in row["model_years"])} for row in rows]
        columns = ["id", "name", "model_years", "drive", "test_mass_kg", "city_mpge", "highway_mpge", "source"]
        text = _table(shown, columns)
        if not rows:
            text = f"no vehicle matches {args.search!r}; try part of a make, model, year or id (e.g. 'tesla 2019')"
        return rows, "\n".join([*found.lead_notes(args.search), text, *found.excluded_notes()])
    if args.limit is not None:
        raise UsageError("--limit applies to --search; use --search TEXT --limit N")
    rows = [
        {
            "id": v.vehicle_id,
            "name": v.name,
            "test_mass_kg": round(v.test_mass_kg, 1),
            "city_mpge": v.mpge("udds"),
            "highway_mpge": v.mpge("hwfet"),
        }
        for v in all_vehicles()
    ]
    facets = catalogue_facets()
    years = facets["years"]
    note = (
        f"plus {len(catalogue_ids())} EPA catalogue vehicles (MY{years[0]}-{years[-1]}, every battery-electric "
        "vehicle in the EPA Test Car List): find them with `vehicles --search TEXT`, list them with `fleet`"
    )
    return rows, _table(rows, _VEHICLE_COLUMNS) + "\n" + note


_FLEET_TABLE = [
    ("vehicle_id", "id"),
    ("name", "name"),
    ("drive", "drive"),
    ("city_mpge", "city_mpge"),
    ("highway_mpge", "hwy_mpge"),
    ("marginal_efficiency_net", "ME_net"),
    ("offset_net_kw", "offset_net_kw"),
    *((f"fit_{p.name}", f"fit_{p.url_key}") for p in REGISTRY if p.tuned),
    ("fit_status", "fit"),
    ("eta_window", "eta_window"),
    ("fit_class", "class"),
]


def cmd_fleet(args):
    if args.json and args.csv:
        raise UsageError("choose one of --json and --csv")
    eta = args.charge_efficiency
    if eta is not None and not 0.5 <= eta <= 1.0:
        raise UsageError(f"--charge-efficiency {eta:g} is out of range; allowed 0.5 to 1 (a fraction, not percent)")
    options = _uncertainty_options(args)
    result = fleet_results(year=args.year, make=args.make, drive=args.drive, charge_efficiency=eta)
    rows = result.rows()
    columns = list(FLEET_COLUMNS)
    spread_note = ""
    if args.uncertainty:
        fleet_unc = unc.fleet_uncertainty(result.vehicles, fits=result, **options)  # intervals hold the fits
        extra = [k for k in fleet_unc.rows()[0] if k not in ("vehicle_id", "name")] if rows else []
        for row, extra_row in zip(rows, fleet_unc.rows(), strict=True):
            row.update({k: extra_row[k] for k in extra})
        columns += extra
        spread_note = (
            f"; {fleet_unc.level * 100:g} % intervals for {int(fleet_unc.identified.sum())} vehicles "
            f"(EPA test spread City {fleet_unc.spread.city_pct:.2f} %, Highway {fleet_unc.spread.highway_pct:.2f} %)"
        )
    if args.csv:
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(
            {k: ";".join(map(str, v)) if isinstance(v, list) else "" if v is None else v for k, v in row.items()}
            for row in rows
        )
        return rows, buffer.getvalue().rstrip("\n")
    table_rows = []
    for row in rows:
        short = {}
        for key, label in _FLEET_TABLE:
            value = row[key]
            short[label] = round(value, 4 if abs(value) < 10 else 1) if isinstance(value, float) else value
        if args.uncertainty:
            for key, label, fmt in (
                ("marginal_efficiency", "ME_int", "{:.3f}-{:.3f}"),
                ("offset_net_kw", "offset_net_int", "{:.2f}-{:.2f}"),
            ):
                low, high = row[f"{key}_low"], row[f"{key}_high"]
                short[label] = "" if low is None else fmt.format(low, high)
        table_rows.append(short)
    counts = result.counts()
    eta_text = f"{DEFAULT_CHARGE_EFFICIENCY:g} (default)" if eta is None else f"{eta:g}"
    summary = (
        f"{counts['vehicles']} vehicles: {counts['plausible_exact']} with a plausible exact fit, "
        f"{counts['without_plausible_exact']} without; charging efficiency {eta_text}; "
        f"--json or --csv for every column{spread_note}\nclasses: "
        + ", ".join(f"{FIT_CLASSES[k]} {n}" for k, n in counts["classes"].items())
    )
    labels = [label for _, label in _FLEET_TABLE] + (["ME_int", "offset_net_int"] if args.uncertainty else [])
    return rows, _table(table_rows, labels) + "\n" + summary


def cmd_cycles(args):
    rows = []
    for cid, spec in BUILT_IN_CYCLES.items():
        stats = load_cycle(cid).stats
        rows.append(
            {
                "id": cid,
                "name": spec.name,
                "description": spec.description,
                "duration_s": stats.duration_s,
                "distance_mi": round(stats.distance_mi, 4),
                "average_speed_mph": round(stats.average_speed_mph, 2),
            }
        )
    return rows, _table(rows, ["id", "name", "duration_s", "distance_mi", "average_speed_mph", "description"])


def cmd_simulate(args):
    vehicle = load_vehicle(args.vehicle)
    cycle = load_cycle_or_file(args.cycle)
    result = simulate(vehicle, cycle, _params_from(args, vehicle), grade_pct=_grade(args))
    out = result.to_dict()
    if cycle.notes:
        out["cycle_notes"] = list(cycle.notes)
    if cycle.distance_m <= 0:
        note = "the cycle covers no distance, so energy per mile is undefined (null)"
        out["note"] = note
        text = (
            f"{vehicle.name} on {cycle.name}: {out['duration_s']:.0f} s standing still; {note}. "
            f"Cycle-average battery power {out['battery_kw_cycle_avg']:.3f} kW (the accessory load)."
        )
        return out, text
    lines = [
        f"{vehicle.name} on {cycle.name}: {out['distance_mi']:.3f} mi in {out['duration_s']:.0f} s "
        f"(idle {out['idle_s']:.0f} s, propel {out['propel_s']:.0f} s, brake {out['brake_s']:.0f} s)",
        "parameters: " + ", ".join(f"{k}={v:g}" for k, v in out["params"].items() if v is not None),
        "",
        f"{'Wh/mi':<10}{'propel':>10}{'brake':>10}{'regen':>10}{'idle':>10}{'net':>10}",
        f"{'tractive':<10}"
        + "".join(f"{out['tractive_wh_per_mi'][k]:>10.2f}" for k in ("propel", "brake", "regen"))
        + f"{'':>10}{out['tractive_wh_per_mi']['net']:>10.2f}",
        f"{'battery':<10}{out['battery_wh_per_mi']['propel']:>10.2f}{out['battery_wh_per_mi']['brake']:>10.2f}{'':>10}"
        f"{out['battery_wh_per_mi']['idle']:>10.2f}{out['battery_wh_per_mi']['net']:>10.2f}",
        "",
        f"cycle-average power: tractive {out['tractive_kw_cycle_avg']:.3f} kW, battery {out['battery_kw_cycle_avg']:.3f} kW;"
        f" alpha {out['alpha']:.4f}, beta {out['beta']:.4f}",
    ]
    measured = epa_dc_wh_per_mi(vehicle, cycle.cycle_id) if cycle.built_in else None
    if measured is not None:
        lines.append(f"EPA measured: {measured:.1f} Wh/mi")
    lines += [f"note: {n}" for n in cycle.notes]
    return out, "\n".join(lines)


def cmd_netline(args):
    vehicle = load_vehicle(args.vehicle)
    params = _params_from(args, vehicle)
    grade = _grade(args)
    cycles = _cycle_list(args.points)
    have = [c for c in cycles if epa_dc_wh_per_mi(vehicle, c) is not None]
    missing = [c for c in cycles if c not in have]
    out: dict[str, Any] = {"vehicle": vehicle.vehicle_id, "params": params_to_public(params, grade)}
    if len(have) >= 2:
        out["epa"] = fit_line(epa_points(vehicle, have, grade_pct=grade)).to_dict()
    else:
        out["epa"] = None
    if missing:
        out["epa_missing"] = missing
        out["epa_note"] = (
            f"{vehicle.name} has no measured EPA energy on {', '.join(missing)}; "
            f"the EPA line uses {', '.join(have) if have else 'no cycles'}"
        )
    out["model"] = fit_line(model_points(vehicle, params, cycles, grade_pct=grade)).to_dict()
    lines = [f"{vehicle.name}: net Willans lines over {', '.join(cycles)}"]
    for key in ("epa", "model"):
        line = out[key]
        if line is None:
            lines.append(f"{key.upper():<6} (not enough measured cycles)")
            continue
        pts = "; ".join(f"{p['cycle']} ({p['tractive_kw']:.3f}, {p['battery_kw']:.3f}) kW" for p in line["points"])
        lines.append(
            f"{key.upper():<6} ME_net {line['marginal_efficiency_net']:.4f}, offset_net {line['offset_net_kw']:.4f} kW,"
            f" R² {line['r2']:.4f}; points {pts}"
        )
    if missing:
        lines.append("note: " + out["epa_note"])
    return out, "\n".join(lines)


def cmd_fit(args):
    vehicle = load_vehicle(args.vehicle)
    base = _params_from(args, vehicle)
    cycles = _cycle_list(args.points)
    options = _uncertainty_options(args)
    if args.uncertainty:
        if args.lock:
            raise UsageError(
                "--uncertainty does not take --lock: it draws all four parameters from their plausible ranges"
            )
        if cycles[:2] != ["udds", "hwfet"]:
            raise UsageError(
                "--uncertainty needs --points to start with udds,hwfet (further cycles narrow the intervals)"
            )
    result = autofit(vehicle, cycles=cycles, locks=_locks(args.lock), base=base, grade_pct=_grade(args))
    out = {"vehicle": vehicle.vehicle_id, **result.to_dict()}
    p = out["params"]
    lines = [
        f"{vehicle.name}: {result.message}",
        f"ME {p['marginal_efficiency']:.4f}, offset {p['offset_w']:.1f} W, accessory {p['accessory_w']:.1f} W, "
        f"RF {p['regen_fraction']:.4f} (cutoff {p['cutoff_mph']:g} mph)",
        "residual: " + ", ".join(f"{c} {r:+.4f} %" for c, r in result.residual_pct.items()),
    ]
    if result.locked:
        lines.append("locked: " + ", ".join(result.locked))
    if result.binding_bounds:
        lines.append("bounds: " + "; ".join(map(str, result.binding_bounds)))
    if result.family is not None:
        fam = result.family
        lines.append(f"plausible exact fits on a 100×100 (ME, RF) grid: {fam.count}")
        for name, rng in fam.ranges.items():
            if rng is not None:
                lines.append(f"  {name}: {rng[0]:.4g} to {rng[1]:.4g}")
    if args.uncertainty:
        u = unc.fit_uncertainty(
            vehicle, extra_cycles=tuple(cycles[2:]), base=base, grade_pct=_grade(args), point=result.params, **options
        )
        details = u.to_dict()
        out["intervals"] = details.pop("intervals")
        out["level"] = details.pop("level")
        out["spread_pct"] = details.pop("spread_pct")
        out["correlation"] = details.pop("correlation")
        out["uncertainty"] = details
        lines += _interval_lines(u)
    return out, "\n".join(lines)


def cmd_sensitivity(args):
    vehicle = load_vehicle(args.vehicle)
    params = _params_from(args, vehicle)
    if args.param not in TUNED_PARAMETERS:
        raise UsageError(f"--param {args.param!r} is not allowed; choose one of {', '.join(TUNED_PARAMETERS)}")
    values = _values_list(args.values)
    result = sweep(vehicle, args.param, values, params, grade_pct=_grade(args))
    rows = result.as_rows()
    out = {
        "vehicle": vehicle.vehicle_id,
        "param": args.param,
        "params": params_to_public(params),
        "base": {
            "battery_kw_cycle_avg": result.base_battery_kw,
            "marginal_efficiency_net": result.base_marginal_efficiency_net,
            "offset_net_kw": result.base_offset_net_kw,
        },
        "rows": rows,
    }
    text = _table(
        rows, ["value", "cycle", "battery_kw_cycle_avg", "change_kw", "marginal_efficiency_net", "offset_net_kw"]
    )
    return out, f"{vehicle.name}: sweep of {args.param}\n{text}"


def cmd_predict(args):
    vehicle = load_vehicle(args.vehicle)
    cycle = load_cycle_or_file(args.cycle)
    options = _uncertainty_options(args)
    result = predict(vehicle, cycle, _params_from(args, vehicle), grade_pct=_grade(args))
    out = {**result.to_dict(), "params": params_to_public(_params_from(args, vehicle), _grade(args))}
    text = f"{vehicle.name} on {cycle.name}: predicted {result.battery_wh_per_mi:.1f} Wh/mi"
    if result.measured_wh_per_mi is None:
        text += "; no measured data for this cycle"
    else:
        text += f", measured {result.measured_wh_per_mi:.1f} Wh/mi ({result.pct_diff:+.2f} %)"
    if args.uncertainty:
        u = unc.fit_uncertainty(vehicle, base=_params_from(args, vehicle), grade_pct=_grade(args), **options)
        interval = unc.predict_interval(u, cycle)
        out["prediction_interval"] = interval.as_dict()
        out["uncertainty"] = u.to_dict()
        lo, hi = interval.interval
        mlo, mhi = interval.measurement_interval
        text += (
            f"\n{interval.level * 100:g} % interval from the fit's uncertainty (City + Highway, EPA test spread): "
            f"{lo:.1f} to {hi:.1f} Wh/mi (median {interval.median_wh_per_mi:.1f}); a single measurement: "
            f"{mlo:.1f} to {mhi:.1f} Wh/mi"
        )
        if interval.measured_within is not None:
            text += f"; the measured value is {'inside' if interval.measured_within else 'outside'} it"
    return out, text


def _usable_kwh(args) -> float | None:
    value = getattr(args, "usable_kwh", None)
    if value is not None and not 0.0 < value <= 1000.0:
        raise UsageError(f"--usable-kwh {value:g} is out of range; allowed above 0 up to 1000 kWh")
    return value


#: label what-if flags: flag dest -> WhatIf field
_WHATIF_FLAGS = {
    "mass_delta_kg": ("--mass-delta-kg", "added test mass [kg] (negative removes mass; A scales with it)"),
    "scale_a": ("--scale-a", "factor on road-load A"),
    "scale_b": ("--scale-b", "factor on road-load B"),
    "scale_c": ("--scale-c", "factor on road-load C"),
    "cda_delta_m2": ("--cda-delta-m2", "change of drag area Cd·A [m²]"),
    "extra_load_w": ("--extra-load-w", "what-if heating or cooling load on top of the accessory load [W]"),
}


def _label_text(name: str, result: dict) -> list[str]:
    lines = [f"{'':<10}{'unadj MPGe':>12}{'label MPGe':>12}{'kWh/100mi':>11}{'range mi':>10}"]
    for part in ("city", "highway", "combined"):
        r = result[part]
        rng = "" if r["range_mi"] is None else f"{r['range_mi']:.1f}"
        lines.append(
            f"{part:<10}{r['unadjusted_mpge']:>12.1f}{r['label_mpge']:>12.1f}{r['label_kwh_per_100mi']:>11.2f}{rng:>10}"
        )
    return lines


def cmd_label(args):
    vehicle = load_vehicle(args.vehicle)
    params = _params_from(args, vehicle)
    usable = _usable_kwh(args)
    changes = {dest: getattr(args, dest) for dest in _WHATIF_FLAGS if getattr(args, dest) is not None}
    base = vehicle_label(vehicle, params, usable_kwh=usable, method=args.method)
    out = {"vehicle": vehicle.vehicle_id, "params": params_to_public(params), **base.to_dict()}
    lines = [f"{vehicle.name}: label values ({base.method})"]
    if not changes:
        lines += _label_text(vehicle.name, out)
    else:
        try:
            whatif = WhatIf(**changes)
        except ParameterError as exc:
            message = str(exc)
            for dest, (flag, _) in _WHATIF_FLAGS.items():
                message = message.replace(f"{dest} =", f"{flag}")
            raise UsageError(message) from None
        result = whatif_label(vehicle, params, whatif, usable_kwh=usable, method=args.method)
        out = {
            "vehicle": vehicle.vehicle_id,
            "params": params_to_public(params),
            **result.changed.to_dict(),
            "what_if": {k: v for k, v in changes.items()},
            "what_if_note": "a what-if on the model, not a measurement",
            "baseline": result.baseline.to_dict(),
            "delta": result.deltas(),
        }
        lines[0] = f"{vehicle.name}: label values with the what-if " + ", ".join(
            f"{_WHATIF_FLAGS[k][0]} {v:g}" for k, v in changes.items()
        )
        lines += _label_text(vehicle.name, out)
        d = out["delta"]["combined"]
        rng = "" if d["range_mi"] is None else f", range {d['range_mi']:+.1f} mi"
        lines.append(
            f"combined change: {d['label_mpge']:+.2f} MPGe, {d['label_kwh_per_100mi']:+.3f} kWh/100 mi{rng} "
            f"({d['range_pct']:+.2f} % range); a what-if, not a measurement"
        )
    if out["range_mi"] is None:
        lines.append("range: unknown usable battery energy; give --usable-kwh")
    city_mpge, highway_mpge = vehicle.mpge("udds"), vehicle.mpge("hwfet")
    if city_mpge is not None and highway_mpge is not None:
        measured = label_from_unadjusted(
            city_mpge, highway_mpge, charge_efficiency=vehicle.charge_efficiency, method=args.method
        )
        out["epa_measured_label_mpge"] = {p: getattr(measured, p).label_mpge for p in ("city", "highway", "combined")}
        miss = {
            p: 100.0 * (getattr(base, p).dc_wh_per_mi / getattr(measured, p).dc_wh_per_mi - 1.0)
            for p in ("city", "highway")
        }
        if max(abs(v) for v in miss.values()) > 1.0:
            out["note"] = (
                f"the parameters miss EPA's City and Highway energy by {miss['city']:+.1f} % and "
                f"{miss['highway']:+.1f} %; fit them first (`fit --vehicle ID`) and pass the fitted values as flags"
            )
            lines.append(
                f"note: {out['note']}. EPA's own unadjusted values give "
                + " / ".join(f"{v:.0f}" for v in out["epa_measured_label_mpge"].values())
                + " MPGe."
            )
    if args.tornado:
        rows = tornado(vehicle, params, usable_kwh=usable)
        curve = accessory_curve(vehicle, params, usable_kwh=usable)
        out["tornado"] = [r.to_dict() for r in rows]
        out["accessory_per_100w"] = {"range_mi": curve.per_100w_mi, "range_pct": curve.per_100w_pct}
        per = curve.per_100w_mi if curve.per_100w_mi is not None else curve.per_100w_pct
        in_mi = curve.per_100w_mi is not None
        unit = "mi" if in_mi else "%"
        pct = 100 * TORNADO_FRACTION
        lines.append(f"tornado: Δ combined range [{unit}] at −{pct:.0f} % / +{pct:.0f} % of each input")
        for r in rows:
            low = r.delta_range_mi_low if in_mi and r.delta_range_mi_low is not None else r.delta_range_pct_low
            high = r.delta_range_mi_high if in_mi and r.delta_range_mi_high is not None else r.delta_range_pct_high
            clipped = " (clipped at its limit)" if r.clipped else ""
            lines.append(f"  {r.label:<22}{low:+9.2f}{high:+9.2f}{clipped}")
        lines.append(
            f"+100 W of accessory load: {per['city']:+.2f} {unit} City, {per['highway']:+.2f} {unit} Highway, "
            f"{per['combined']:+.2f} {unit} combined"
        )
    return out, "\n".join(lines)


def cmd_cold(args):
    if args.vehicle is None:
        if args.usable_kwh is not None:
            raise UsageError("--usable-kwh applies to one vehicle; use --vehicle ID --usable-kwh X")
        rows = [t.to_dict() for t in cold_tests()]
        table = [
            {
                "id": r["catalogue_id"] or "",
                "name": r["name"],
                "printed": r["printed_value"],
                "reading": r["reading"] or "",
                "cold_kwh_per_100mi": r["cold_kwh_per_100mi"],
                "used": "yes" if r["used"] else "no",
                "reason": r["reason"],
            }
            for r in rows
        ]
        used = sum(1 for r in rows if r["used"])
        text = _table(table, ["id", "name", "printed", "reading", "cold_kwh_per_100mi", "used", "reason"])
        return rows, text + f"\n{used} of {len(rows)} 20 °F FTP tests used; fit one with `cold --vehicle ID`"
    vehicle = load_vehicle(args.vehicle)
    usable, source = _usable_kwh(args), None
    if usable is None and not math.isfinite(vehicle.usable_kwh):
        usable = label_implied_usable_kwh(vehicle)
        source = LABEL_IMPLIED if usable is not None else None
    fit = cold_fit(vehicle, usable_kwh=usable, usable_source=source)
    out = fit.to_dict()
    rng = (
        "range: unknown usable battery energy; give --usable-kwh"
        if fit.cold_range_mi is None
        else f"range (FTP-75, unadjusted): cold {fit.cold_range_mi:.0f} mi, warm model {fit.warm_ftp_range_mi:.0f} mi "
        f"(usable {fit.usable_kwh:.1f} kWh, {fit.usable_source})"
    )
    text = "\n".join(
        [
            f"{fit.name}: 20 °F FTP {fit.test.printed_value:g} printed ({fit.test.printed_unit}), {fit.test.reason}",
            f"cold {fit.cold_kwh_per_100mi:.2f} kWh/100 mi against the warm model's {fit.warm_ftp_kwh_per_100mi:.2f} "
            f"on FTP-75 ({fit.increase_pct:+.1f} %)",
            f"fitted heating load {fit.heating_w:.0f} W, keeping the warm tuning (ME {fit.params.marginal_efficiency:.4f}, "
            f"offset {fit.params.offset_w:.0f} W, accessory {fit.params.accessory_w:.0f} W, RF {fit.params.regen_fraction:.3f})",
            rng,
        ]
    )
    return out, text


def _table(rows: list[dict], columns: list[str]) -> str:
    def fmt(value):
        if isinstance(value, float):
            return f"{value:.6g}"
        return "" if value is None else str(value)

    cells = [[fmt(r.get(c)) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=False))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=False)) for row in cells]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m willans_core", description="Bi-directional Willans line EV model on EPA data.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"willans_core {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def add(name, func, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--json", action="store_true", help="print JSON instead of a table")
        p.set_defaults(func=func)
        return p

    p = add("vehicles", cmd_vehicles, "list the thesis vehicles, or search them and the EPA catalogue")
    p.add_argument(
        "--search",
        metavar="TEXT",
        help="search the thesis vehicles and the EPA catalogue by make, model, year, drive or id (e.g. 'model 3 2019')",
    )
    p.add_argument("--limit", type=_positive_int, help="with --search: at most N vehicles (default: all)")
    p = add("fleet", cmd_fleet, "EPA net line and auto-fit of every EPA catalogue vehicle (or a filtered part)")
    p.add_argument("--year", type=_year_arg, help="model year, e.g. 2021")
    p.add_argument("--make", help="make, or part of it (any case), e.g. tesla")
    p.add_argument("--drive", help="AWD, 4WD, FWD or RWD")
    p.add_argument("--csv", action="store_true", help="print CSV instead of a table")
    p.add_argument(
        "--charge-efficiency",
        type=_float_arg,
        help="charging efficiency for every vehicle, a fraction (default 0.88, the catalogue's documented default)",
    )
    _add_uncertainty_flags(p, "add each vehicle's intervals (ME, offset, accessory, RF, ME_net, offset_net)")
    add("cycles", cmd_cycles, "list the built-in drive cycles")
    p = add("simulate", cmd_simulate, "simulate one vehicle on one cycle")
    p.add_argument("--vehicle", required=True, help="vehicle id (see 'vehicles')")
    p.add_argument("--cycle", required=True, help="cycle id (see 'cycles') or path of a CSV file")
    _add_param_flags(p)
    p = add("netline", cmd_netline, "EPA and model net Willans lines")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--points", default="udds,hwfet", help="cycles, comma separated (default udds,hwfet)")
    _add_param_flags(p)
    p = add("fit", cmd_fit, "auto-fit the four parameters to EPA data")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--lock", action="append", metavar="NAME=VALUE", help="hold a parameter (repeatable)")
    p.add_argument("--points", default="udds,hwfet", help="cycles to fit, comma separated (default udds,hwfet)")
    _add_param_flags(p)
    _add_uncertainty_flags(p, "add intervals, spread and correlation of the parameters (extra --points narrow them)")
    p = add("sensitivity", cmd_sensitivity, "sweep one parameter, the others held")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--param", required=True, help=f"one of {', '.join(TUNED_PARAMETERS)}")
    p.add_argument("--values", required=True, help="values, comma separated")
    _add_param_flags(p)
    p = add("predict", cmd_predict, "predict energy on a cycle and compare with measured data")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--cycle", required=True, help="cycle id or path of a CSV file")
    _add_param_flags(p)
    _add_uncertainty_flags(p, "add the prediction interval from the fit's uncertainty (City + Highway)")
    p = add("label", cmd_label, "EPA label values (MPGe, kWh/100 mi) and range, with design what-ifs")
    p.add_argument("--vehicle", required=True, help="vehicle id (see 'vehicles')")
    p.add_argument("--usable-kwh", dest="usable_kwh", type=_float_arg, help="usable battery energy [kWh] for the range")
    p.add_argument("--method", default="auto", choices=METHODS, help="label formula (default auto: EPA's rule)")
    p.add_argument(
        "--tornado", action="store_true", help="add the ±10 %% tornado and the range per 100 W of accessory load"
    )
    _add_param_flags(p, grade=False)
    group = p.add_argument_group("what-ifs (a what-if on the model, not a measurement)")
    for dest, (flag, help_text) in _WHATIF_FLAGS.items():
        group.add_argument(flag, dest=dest, type=_float_arg, help=help_text)
    p = add("cold", cmd_cold, "20 °F FTP results and the heating load the model needs; lists them without --vehicle")
    p.add_argument("--vehicle", help="vehicle id with a 20 °F result (see 'cold')")
    p.add_argument("--usable-kwh", dest="usable_kwh", type=_float_arg, help="usable battery energy [kWh] for the range")
    add_logs_parser(sub, _Parser, _float_arg)
    catalogue_build.register_cli(add)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 2 bad arguments or input, 1 internal failure)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C: one line and the shell's status for SIGINT, no traceback
        try:
            print("interrupted", file=sys.stderr)
        except (OSError, ValueError):
            pass
        return 130


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        out, text = args.func(args)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (UnknownIdError, ParameterError, CycleDataError, FitError, LogUsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except AssetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    try:
        if args.json:
            print(json.dumps(_no_negative_zero(out), indent=2, allow_nan=False, default=_json_default))
        else:
            print(text)
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: stop quietly
        sys.stdout = None
    return 0


def _no_negative_zero(value):
    """``value`` with every -0.0 as 0.0 (a zero has no sign to a reader: JSON never says "-0.0")."""
    if isinstance(value, float):
        return value + 0.0
    if isinstance(value, dict):
        return {k: _no_negative_zero(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_no_negative_zero(v) for v in value]
    return value


def _json_default(value):
    if hasattr(value, "tolist"):
        return _no_negative_zero(value.tolist())
    raise TypeError(f"cannot serialise {type(value).__name__}")
