"""``python -m willans_core logs fit|predict``: the Willans line on logged drives, from the command line.

Both print, per trip, ``file``, ``measured_wh``, ``predicted_wh``, ``error_pct``
and ``r2`` under ``trips``; ``fit`` adds the parameters, their intervals
(bootstrap over trips) and the leave-one-trip-out errors. ``predict --params``
takes the whole JSON that ``logs fit --json`` prints (or just its ``params``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from .errors import CycleDataError, ParameterError
from .fitting import autofit
from .limits import loads_json
from .logfit import LOG_PARAMETERS, LogParams, fit_logs, predict_trip
from .logs import SIGN_CHOICES, TripLog, read_log
from .params import PARAMS
from .vehicles import load_vehicle

#: Largest log file the CLI reads [bytes].
MAX_LOG_BYTES = 200 * 1024 * 1024
#: Largest parameters file [bytes] and nesting depth (the fit's JSON nests 5 deep: trips, their quality lists).
MAX_PARAMS_BYTES = 1024 * 1024
MAX_JSON_DEPTH = 20


class LogUsageError(ValueError):
    """A logs argument is wrong (the CLI prints it on one line and exits 2)."""


def add_logs_parser(sub, parser_class, float_arg) -> None:
    """Register ``logs fit`` and ``logs predict`` on the CLI's subparsers."""
    logs = sub.add_parser(
        "logs",
        help="the Willans line on logged drives: fit or predict trip logs",
        description="Fit the powertrain to logged trips (CSV, TSV or ';'), or predict them.",
    )
    logs_sub = logs.add_subparsers(dest="logs_command", required=True, parser_class=parser_class)
    for name, func, text in (
        ("fit", cmd_logs_fit, "fit ME, RF, offset, accessory and the cold term to logged trips"),
        ("predict", cmd_logs_predict, "predict logged trips with given (or the vehicle's preset) parameters"),
    ):
        p = logs_sub.add_parser(name, help=text, description=text)
        p.add_argument("files", nargs="+", metavar="FILE", help="trip logs (CSV, TSV or ';'-separated)")
        p.add_argument("--vehicle", required=True, help="vehicle id (see 'vehicles'), e.g. epa-2014-bmx-vx51000-0")
        p.add_argument(
            "--extra-mass-kg",
            dest="extra_mass_kg",
            type=float_arg,
            default=0.0,
            help="driver and load on top of the EPA test mass [kg] (default 0)",
        )
        p.add_argument(
            "--sign",
            choices=SIGN_CHOICES,
            default="auto",
            help="sign of battery current (or power) while discharging (default: detect from the data)",
        )
        p.add_argument("--json", action="store_true", help="print JSON instead of a table")
        p.set_defaults(func=func)
        if name == "fit":
            p.add_argument(
                "--lock",
                action="append",
                metavar="NAME=VALUE",
                help=f"hold a parameter (repeatable); names: {', '.join(_public_names())}",
            )
            p.add_argument("--resamples", type=int, default=200, help="bootstrap resamples over trips (default 200)")
            p.add_argument(
                "--regen-limit",
                dest="regen_limit",
                choices=("none", "auto"),
                default="none",
                help="assume no regen power limit (default), or fit one where the data says so",
            )
            p.add_argument(
                "--include-implausible",
                action="store_true",
                help="also fit on trips whose data quality flags say they contradict themselves",
            )
        else:
            p.add_argument("--params", metavar="FIT.json", help="parameters: the JSON 'logs fit --json' prints")


def _public_names() -> list[str]:
    return [PARAMS[n].public_name if n in PARAMS else n for n in LOG_PARAMETERS]


def _read_logs(paths: list[str], sign: str) -> list[TripLog]:
    logs = []
    for path in paths:
        logs.append(read_log(_read_file(path, MAX_LOG_BYTES, "log"), name=_display(path), sign=sign))
    return logs


