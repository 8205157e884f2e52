"""Every figure and table of the current view, for the HTML report and the figure ZIP."""

from __future__ import annotations

import math

import pandas as pd

from ui import figures, label_figures, label_view, model, text, uncertainty_view
from willans_core import TUNED_PARAMETERS, load_cycle
from willans_core.cold import cold_fit
from willans_core.label import vehicle_label
from willans_core.params import REGISTRY
from willans_core.units import MPS_PER_MPH
from willans_core.whatif import TORNADO_FRACTION, accessory_curve, tornado


def all_figures(vehicle, cycle, params) -> dict:
    """Name -> (figure, data frame) for the current vehicle, cycle and parameters."""
    out = {}
    vehicle_name, cycle_name = text.chart(vehicle.name), text.chart(cycle.name)  # Plotly reads its text as HTML
    epa_line, model_line = model.net_lines(vehicle, params)
    out["net_line"] = figures.net_line(epa_line, model_line, f"Net Willans line: {vehicle_name}")
    result = model.run(vehicle, cycle, params)
    traces, lines, points = model.bidirectional_inputs(result, vehicle, params)
    out["bidirectional"] = figures.bidirectional(
        traces, lines, points, f"Bi-directional Willans line: {vehicle_name} on {cycle_name}"
    )
    out["family"] = figures.family_heatmap(model.family(vehicle, params), params.as_dict())
    out["speed_trace"] = figures.speed_trace(cycle, cycle.speed_mps / MPS_PER_MPH)
    plot_traces = model.plot_traces(result)
    out["power_trace"] = figures.power_trace(plot_traces, f"Speed and battery power: {vehicle_name} on {cycle_name}")
    out["cumulative"] = figures.cumulative(plot_traces, f"Cumulative energy over {cycle_name}")
    out["sankey"] = figures.sankey(*model.sankey_args(result, cycle_name))
    out["efficiency"] = figures.efficiency(
        model.efficiency(vehicle, params), params.marginal_efficiency, "Powertrain efficiency"
    )
    sweeps = model.sweeps(vehicle, params)
    for name in TUNED_PARAMETERS:
        label, unit, factor = model.DISPLAY[name]
        out[f"sensitivity_{name}"] = figures.sensitivity(sweeps[name], getattr(params, name), label, factor, unit)
    out.update(uncertainty_view.report_figures(vehicle, params))  # issue 13
    out.update(label_report_figures(vehicle, params))
    return out


def _usable(vehicle):
    return vehicle.usable_kwh if math.isfinite(vehicle.usable_kwh) else None


def label_report_figures(vehicle, params) -> dict:
    """The Label & range page's tornado and range-per-accessory figures (the vehicle's own usable energy)."""
    usable = _usable(vehicle)
    rows = tornado(vehicle, params, usable_kwh=usable)
    curve = accessory_curve(vehicle, params, usable_kwh=usable)
    return {
        "label_tornado": label_figures.tornado(
            label_view.tornado_table(rows),
            usable is not None,
            TORNADO_FRACTION,
            f"±10 % of each input → Δ range: {text.chart(vehicle.name)}",
        ),
        "label_accessory_range": label_figures.accessory_range(
            curve, usable is not None, f"Label range against accessory load: {text.chart(vehicle.name)}"
        ),
    }


def label_items(vehicle, params) -> list:
    """The HTML report's "Label values and range" section: method, label table, cold-weather result."""
    result = vehicle_label(vehicle, params, usable_kwh=_usable(vehicle))
    items = [
        f"EPA label from the model's City and Highway energy ({result.method}; combined 55/45 on energy per mile; "
        f"kWh/100 mi at the wall plug with charging efficiency {result.charge_efficiency:.3f}). "
        + (
            "Range uses the thesis's usable energy."
            if result.range_mi is not None
            else "Usable energy unknown: no range."
        ),
        label_view.label_table(result),
    ]
    if label_view.has_cold_result(vehicle):
        fit = cold_fit(vehicle)
        items.append(
            f"20 °F FTP: {fit.cold_kwh_per_100mi:.1f} kWh/100 mi against the warm model's "
            f"{fit.warm_ftp_kwh_per_100mi:.1f} on FTP-75 ({fit.increase_pct:+.1f} %); fitted heating load "
            f"{fit.heating_w:.0f} W with the auto-fitted warm tuning ({fit.test.reason})."
        )
    return items


def tables(vehicle, cycle, params) -> dict:
    results = {cid: model.run(vehicle, load_cycle(cid), params) for cid in ("udds", "hwfet")}
    if cycle.cycle_id not in results:
        results[cycle.cycle_id] = model.run(vehicle, cycle, params)
    residuals = model.residuals_pct(vehicle, params)
    param_df = pd.DataFrame(
        [
            *((spec.display_label, spec.format_display(getattr(params, spec.name))) for spec in REGISTRY),
            ("City residual", f"{residuals['udds']:+.3f} %"),
            ("Highway residual", f"{residuals['hwfet']:+.3f} %"),
        ],
        columns=["parameter", "value"],
    )
    return {
        "parameters": param_df,
        "energy_table": model.energy_table(results),
        "transfer_function": model.transfer_table(vehicle, params),
        "uncertainty_intervals": uncertainty_view.report_table(vehicle, params),  # issue 13
        "label_values": label_view.label_table(vehicle_label(vehicle, params, usable_kwh=_usable(vehicle))),
    }
