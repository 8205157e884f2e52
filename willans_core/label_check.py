"""The model's label values against fueleconomy.gov's, for the catalogue vehicles that match.

``assets/vehicles/fueleconomy_gov_ev_vehicles.csv`` (MY2011-2023) and
``fueleconomy_gov_ev_vehicles_2024_2026.csv`` (MY2024-2026) hold fueleconomy.gov's
EV rows: unadjusted City/Highway MPGe (``UCity``,
``UHighway``), label City/Highway/Combined MPGe, kWh/100 mi and range. A
catalogue vehicle (one Test Car List configuration) matches a
fueleconomy.gov row when all of these hold:

1. the same model year;
2. the same make (first word, letters only, any case: ``CODA Automotive`` =
   ``Coda``);
3. every word of fueleconomy.gov's ``baseModel`` (less the make) is a word of
   the catalogue's model or EPA model name (lower case, ``-`` and ``.``
   dropped: ``Model S`` does not match ``Model X Long Range``);
4. its unadjusted City *and* Highway MPGe are both within
   :data:`MATCH_TOLERANCE` (1 %) of the catalogue's (the same test; the Test
   Car List prints 0.1 MPGe or 0.1 kWh/100 mi);

and among several, the one sharing most model words, then the closest
unadjusted values. The model's label for a matched vehicle comes from
:func:`~willans_core.label.vehicle_label` with the vehicle's auto-fitted
(warm) parameters (:func:`~willans_core.catalogue.fleet_results`, the same
rule as :func:`~willans_core.fitting.autofit`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .assets import read_rows
from .catalogue import catalogue_row, catalogue_vehicles
from .errors import AssetError
from .fleet import fleet_results
from .label import CAP_FACTOR, LabelResult, vehicle_label
from .vehicles import VEHICLES_DIR, Vehicle

FUELECONOMY_FILE = VEHICLES_DIR / "fueleconomy_gov_ev_vehicles.csv"
#: Every fueleconomy.gov table the check reads (the later one adds MY2024-2026; see CATALOGUE.md "Source").
FUELECONOMY_FILES = (FUELECONOMY_FILE, VEHICLES_DIR / "fueleconomy_gov_ev_vehicles_2024_2026.csv")
#: Largest relative difference of unadjusted City and Highway MPGe for a match.
MATCH_TOLERANCE = 0.01
#: A fueleconomy.gov label within this of 0.7 × unadjusted (after EPA's rounding to whole MPGe) used the 0.7 cap.
CAP_RATIO_TOLERANCE = 0.01

_NUMBERS = (
    "year",
    "ucity_unadj_mpge",
    "uhighway_unadj_mpge",
    "city_label_mpge",
    "highway_label_mpge",
    "comb_label_mpge",
    "city_kwh_per_100mi",
    "highway_kwh_per_100mi",
    "comb_kwh_per_100mi",
    "range_mi",
)


@lru_cache(maxsize=1)
def fueleconomy_rows() -> tuple[dict, ...]:
    """fueleconomy.gov's EV rows (numbers as float, ``year`` as int)."""
    rows = []
    for path in FUELECONOMY_FILES:
        for line, row in enumerate(read_rows(path, "label data"), start=2):
            out = dict(row)
            for key in _NUMBERS:
                try:
                    out[key] = float(row[key])
                except (KeyError, TypeError, ValueError):
                    raise AssetError(
                        f"label data {path} is corrupt: line {line} column {key!r} is {row.get(key)!r}"
                    ) from None
            out["year"] = int(out["year"])
            rows.append(out)
    return tuple(rows)


def _make_key(make: str) -> str:
    first = (make or "").strip().split()
    return re.sub(r"[^a-z]", "", first[0].lower()) if first else ""


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z0-9]+", str(text or "").lower().replace("-", "").replace(".", "")))


def match_fueleconomy(vehicle: Vehicle, epa_model: str = "") -> dict | None:
    """The fueleconomy.gov row of a vehicle by the module's four rules, or None."""
    city, highway = vehicle.mpge("udds"), vehicle.mpge("hwfet")
    if city is None or highway is None:
        return None
    words = _words(vehicle.model) | _words(epa_model)
    make = _make_key(vehicle.make)
    best, best_key = None, None
    for row in fueleconomy_rows():
        if row["year"] != vehicle.model_year or _make_key(row["make"]) != make:
            continue
        if not (_words(row["baseModel"]) - _words(row["make"])) <= words:
            continue
        diff = max(abs(row["ucity_unadj_mpge"] / city - 1.0), abs(row["uhighway_unadj_mpge"] / highway - 1.0))
        if diff > MATCH_TOLERANCE:
            continue
        key = (-len(_words(row["model"]) & words), diff)
        if best_key is None or key < best_key:
            best, best_key = row, key
    return best


