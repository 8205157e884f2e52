"""The real-world figures of the README and docs/REAL_WORLD.md, from the shipped TUM BMW i3 trips.

One command makes them: ``python scripts/real_world_figures.py`` rewrites the README's block between
``<!-- real-world:start -->`` and ``<!-- real-world:end -->`` and docs/REAL_WORLD.md (the per-trip
tables); ``--check`` only says whether they are up to date (tests/test_real_world_docs.py runs it).

Three models are compared, each by leave-one-trip-out (fit on the other 46 trips, predict the one left out):

- **first look**: the thesis's 2017 BMW i3 (Table 4.6 parameters) over each trip's speed on a flat road,
  with the trip's mean measured HVAC power added to the accessory load (no fit, so no trip is left out);
- **starting point**: a plain per-second least squares of battery power on (P⁺_TR, P⁻_TR, moving, 1) with the
  measured HVAC subtracted, grade from elevation, no temperature, no bounds, every trip in the fit
  (numpy ``lstsq``);
- **this product**: ``willans_core.logfit.fit_logs`` (bounds, the cold term, trips whose data contradict
  themselves kept out of the fit).

Data: Steinstraeter, Buberger, Trifonov (2020), *Battery and Heating Data in Real Driving Cycles*,
IEEE DataPort, DOI 10.21227/6jr9-5235.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from willans_core.logfit import LogParams, design, fit_logs, predict_trip  # noqa: E402
from willans_core.logs import TripLog, read_log  # noqa: E402
from willans_core.vehicles import load_vehicle  # noqa: E402

TUM = ROOT / "assets" / "real_world" / "tum_bmw_i3"
VEHICLE = "epa-2014-bmx-vx51000-0"
THESIS_VEHICLE = "bmw-i3-2017"
README = ROOT / "README.md"
DOC = ROOT / "docs" / "REAL_WORLD.md"
START, END = "<!-- real-world:start -->", "<!-- real-world:end -->"


@dataclass
class Scores:
    errors: dict  # trip -> error %
    r2: dict  # trip -> R²

    def line(self, prefix: str) -> tuple[float, float, float, float]:
        e = np.array([v for k, v in self.errors.items() if k.startswith(prefix)])
        r = np.array([v for k, v in self.r2.items() if k.startswith(prefix)])
        return (
            float(np.median(np.abs(e))),
            float(np.percentile(np.abs(e), 90)),
            float(np.median(e)),
            float(np.median(r)),
        )


def load_trips() -> list[TripLog]:
    return [read_log(p.read_bytes(), name=p.stem) for p in sorted((TUM / "1hz").glob("Trip*.csv"))]


def first_look(logs: list[TripLog]) -> Scores:
    vehicle = load_vehicle(THESIS_VEHICLE)
    errors, r2 = {}, {}
    for log in logs:
        hvac_mean = float(np.mean(log.hvac_w)) if log.hvac_w is not None else 0.0
        flat = TripLog(
            name=log.name,
            time_s=log.time_s,
            speed_mps=log.speed_mps,
            battery_power_w=log.battery_power_w,
            hvac_w=np.full(log.time_s.shape, hvac_mean),
        )
        result = predict_trip(flat, vehicle, LogParams(powertrain=vehicle.preset)).result
        errors[log.name], r2[log.name] = result.error_pct, result.r2
    return Scores(errors, r2)


def starting_point(logs: list[TripLog]) -> Scores:
    vehicle = load_vehicle(VEHICLE)
    rows = []
    for log in logs:
        x, y, _, hvac = design(log, vehicle)
        rows.append((x[:, :4], y, hvac))
    errors, r2 = {}, {}
    for i, log in enumerate(logs):
        x = np.vstack([r[0] for j, r in enumerate(rows) if j != i])
        y = np.concatenate([r[1] for j, r in enumerate(rows) if j != i])
        theta = np.linalg.lstsq(x, y, rcond=None)[0]
        xi, yi, hi = rows[i]
        measured, predicted = yi + hi, xi @ theta + hi
        errors[log.name] = 100.0 * (predicted.sum() - measured.sum()) / measured.sum()
        r2[log.name] = 1.0 - float(np.sum((measured - predicted) ** 2)) / float(
            np.sum((measured - measured.mean()) ** 2)
        )
    return Scores(errors, r2)


def product(logs: list[TripLog]):
    report = fit_logs(logs, load_vehicle(VEHICLE))
    loo = Scores({t.name: t.error_pct for t in report.leave_one_out}, {t.name: t.r2 for t in report.leave_one_out})
    return report, loo


def render(logs: list[TripLog]) -> tuple[str, str]:
    look, start = first_look(logs), starting_point(logs)
    report, loo = product(logs)
    p = report.fit.params
    pt, iv = p.powertrain, report.intervals
    head = (
        "| model | winter median \\|error\\| | winter p90 | winter R² | summer median \\|error\\| | summer p90 | summer R² |\n"
        "|---|---|---|---|---|---|---|"
    )
    rows = []
    for label, s in (
        ("first look: thesis 2017 i3, flat, mean HVAC (no fit)", look),
        ("starting point: plain per-second lstsq, no temperature", start),
        ("this product: `logs fit` (bounds, cold term, quality rules)", loo),
    ):
        w, su = s.line("TripB"), s.line("TripA")
        rows.append(
            f"| {label} | {w[0]:.1f} % | {w[1]:.1f} % | {w[3]:.3f} | {su[0]:.1f} % | {su[1]:.1f} % | {su[3]:.3f} |"
        )
    fit_line = (
        f"Fit on all 47 trips: ME {100 * pt.marginal_efficiency:.1f} % "
        f"({100 * iv['marginal_efficiency'][0]:.1f}–{100 * iv['marginal_efficiency'][1]:.1f}), "
        f"RF {100 * pt.regen_fraction:.1f} % ({100 * iv['regen_fraction'][0]:.1f}–{100 * iv['regen_fraction'][1]:.1f}), "
        f"offset {pt.offset_w:.0f} W ({iv['offset_w'][0]:.0f}–{iv['offset_w'][1]:.0f}), "
        f"accessory {pt.accessory_w:.0f} W ({iv['accessory_w'][0]:.0f}–{iv['accessory_w'][1]:.0f}) on top of the "
        f"measured HVAC, cold term {p.cold_w_per_k:.0f} W per K of battery below {p.cold_reference_c:g} °C "
        f"({iv['cold_w_per_k'][0]:.0f}–{iv['cold_w_per_k'][1]:.0f}); 90 % intervals, bootstrap over trips. "
        f"{len(report.fit.trips_excluded)} summer trips are kept out of the fit by the data-quality rules."
    )
    block = "\n".join(
        [
            "Leave-one-trip-out on the 47 shipped TUM BMW i3 trips (15 winter, 32 summer; DOI 10.21227/6jr9-5235), "
            "made by `python scripts/real_world_figures.py` (per trip: [docs/REAL_WORLD.md](docs/REAL_WORLD.md)):",
            "",
            head,
            *rows,
            "",
            fit_line,
        ]
    )
    trip_rows = [
        "| trip | measured Wh | predicted Wh (left out) | error | R² | used in fit | data quality |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in report.leave_one_out:
        quality = "; ".join(t.quality) if t.quality else "complete"
        trip_rows.append(
            f"| {t.name} | {t.measured_wh:.0f} | {t.predicted_wh:.0f} | {t.error_pct:+.1f} % | {t.r2:.3f} | "
            f"{'yes' if t.used_in_fit else 'no'} | {quality} |"
        )
    doc = "\n".join(
        [
            "# Real-world trips: the figures",
            "",
            "Generated by `python scripts/real_world_figures.py`; do not edit by hand. The method is in "
            "[METHOD.md](METHOD.md#logged-drives); the data in `assets/real_world/tum_bmw_i3/PROVENANCE.md` "
            "(Steinstraeter, Buberger, Trifonov, TUM, 2020, IEEE DataPort, DOI 10.21227/6jr9-5235).",
            "",
            block.replace("(docs/REAL_WORLD.md)", "(REAL_WORLD.md)"),
            "",
            "## Every trip, left out of the fit in turn",
            "",
            *trip_rows,
            "",
        ]
    )
    return block, doc


def _readme_with(block: str) -> str:
    text = README.read_text(encoding="utf-8")
    if START not in text or END not in text:
        raise SystemExit(f"README.md lacks the {START} … {END} markers")
    before, rest = text.split(START, 1)
    _, after = rest.split(END, 1)
    return f"{before}{START}\n{block}\n{END}{after}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that the README and docs are up to date")
    args = parser.parse_args(argv)
    block, doc = render(load_trips())
    readme = _readme_with(block)
    if args.check:
        stale = [
            str(p.relative_to(ROOT))
            for p, text in ((README, readme), (DOC, doc))
            if p.read_text(encoding="utf-8") != text
        ]
        if stale:
            print(f"out of date: {', '.join(stale)}; run python scripts/real_world_figures.py", file=sys.stderr)
            return 1
        return 0
    README.write_text(readme, encoding="utf-8")
    DOC.write_text(doc, encoding="utf-8")
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
