"""Every figure and table of the current view, for the HTML report and the figure ZIP."""

from __future__ import annotations

import pandas as pd

from ui import figures, model
from willans_core import TUNED_PARAMETERS, load_cycle
from willans_core.params import REGISTRY
from willans_core.units import MPS_PER_MPH


def all_figures(vehicle, cycle, params) -> dict:
    """Name -> (figure, data frame) for the current vehicle, cycle and parameters."""
    out = {}
    epa_line, model_line = model.net_lines(vehicle, params)
    out["net_line"] = figures.net_line(epa_line, model_line, f"Net Willans line: {vehicle.name}")
    result = model.run(vehicle, cycle, params)
    traces, lines, points = model.bidirectional_inputs(result, vehicle, params)
    out["bidirectional"] = figures.bidirectional(
        traces, lines, points, f"Bi-directional Willans line: {vehicle.name} on {cycle.name}"
    )
    out["family"] = figures.family_heatmap(model.family(vehicle, params), params.as_dict())
    out["speed_trace"] = figures.speed_trace(cycle, cycle.speed_mps / MPS_PER_MPH)
    plot_traces = model.plot_traces(result)
    out["power_trace"] = figures.power_trace(plot_traces, f"Speed and battery power: {vehicle.name} on {cycle.name}")
    out["cumulative"] = figures.cumulative(plot_traces, f"Cumulative energy over {cycle.name}")
    out["sankey"] = figures.sankey(*model.sankey_args(result, cycle.name))
    out["efficiency"] = figures.efficiency(
        model.efficiency(vehicle, params), params.marginal_efficiency, "Powertrain efficiency"
    )
    sweeps = model.sweeps(vehicle, params)
    for name in TUNED_PARAMETERS:
        label, unit, factor = model.DISPLAY[name]
        out[f"sensitivity_{name}"] = figures.sensitivity(sweeps[name], getattr(params, name), label, factor, unit)
    return out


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
    }