@dataclass(frozen=True, kw_only=True)
class LabelCheckRow:
    """One matched vehicle: the model's label against fueleconomy.gov's. Errors are (model − label)/label [%]."""

    vehicle_id: str
    name: str
    fueleconomy_gov_id: str
    fueleconomy_model: str
    label_city_mpge: float
    label_highway_mpge: float
    label_combined_mpge: float
    label_combined_kwh_per_100mi: float
    label_range_mi: float
    label_factor_city: float
    label_factor_highway: float
    fueleconomy_method: str
    model: LabelResult
    fit_exact: bool

    @property
    def error_pct(self) -> dict[str, float]:
        """Model over printed label minus 1, in percent: City, Highway and combined MPGe, combined kWh/100 mi."""
        m = self.model
        return {
            "city_mpge": 100.0 * (m.city.label_mpge / self.label_city_mpge - 1.0),
            "highway_mpge": 100.0 * (m.highway.label_mpge / self.label_highway_mpge - 1.0),
            "combined_mpge": 100.0 * (m.combined.label_mpge / self.label_combined_mpge - 1.0),
            "combined_kwh_per_100mi": 100.0
            * (m.combined.label_kwh_per_100mi / self.label_combined_kwh_per_100mi - 1.0),
        }

    def to_dict(self) -> dict:
        """The record as a dict of plain values (for JSON and tables)."""
        return {
            "vehicle_id": self.vehicle_id,
            "name": self.name,
            "fueleconomy_gov_id": self.fueleconomy_gov_id,
            "fueleconomy_model": self.fueleconomy_model,
            "label_city_mpge": self.label_city_mpge,
            "label_highway_mpge": self.label_highway_mpge,
            "label_combined_mpge": self.label_combined_mpge,
            "label_combined_kwh_per_100mi": self.label_combined_kwh_per_100mi,
            "label_factor_city": self.label_factor_city,
            "label_factor_highway": self.label_factor_highway,
            "fueleconomy_method": self.fueleconomy_method,
            "model_city_mpge": self.model.city.label_mpge,
            "model_highway_mpge": self.model.highway.label_mpge,
            "model_combined_mpge": self.model.combined.label_mpge,
            "model_combined_kwh_per_100mi": self.model.combined.label_kwh_per_100mi,
            "model_method": self.model.method,
            "fit_exact": self.fit_exact,
            **{f"error_{k}_pct": v for k, v in self.error_pct.items()},
        }


#: How the printed label relates to the unadjusted values (label / unadjusted, City and Highway).
FUELECONOMY_METHODS = ("0.7 cap", "above 0.7 (maker's 5-cycle tests)", "below 0.7 (label lowered by the maker)")


def fueleconomy_method(factor_city: float, factor_highway: float) -> str:
    """Classify a printed label by its factors over the unadjusted values (:data:`FUELECONOMY_METHODS`).

    Within :data:`CAP_RATIO_TOLERANCE` of 0.7 on both cycles: the 0.7 cap. Above: the maker ran the
    full 5-cycle tests and earned a smaller adjustment. Below: a label lower than the rule requires,
    which EPA lets a maker print voluntarily.
    """
    factors = (factor_city, factor_highway)
    if all(abs(f - CAP_FACTOR) <= CAP_RATIO_TOLERANCE for f in factors):
        return FUELECONOMY_METHODS[0]
    if sum(factors) / 2.0 > CAP_FACTOR:
        return FUELECONOMY_METHODS[1]
    return FUELECONOMY_METHODS[2]


@lru_cache(maxsize=1)
def label_check() -> tuple[LabelCheckRow, ...]:
    """Every catalogue vehicle with a fueleconomy.gov match, with the model's and the printed label."""
    vehicles = catalogue_vehicles()
    fleet = fleet_results(vehicles)
    out = []
    for i, v in enumerate(vehicles):
        row = match_fueleconomy(v, catalogue_row(v.vehicle_id).get("epa_model", ""))
        if row is None:
            continue
        f_city = row["city_label_mpge"] / row["ucity_unadj_mpge"]
        f_hwy = row["highway_label_mpge"] / row["uhighway_unadj_mpge"]
        out.append(
            LabelCheckRow(
                vehicle_id=v.vehicle_id,
                name=v.name,
                fueleconomy_gov_id=row["fueleconomy_gov_id"],
                fueleconomy_model=f"{row['year']} {row['make']} {row['model']}",
                label_city_mpge=row["city_label_mpge"],
                label_highway_mpge=row["highway_label_mpge"],
                label_combined_mpge=row["comb_label_mpge"],
                label_combined_kwh_per_100mi=row["comb_kwh_per_100mi"],
                label_range_mi=row["range_mi"],
                label_factor_city=f_city,
                label_factor_highway=f_hwy,
                fueleconomy_method=fueleconomy_method(f_city, f_hwy),
                model=vehicle_label(v, fleet.fit_params(i)),
                fit_exact=bool(fleet.exact[i]),
            )
        )
    return tuple(out)


def error_summary(rows=None, key: str = "combined_mpge") -> dict:
    """Median, p90 of |error|, and the worst row of one error column [%] (``key`` from ``LabelCheckRow.error_pct``)."""
    rows = label_check() if rows is None else rows
    if not rows:
        return {"count": 0, "median_pct": None, "p90_abs_pct": None, "worst": None}
    errors = np.array([r.error_pct[key] for r in rows])
    worst = int(np.argmax(np.abs(errors)))
    return {
        "count": len(rows),
        "median_pct": float(np.median(errors)),
        "median_abs_pct": float(np.median(np.abs(errors))),
        "p90_abs_pct": float(np.percentile(np.abs(errors), 90)),
        "worst": {"vehicle_id": rows[worst].vehicle_id, "name": rows[worst].name, "error_pct": float(errors[worst])},
    }


def implied_usable_kwh(vehicle: Vehicle, fueleconomy_row: dict) -> float | None:
    """Usable energy the printed label implies: range × combined label kWh/100 mi / 100 × η_chrg [kWh].

    Label range = usable / adjusted DC combined, and label kWh/100 mi = adjusted DC / η_chrg, so
    usable = range × kWh/100 mi × η / 100. An estimate (EPA rounds range and kWh/100 mi), for a
    what-if on a vehicle whose usable energy is not published, not a measurement.
    """
    rng, kwh = fueleconomy_row.get("range_mi"), fueleconomy_row.get("comb_kwh_per_100mi")
    if not (rng and kwh and math.isfinite(rng) and math.isfinite(kwh)):
        return None
    return rng * kwh / 100.0 * vehicle.charge_efficiency