def _display(path: str) -> str:
    name = os.path.basename(path) or path
    return name if len(name) <= 80 else name[:77] + "..."


def _read_file(path: str, limit: int, what: str) -> bytes:
    shown = _display(path)
    try:
        p = Path(path)
        if p.is_dir():
            raise LogUsageError(f"{what} file {shown!r} is a directory; give one file per trip")
        size = p.stat().st_size
        if size > limit:
            raise LogUsageError(f"{what} file {shown!r} is {size / 1e6:.0f} MB; at most {limit / 1e6:.0f} MB")
        return p.read_bytes()
    except FileNotFoundError:
        raise LogUsageError(f"{what} file {shown!r} does not exist") from None
    except PermissionError:
        raise LogUsageError(f"{what} file {shown!r} cannot be read (permission denied)") from None
    except OSError as exc:
        raise LogUsageError(f"{what} file {shown!r} cannot be read ({exc.strerror or type(exc).__name__})") from None


def _locks(items: list[str] | None) -> dict[str, float]:
    by_public = {(PARAMS[n].public_name if n in PARAMS else n): n for n in LOG_PARAMETERS}
    locks: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise LogUsageError(f"--lock {item[:60]!r}: write NAME=VALUE, e.g. regen_fraction=0.9")
        if name not in by_public:
            raise LogUsageError(f"--lock {name[:40]!r}: unknown parameter; allowed: {', '.join(by_public)}")
        si_name = by_public[name]
        try:
            number = float(value)
        except ValueError:
            raise LogUsageError(f"--lock {item[:60]!r}: {value[:40]!r} is not a number") from None
        if not math.isfinite(number):
            raise LogUsageError(f"--lock {item[:60]!r}: the value must be finite")
        if si_name in PARAMS:
            number = PARAMS[si_name].from_public(number, source=f"--lock {name}")
        locks[si_name] = number
    return locks


def _load_params(path: str) -> LogParams:
    data = _read_file(path, MAX_PARAMS_BYTES, "parameters")
    text = data.decode("utf-8", errors="replace")
    # The project's one JSON reader: size, nesting (strings skipped) and number length checked before parsing.
    doc = loads_json(
        text, what=f"parameters file {_display(path)!r}", max_chars=MAX_PARAMS_BYTES, max_depth=MAX_JSON_DEPTH
    )
    if isinstance(doc, dict) and isinstance(doc.get("params"), dict):
        doc = doc["params"]
    try:
        return LogParams.from_dict(doc)
    except ParameterError as exc:
        raise ParameterError(f"parameters file {_display(path)!r}: {exc}") from None


def _trip_rows(results) -> list[dict]:
    return [{k: v for k, v in r.to_dict().items()} for r in results]


def _trip_table(results) -> str:
    lines = [f"{'file':<28} {'measured_wh':>11} {'predicted_wh':>12} {'error_pct':>9} {'r2':>6}  quality"]
    for r in results:
        flags = "; ".join(r.quality) if r.quality else "ok"
        lines.append(
            f"{r.name[:28]:<28} {r.measured_wh:11.1f} {r.predicted_wh:12.1f} {r.error_pct:+9.2f} {r.r2:6.3f}  {flags}"
        )
    return "\n".join(lines)


def _epa_autofit(vehicle) -> dict | None:
    """The EPA-based Auto-fit of the same car, to compare with the fit to logs (None without EPA data)."""
    if vehicle.dc_wh_per_mi("udds") is None or vehicle.dc_wh_per_mi("hwfet") is None:
        return None
    result = autofit(vehicle, with_family=False)
    return {"params": result.params.to_dict(), "message": result.message, "exact": result.exact}


