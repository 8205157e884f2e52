"""Every figure and table of the current view, for the HTML report and the figure ZIP."""

from __future__ import annotations

import math

import pandas as pd

from ui import export, figures, label_figures, label_view, labels, model, text, uncertainty_view
from willans_core import TUNED_PARAMETERS, load_cycle
from willans_core.cold import cold_fit
from willans_core.label import vehicle_label
from willans_core.params import REGISTRY
from willans_core.units import MPS_PER_MPH
from willans_core.whatif import TORNADO_FRACTION, WhatIf, accessory_curve, tornado

#: Headings of the report's figures and tables, in words (never the file-name slugs).
HEADINGS = {
    "uncertainty_intervals": "Uncertainty: 90 % intervals from EPA's test-to-test spread",
    "net_line": "Net Willans line (EPA and model)",
    "bidirectional": "Bi-directional Willans line",
    "family": "Family of exact fits",
    "speed_trace": "Speed trace",
    "power_trace": "Speed and battery power",
    "cumulative": "Cumulative energy",
    "sankey": "Energy flow",
    "efficiency": "Powertrain efficiency",
    **{f"sensitivity_{name}": f"Sensitivity to the {model.DISPLAY[name][0]}" for name in TUNED_PARAMETERS},
    "parameters": "Parameters",
    "energy_table": "Energy by phase (Table 4.4 layout)",
    "transfer_function": "Transfer function (Eq. 4.3) and derivatives (Eq. 4.5–4.8)",
    "label_values": "Label values and range",
    "label_tornado": "Label range: ±10 % of each input",
    "label_accessory_range": "Label range against the accessory load",
}


def heading(name: str) -> str:
    """The readable heading of a figure or table of the report."""
    return HEADINGS.get(name, name.replace("_", " ").capitalize())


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
    out["cumulative"] = figures.cumulative(plot_traces, f"Cumulative energy: {vehicle_name} on {cycle_name}")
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
            ("City residual", labels.signed_pct(residuals["udds"], 3)),
            ("Highway residual", labels.signed_pct(residuals["hwfet"], 3)),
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


#: Pages (and figures) that do not depend on the current vehicle, cycle or parameters.
VIEW_INDEPENDENT_PAGES = ("compare", "fleet", "learn/willans_line")


def html(vehicle, cycle, params) -> str:
    """The one-file HTML report: parameters, tables and every figure under readable headings."""
    figs = all_figures(vehicle, cycle, params)
    tabs = tables(vehicle, cycle, params)
    sections = [
        (heading("parameters"), [tabs["parameters"], export.params_json(params, vehicle.vehicle_id, significant=10)]),
        (heading("energy_table"), [tabs["energy_table"]]),
        (heading("transfer_function"), [tabs["transfer_function"]]),
        (heading("uncertainty_intervals"), [tabs["uncertainty_intervals"]]),
        (heading("label_values"), label_items(vehicle, params)),
    ]
    sections += [(heading(name), [fig]) for name, (fig, _df) in figs.items()]
    return export.html_report(f"Willans EV Lab report: {vehicle.name} on {cycle.name}", sections)


