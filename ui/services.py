"""The pages' cached services: what the pages show, computed by ``willans_core`` and shaped into tables.

Pages call these; no page does arithmetic on physical quantities. Results are
plain core objects or pandas frames with units in the column names.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import streamlit as st

from ui import labels
from willans_core import (
    TUNED_PARAMETERS,
    FitError,
    autofit,
    epa_net_line,
    exact_fit_family,
    load_cycle,
    load_vehicle,
    model_net_line,
    simulate,
    vehicle_ids,
)
from willans_core.efficiency import efficiency_curves
from willans_core.epa import cycles_with_epa_data, epa_dc_wh_per_mi
from willans_core.flows import cumulative_wh, energy_flows
from willans_core.netline import CITY_HIGHWAY, epa_points, fit_line, model_points
from willans_core.params import REGISTRY
from willans_core.powertrain import willans_lines_kw
from willans_core.prediction import predict
from willans_core.sensitivity import default_sweep_values, sweep, transfer_function
from willans_core.units import MPS_PER_MPH

if TYPE_CHECKING:
    import pandas as pd


def display_table(registry=REGISTRY) -> dict[str, tuple[str, str, float]]:
    """How each tuned parameter of ``registry`` is shown: label, display unit, factor from SI to display."""
    return {p.name: (p.display_label, p.display_unit, p.display_factor) for p in registry if p.tuned}


#: How each tuned parameter is shown: label, display unit, factor from SI to display (from the registry).
DISPLAY = display_table()


def run(vehicle, cycle, params):
    """One simulation (fast: tens of microseconds, traces on demand)."""
    return simulate(vehicle, cycle, params)


def net_lines(vehicle, params):
    """(EPA line, model line) over City and Highway."""
    return epa_net_line(vehicle), model_net_line(vehicle, params)


def residuals_pct(vehicle, params) -> dict:
    """Model minus EPA net battery energy per mile, in percent of EPA, per cycle."""
    out = {}
    for cycle_id in CITY_HIGHWAY:
        model = float(simulate(vehicle, load_cycle(cycle_id), params).energies.battery_net_wh_per_mi)
        epa = epa_dc_wh_per_mi(vehicle, cycle_id)
        out[cycle_id] = (model - epa) / epa * 100.0
    return out


#: Rows of the energy table (Table 4.4 layout): label, tractive or battery, phase. The Tune panel draws the same rows.
ENERGY_ROWS = (
    ("net tractive energy", "tractive", "net"),
    ("propel tractive energy", "tractive", "propel"),
    ("brake tractive energy", "tractive", "brake"),
    ("regen tractive energy (routed to the motor)", "tractive", "regen"),
    ("propel battery energy", "battery", "propel"),
    ("regen battery energy", "battery", "brake"),
    ("idle accessory energy", "battery", "idle"),
    ("net battery energy", "battery", "net"),
)


def energy_table(results: dict) -> pd.DataFrame:
    """Table 4.4 layout: per-phase tractive and battery energy [Wh/mi] per cycle."""
    import pandas as pd  # where a frame is built (the Tune page's first run builds none)

    rows = []
    for label, kind, key in ENERGY_ROWS:
        row = {"quantity": label}
        for cycle_id, result in results.items():
            e = result.energies
            table = e.tractive_wh_per_mi if kind == "tractive" else e.battery_wh_per_mi
            row[f"{labels.cycle_label(cycle_id, result.cycle.name)} [Wh/mi]"] = float(table[key])
        rows.append(row)
    return pd.DataFrame(rows)


def bidirectional_inputs(result, vehicle, params):
    """Traces, Willans line points and cycle-average points for the bi-directional chart."""
    traces = result.traces
    p = traces["p_tractive_w"]
    lines = willans_lines_kw(params, float(p.min()), float(p.max()))
    e = result.energies
    points = [
        {
            "source": "model",
            "cycle": result.cycle.cycle_id,
            "tractive_kw": float(e.tractive_kw_cycle_avg),
            "battery_kw": float(e.battery_kw_cycle_avg),
        }
    ]
    epa = epa_dc_wh_per_mi(vehicle, result.cycle.cycle_id) if result.cycle.built_in else None
    if epa is not None:
        from willans_core.epa import battery_kw_cycle_avg

        points.append(
            {
                "source": "epa",
                "cycle": result.cycle.cycle_id,
                "tractive_kw": float(e.tractive_kw_cycle_avg),
                "battery_kw": battery_kw_cycle_avg(epa, result.cycle),
            }
        )
    return traces, lines, points


def plot_traces(result) -> dict:
    """Traces for the Plots page: speed in mph and cumulative energies."""
    traces = dict(result.traces)
    traces["speed_mph"] = traces["speed_mps"] / MPS_PER_MPH
    traces.update(cumulative_wh(result))
    return traces


def sankey_args(result, cycle_name: str) -> tuple[list, str, str]:
    """(flows, title, unit) for the energy-flow diagram."""
    flows_, unit = energy_flows(result)
    return flows_, f"Energy flow [{unit}]: {cycle_name}", unit


def efficiency(vehicle, params):
    return efficiency_curves(vehicle, params)


def sweeps(vehicle, params, points: int = 61) -> dict:
    """A sweep of each tuned parameter over its docs/METHOD.md §7 range."""
    return {name: sweep(vehicle, name, default_sweep_values(name, points), params) for name in TUNED_PARAMETERS}


def sweep_one(vehicle, params, name: str, points: int = 61):
    """The sweep of one tuned parameter over its docs/METHOD.md §7 range (:func:`sweeps` for one)."""
    return sweep(vehicle, name, default_sweep_values(name, points), params)


def family(vehicle, params):
    return exact_fit_family(vehicle, base=params)


def fit(vehicle, params, locks: dict, cycles=CITY_HIGHWAY):
    return autofit(vehicle, cycles=cycles, locks=locks, base=params)


@st.cache_resource(max_entries=512, show_spinner=False)
def opening_fit(vehicle):
    """Auto-fit with the vehicle's preset cutoff and limit, no locks (cached per vehicle): where a
    catalogue vehicle opens, instead of the middle-of-the-ranges preset."""
    return autofit(vehicle, with_family=False)


def transfer_table(vehicle, params) -> pd.DataFrame:
    import pandas as pd  # where a frame is built (the Tune page's first run builds none)

    rows = []
    for cycle_id in CITY_HIGHWAY:
        tf = transfer_function(vehicle, cycle_id, params)
        d = tf.derivatives(params)
        rows.append(
            {
                "cycle": labels.cycle_label(cycle_id),
                "P̄_TR+ [kW]": tf.propel_kw,
                "P̄_TR- [kW]": tf.brake_kw,
                "α": tf.alpha,
                "β": tf.beta,
                "capture ratio RF·α": tf.alpha * params.regen_fraction,
                "∂P/∂ME [kW per %]": d["marginal_efficiency"] / 100.0,
                "∂P/∂offset [W/W]": d["offset_w"] * 1000.0,
                "∂P/∂accessory [W/W]": d["accessory_w"] * 1000.0,
                "∂P/∂RF [kW per %]": d["regen_fraction"] / 100.0,
            }
        )
    return pd.DataFrame(rows)


def validation_rows(vehicle, params, cycle_ids_: list[str], extra_cycle=None) -> list[dict]:
    rows = []
    cycles = [load_cycle(c) for c in cycle_ids_]
    if extra_cycle is not None:
        cycles.append(extra_cycle)
    for cycle in cycles:
        pred = predict(vehicle, cycle, params)
        rows.append(
            {
                "cycle": cycle.cycle_id,
                "name": cycle.name,
                "predicted_wh_per_mi": pred.battery_wh_per_mi,
                "measured_wh_per_mi": pred.measured_wh_per_mi if pred.measured_wh_per_mi is not None else math.nan,
                "pct_diff": pred.pct_diff if pred.pct_diff is not None else math.nan,
            }
        )
    return rows


THREE_POINTS = ("udds", "hwfet", "us06")


def three_point_lines(vehicle, params):
    """(EPA line, model line, EPA has all three points) over City, Highway and the whole US06.

    The model line always has the three points; the EPA line has them where the vehicle has measured
    US06 data (its two parts combined by distance), else only City and Highway.
    """
    model_line = fit_line(model_points(vehicle, params, THREE_POINTS))
    have = [c for c in THREE_POINTS if c in cycles_with_epa_data(vehicle)]
    full = len(have) == len(THREE_POINTS)
    epa_line = fit_line(epa_points(vehicle, THREE_POINTS if full else CITY_HIGHWAY))
    return epa_line, model_line, full


def compare_row(vehicle) -> dict:
    """One vehicle's EPA net line, preset and auto-fit, for the Compare page (columns in words with units).

    The preset is thesis Table 4.6 for a thesis vehicle and the middle of the plausible ranges otherwise.
    A vehicle without an exact fit keeps its net line and gets empty fit columns.
    """
    epa = epa_net_line(vehicle)
    try:
        fit_ = autofit(vehicle, with_family=False)
        fitted, plausible = fit_.params, fit_.plausible
        worst = max(abs(r) for r in fit_.residual_pct.values())
        result = {
            "exact": "exact",
            "exact-implausible": "exact, outside the plausible ranges",
        }.get(fit_.status, f"no exact fit: the closest misses by {worst:.1f} %")
    except FitError as exc:
        fitted, plausible, result = None, False, f"no fit: {exc}"
    source = "thesis" if vehicle.thesis_values else ("custom" if vehicle.vehicle_id == "custom" else "EPA catalogue")

    def fit(name, factor=1.0):
        return math.nan if fitted is None else factor * getattr(fitted, name)

    return {
        "vehicle_id": vehicle.vehicle_id,
        "vehicle": vehicle.name,
        "source": source,
        "test mass [kg]": vehicle.test_mass_kg,
        "ME_net [%]": 100 * epa.marginal_efficiency_net,
        "offset_net [kW]": epa.offset_net_kw,
        "slope": epa.slope,
        "udds_tractive_kw": epa.points[0].tractive_kw,
        "udds_battery_kw": epa.points[0].battery_kw,
        "hwfet_tractive_kw": epa.points[1].tractive_kw,
        "hwfet_battery_kw": epa.points[1].battery_kw,
        "preset ME [%]": 100 * vehicle.preset.marginal_efficiency,
        "preset offset [W]": vehicle.preset.offset_w,
        "preset accessory load [W]": vehicle.preset.accessory_w,
        "preset RF [%]": 100 * vehicle.preset.regen_fraction,
        "fitted ME [%]": fit("marginal_efficiency", 100.0),
        "fitted offset [W]": fit("offset_w"),
        "fitted accessory load [W]": fit("accessory_w"),
        "fitted RF [%]": fit("regen_fraction", 100.0),
        "plausible fit": plausible,
        "fit result": result,
    }


@st.cache_data(show_spinner=False, max_entries=2000)
def _cached_compare_row(vehicle) -> dict:
    return compare_row(vehicle)


def compare_rows(vehicles) -> pd.DataFrame:
    """:func:`compare_row` of each vehicle (cached per vehicle: tens of milliseconds each the first time)."""
    import pandas as pd  # where a frame is built (the Tune page's first run builds none)

    return pd.DataFrame([_cached_compare_row(v) for v in vehicles])


def fleet_fits() -> pd.DataFrame:
    """Net lines, presets and auto-fits of the eight thesis vehicles."""
    return compare_rows([load_vehicle(vid) for vid in vehicle_ids()])


def compare_lines(df: pd.DataFrame, per_tonne: bool) -> list[dict]:
    """Net lines of the compared vehicles, optionally per tonne of test mass."""
    lines = []
    repeated = set(df["vehicle"][df["vehicle"].duplicated()])
    for _, row in df.iterrows():
        scale = 1000.0 / row["test mass [kg]"] if per_tonne else 1.0
        xs = np.array([row["udds_tractive_kw"], row["hwfet_tractive_kw"]]) * scale
        ys = np.array([row["udds_battery_kw"], row["hwfet_battery_kw"]]) * scale
        x_line = np.array([0.0, 1.15 * xs.max()])
        lines.append(
            {
                "name": f"{row['vehicle']} ({row['vehicle_id']})" if row["vehicle"] in repeated else row["vehicle"],
                "x": x_line,
                "y": row["slope"] * x_line + row["offset_net [kW]"] * scale,
                "points_x": xs,
                "points_y": ys,
                "points_label": [labels.cycle_label("udds"), labels.cycle_label("hwfet")],
            }
        )
    return lines


def net_line_by_regen_fraction(vehicle, params, fractions) -> pd.DataFrame:
    """The model net line's ME_net and offset_net at each regen fraction (the others held) [%, kW]."""
    import pandas as pd  # where a frame is built (the Tune page's first run builds none)

    result = sweep(vehicle, "regen_fraction", np.asarray(fractions, dtype=float), params)
    return pd.DataFrame(
        {
            "regen fraction RF [%]": 100 * result.values,
            "model ME_net [%]": 100 * result.marginal_efficiency_net,
            "model offset_net [kW]": result.offset_net_kw,
        }
    )