def cmd_logs_predict(args):
    """``logs predict``: per-trip energies with given parameters (the vehicle's preset by default)."""
    vehicle = load_vehicle(args.vehicle)
    params = _load_params(args.params) if args.params else LogParams(powertrain=vehicle.preset)
    logs = _read_logs(args.files, args.sign)
    results = [predict_trip(log, vehicle, params, extra_mass_kg=args.extra_mass_kg).result for log in logs]
    out = {
        "vehicle": vehicle.vehicle_id,
        "extra_mass_kg": args.extra_mass_kg,
        "params": params.to_dict(),
        "trips": _trip_rows(results),
    }
    text = f"{vehicle.name}, parameters {'from ' + _display(args.params) if args.params else 'of its preset'}\n"
    return out, text + _trip_table(results)


def cmd_logs_fit(args):
    """``logs fit``: the fit, its intervals and leave-one-trip-out errors."""
    vehicle = load_vehicle(args.vehicle)
    if not 1 <= args.resamples <= 10_000:
        raise LogUsageError(f"--resamples {args.resamples}: allowed 1 to 10000")
    locks = _locks(args.lock)
    logs = _read_logs(args.files, args.sign)
    report = fit_logs(
        logs,
        vehicle,
        extra_mass_kg=args.extra_mass_kg,
        locks=locks,
        exclude_implausible=not args.include_implausible,
        regen_limit=args.regen_limit,
        resamples=args.resamples,
    )
    out = {"vehicle": vehicle.vehicle_id, "extra_mass_kg": args.extra_mass_kg, **report.to_dict()}
    epa = _epa_autofit(vehicle)
    out["epa_autofit"] = epa
    p = report.fit.params
    pt = p.powertrain

    def iv(name: str, fmt: str) -> str:
        if name not in report.intervals:
            return ""
        low, high = report.intervals[name]
        return f" [{low:{fmt}}, {high:{fmt}}]"

    lines = [
        f"{vehicle.name}: fit to {len(report.fit.trips_used)} of {len(logs)} trip(s)",
        f"ME {pt.marginal_efficiency:.4f}{iv('marginal_efficiency', '.4f')}, "
        f"RF {pt.regen_fraction:.4f}{iv('regen_fraction', '.4f')}",
        f"offset {pt.offset_w:.1f} W{iv('offset_w', '.1f')}, accessory {pt.accessory_w:.1f} W{iv('accessory_w', '.1f')}, "
        f"cold {p.cold_w_per_k:.1f} W/K below {p.cold_reference_c:g} °C{iv('cold_w_per_k', '.1f')}",
        f"(90 % intervals, bootstrap over trips, {report.resamples} resamples)"
        if report.intervals
        else f"({out['intervals_note']})",
    ]
    if pt.max_regen_w < math.inf:
        lines.append(f"regen power limit {pt.max_regen_w / 1000:.1f} kW at the wheel (fitted: it lowers the error)")
    elif args.regen_limit == "auto":
        lines.append("regen power limit: none (a limit would not lower the error by 1 %)")
    if epa is not None:
        e = epa["params"]
        lines.append(
            f"EPA Auto-fit of the same car (City and Highway): ME {e['marginal_efficiency']:.4f}, "
            f"RF {e['regen_fraction']:.4f}, offset {e['offset_w']:.1f} W, accessory {e['accessory_w']:.1f} W"
        )
    for hit in report.fit.bounds:
        lines.append(f"{hit.name}: {hit.kind} ({hit.value:.6g})")
    for name, reasons in report.fit.trips_excluded.items():
        lines.append(f"not fitted on {name}: {'; '.join(reasons)}")
    lines.append("\nfitted trips:")
    lines.append(_trip_table(report.trips))
    if report.leave_one_out:
        loo = out["leave_one_out"]
        lines.append(
            f"\nleave one trip out: median |error| {loo['median_abs_error_pct']:.2f} %, "
            f"p90 {loo['p90_abs_error_pct']:.2f} %, median R² {loo['median_r2']:.3f}"
        )
        lines.append(_trip_table(report.leave_one_out))
    return out, "\n".join(lines)


__all__ = ["LogUsageError", "add_logs_parser", "cmd_logs_fit", "cmd_logs_predict", "CycleDataError"]