def page_figures(vehicle, cycle, params, *, view_independent: bool = True) -> dict:
    """Every figure every page draws for this view: "page/name" -> (figure, data frame).

    The figure-rendering test draws these in a browser and checks their ticks and text boxes;
    the calls are the ones the pages make. ``view_independent=False`` leaves out the pages of
    ``VIEW_INDEPENDENT_PAGES`` (the same for every view).
    """
    from willans_core import cycle_ids, epa_net_line
    from willans_core.efficiency import willans_efficiency, willans_input_w
    from willans_core.fleet import fleet_results

    out = {f"report/{name}": item for name, item in all_figures(vehicle, cycle, params).items()}
    out["tune/family_offset"] = figures.family_heatmap(model.family(vehicle, params), params.as_dict(), "offset_w")
    result = model.run(vehicle, cycle, params)
    if result.energies.distance_m > 0:
        split = result.energies.tractive_wh_per_mi
        out["vehicle/tractive_split"] = figures.tractive_split(
            {
                "propel": float(split["propel"]),
                "brake": float(split["brake"]),
                "regen (to motor)": float(split["regen"]),
                "net": float(split["net"]),
            }
        )
    if cycle.cycle_id in ("udds", "ftp75"):
        out["plots/power_trace_505"] = figures.power_trace(
            model.plot_traces(result), f"Speed and battery power: {vehicle.name} on {cycle.name}", (0, 505)
        )
    extra = None if cycle.built_in else cycle
    rows = model.validation_rows(vehicle, params, cycle_ids(), extra)
    out["validate/validation"] = figures.validation_bars(rows, f"Predicted and measured DC energy: {vehicle.name}")
    epa_line, model_line, _full = model.three_point_lines(vehicle, params)
    out["validate/netline_3pt"] = figures.net_line(epa_line, model_line, "Three-point net Willans line (least squares)")
    out["learn/net_line"] = figures.learn_net_line(epa_net_line(vehicle), f"The EPA net Willans line: {vehicle.name}")
    current = label_view.catalogue_id_of(vehicle)
    out["label/heating"] = label_figures.heating_bars(
        label_view.cold_fits_table(), current, "Fitted heating load at 20 °F, every vehicle with a result"
    )
    out["label/label_check"] = label_figures.label_check_scatter(
        label_view.label_check_table(), current, "Combined label: model against fueleconomy.gov"
    )
    if not view_independent:
        return out
    df = model.fleet_fits()
    out["compare/netlines"] = figures.compare_lines(model.compare_lines(df, False), False)
    out["compare/netlines_per_tonne"] = figures.compare_lines(model.compare_lines(df, True), True)
    fleet = pd.DataFrame(fleet_results(charge_efficiency=0.88).columns())
    plot = fleet.assign(me_net_pct=100 * fleet.marginal_efficiency_net, fit_me_pct=100 * fleet.fit_marginal_efficiency)
    out["fleet/netlines"] = figures.fleet_scatter(
        plot, "offset_net_kw", "me_net_pct", "make", "EPA net Willans lines", "offset_net [kW]", "ME_net [%]"
    )
    out["fleet/fits"] = figures.fleet_scatter(
        plot,
        "fit_offset_w",
        "fit_me_pct",
        "fit_class_text",
        "Auto-fit: ME against offset (× = not plausible)",
        "fitted offset [W]",
        "fitted ME [%]",
    )
    import numpy as np

    p_out = np.linspace(0.0, 20.0, 200)
    out["learn/willans_line"] = figures.primer(
        p_out, willans_input_w(p_out, 2.5, 1.0), willans_efficiency(p_out, 2.5, 1.0), 2.5, 1.0
    )
    return out


#: page_figures keys whose chart the page names otherwise (components.chart's name, which is its file's stem).
_PAGE_NAMES = {"report/label_tornado": "tornado", "report/label_accessory_range": "accessory_range"}
#: Pages whose charts carry the page's name as a prefix (learn_net_line, compare_netlines, fleet_fits).
_PREFIXED = ("learn", "compare", "fleet")


#: The what-if of no change, which Label & range shows until an input is set.
NO_CHANGE = WhatIf()


def zip_figures(vehicle, cycle, params, *, usable_kwh=None, whatif=NO_CHANGE, compare_vehicles=None) -> dict:
    """Every chart a user can see on any page for this view, by the name the page gives it: the ZIP's contents.

    The Tune panel's four charts, every page's Streamlit charts (page_figures), the uncertainty block's, and the
    charts that depend on a page's own inputs drawn with those inputs: Label & range's tornado and range per
    accessory load with ``usable_kwh``, its what-if label with ``whatif`` (None: a refused input, so the page
    draws none; by default the what-if of no change the page opens with), Compare's net lines with
    ``compare_vehicles`` (the vehicles chosen there).
    """
    out = {}
    for key, item in page_figures(vehicle, cycle, params).items():
        page, name = key.split("/", 1)
        out[_PAGE_NAMES.get(key, f"{page}_{name}" if page in _PREFIXED else name)] = item
    out.update(uncertainty_view.more_figures(vehicle, params))
    if usable_kwh is not None:
        rows = tornado(vehicle, params, usable_kwh=usable_kwh)
        curve = accessory_curve(vehicle, params, usable_kwh=usable_kwh)
        out["tornado"] = label_figures.tornado(
            label_view.tornado_table(rows),
            True,
            TORNADO_FRACTION,
            f"What ±10 % of each input is worth: {text.chart(vehicle.name)}",
        )
        out["accessory_range"] = label_figures.accessory_range(
            curve, True, f"Label range against accessory load: {text.chart(vehicle.name)}"
        )
    if whatif is not None:
        from willans_core.whatif import whatif_label

        table = label_view.whatif_table(whatif_label(vehicle, params, whatif, usable_kwh=usable_kwh))
        out["whatif_label"] = label_figures.label_compare(
            table, f"Label MPGe, baseline and what-if: {text.chart(vehicle.name)}"
        )
    if compare_vehicles:
        df = model.compare_rows(compare_vehicles)
        out["compare_netlines"] = figures.compare_lines(model.compare_lines(df, False), False)
        out["compare_netlines_per_tonne"] = figures.compare_lines(model.compare_lines(df, True), True)
    return out
