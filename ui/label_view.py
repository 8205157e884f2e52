"""What the Label & range page shows, computed by ``willans_core`` and shaped into tables.

No physics here: label values, what-ifs, the tornado, the accessory curve and the cold fits
all come from ``willans_core.label``, ``whatif``, ``label_check`` and ``cold``.
"""

from __future__ import annotations

import math

import pandas as pd
import streamlit as st

from willans_core.catalogue import catalogue_row, thesis_vehicle_ids_in_catalogue
from willans_core.cold import cold_fits, cold_test_for, cold_tests
from willans_core.label import LabelResult, label_from_unadjusted
from willans_core.label_check import implied_usable_kwh, label_check, match_fueleconomy

PARTS = (("city", "City"), ("highway", "Highway"), ("combined", "Combined"))


def label_table(result: LabelResult) -> pd.DataFrame:
    """City / Highway / Combined rows: unadjusted and label MPGe, label kWh/100 mi, range."""
    rows = []
    for key, name in PARTS:
        part = getattr(result, key)
        rows.append(
            {
                "": name,
                "unadjusted MPGe": part.unadjusted_mpge,
                "label MPGe": part.label_mpge,
                "label kWh/100 mi (wall plug)": part.label_kwh_per_100mi,
                "range [mi]": math.nan if part.range_mi is None else part.range_mi,
                "method": part.method,
            }
        )
    return pd.DataFrame(rows)


def whatif_table(result) -> pd.DataFrame:
    """Long form: one row per part and quantity (label MPGe, kWh/100 mi, range), baseline / what-if / Δ / Δ [%].

    Δ [%] of the range is the core's ``range_pct``, given even when the usable energy (and so the
    range in miles) is unknown.
    """
    deltas = result.deltas()
    rows = []
    for key, name in PARTS:
        base, new, d = getattr(result.baseline, key), getattr(result.changed, key), deltas[key]
        no_range = base.range_mi is None
        for quantity, b, n, delta, delta_pct in (
            (
                "label MPGe",
                base.label_mpge,
                new.label_mpge,
                d["label_mpge"],
                100.0 * d["label_mpge"] / base.label_mpge,
            ),
            (
                "label kWh/100 mi",
                base.label_kwh_per_100mi,
                new.label_kwh_per_100mi,
                d["label_kwh_per_100mi"],
                100.0 * d["label_kwh_per_100mi"] / base.label_kwh_per_100mi,
            ),
            (
                "range [mi]",
                math.nan if no_range else base.range_mi,
                math.nan if no_range else new.range_mi,
                math.nan if no_range else d["range_mi"],
                d["range_pct"],
            ),
        ):
            rows.append(
                {"part": name, "quantity": quantity, "baseline": b, "what-if": n, "Δ": delta, "Δ [%]": delta_pct}
            )
    return pd.DataFrame(rows)


def measured_label(vehicle, usable_kwh=None) -> LabelResult:
    """The label from EPA's own unadjusted City and Highway MPGe (no model), for comparison."""
    return label_from_unadjusted(
        vehicle.mpge("udds"), vehicle.mpge("hwfet"), charge_efficiency=vehicle.charge_efficiency, usable_kwh=usable_kwh
    )


def catalogue_id_of(vehicle) -> str | None:
    """The vehicle's catalogue id (itself, or a thesis vehicle's EPA row), or None (custom vehicles)."""
    if vehicle.vehicle_id.startswith("epa-"):
        return vehicle.vehicle_id
    return thesis_vehicle_ids_in_catalogue().get(vehicle.vehicle_id)


def printed_label(vehicle) -> dict | None:
    """fueleconomy.gov's row for the vehicle (by ``willans_core.label_check``'s rules), or None."""
    catalogue_id = catalogue_id_of(vehicle)
    if catalogue_id is None:
        return None
    from willans_core import load_vehicle

    row = catalogue_row(catalogue_id)
    return match_fueleconomy(load_vehicle(catalogue_id), row.get("epa_model", ""))


def implied_usable(vehicle) -> float | None:
    """Usable energy implied by the printed label (range × kWh/100 mi × η), or None."""
    row = printed_label(vehicle)
    return None if row is None else implied_usable_kwh(vehicle, row)


@st.cache_data(show_spinner=False)  # the page shows the running state (components.running)
def label_check_table() -> pd.DataFrame:
    """The model's label against fueleconomy.gov's for every matching catalogue vehicle (280 of 442)."""
    return pd.DataFrame([r.to_dict() for r in label_check()])


def tornado_table(rows) -> pd.DataFrame:
    return pd.DataFrame([r.to_dict() for r in rows])


def cold_tests_table() -> pd.DataFrame:
    """Every 20 °F FTP test with its unit check (used or excluded, and why)."""
    out = []
    for t in cold_tests():
        out.append(
            {
                "vehicle": t.name,
                "id": t.catalogue_id or "",
                "printed value": t.printed_value,
                "read as": t.reading or "",
                "cold kWh/100 mi": math.nan if t.cold_kwh_per_100mi is None else t.cold_kwh_per_100mi,
                "used": t.used,
                "why": t.reason,
            }
        )
    return pd.DataFrame(out)


@st.cache_data(show_spinner=False)  # the page shows the running state (components.running)
def cold_fits_table() -> pd.DataFrame:
    """Heating fits (auto-fitted warm tuning) of every vehicle with a confirmed 20 °F result."""
    return pd.DataFrame(
        [
            {
                "vehicle": f.name,
                "id": f.vehicle_id,
                "warm FTP model kWh/100 mi": f.warm_ftp_kwh_per_100mi,
                "cold kWh/100 mi": f.cold_kwh_per_100mi,
                "cold vs warm [%]": f.increase_pct,
                "heating [W]": f.heating_w,
                "usable kWh (label-implied)": math.nan if f.usable_kwh is None else f.usable_kwh,
                "warm FTP range [mi]": math.nan if f.warm_ftp_range_mi is None else f.warm_ftp_range_mi,
                "cold FTP range [mi]": math.nan if f.cold_range_mi is None else f.cold_range_mi,
            }
            for f in cold_fits()
        ]
    )


def has_cold_result(vehicle) -> bool:
    catalogue_id = catalogue_id_of(vehicle)
    if catalogue_id is None:
        return False
    try:
        cold_test_for(catalogue_id)
    except ValueError:
        return False
    return True
