"""Every figure and table of the current view, for the HTML report and the figure ZIP."""

from __future__ import annotations

import math

import pandas as pd

from ui import export, label_view, labels, page_figures, services, uncertainty_view
from willans_core.cold import cold_fit
from willans_core.label import vehicle_label
from willans_core.params import REGISTRY
from willans_core.whatif import WhatIf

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
    **{f"sensitivity_{name}": f"Sensitivity to the {services.DISPLAY[name][0]}" for name in services.DISPLAY},
    "parameters": "Parameters",
    "energy_table": "Energy by phase (Table 4.4 layout)",
    "transfer_function": "Transfer function (Eq. 4.3) and derivatives (Eq. 4.5–4.8)",
    "label_values": "Label values and range",
    "tornado": "Label range: ±10 % of each input",
    "accessory_range": "Label range against the accessory load",
    "tractive_split": "Tractive energy by phase",
    "learn_willans_line": "A Willans line (the thesis's first example)",
    "learn_net_line": "The EPA net Willans line",
    "validation": "Predicted and measured energy",
    "netline_3pt": "Three-point net Willans line",
    "uncertainty_cloud": "Uncertainty: the family of exact fits within EPA's spread",
    "uncertainty_net_line": "Uncertainty: the net line's band",
    "uncertainty_correlation": "Uncertainty: correlations",
    "prediction_intervals": "Predictions with their uncertainty",
    "logs": "Real-world logs",
    "logs_trips": "Real-world logs: each trip, measured and predicted",
    "logs_power": "Real-world logs: battery power over the trip",
    "logs_willans": "Real-world logs: each second on the bi-directional Willans line",
    "logs_params": "Real-world logs: the fit's parameters, intervals and the EPA Auto-fit",
    "logs_loo": "Real-world logs: leave one trip out",
    "logs_excluded": "Real-world logs: trips left out of the fit",
    "logs_cold": "Real-world logs: the cold term",
}


def heading(name: str) -> str:
    """The readable heading of a figure or table of the report."""
    return HEADINGS.get(name, name.replace("_", " ").capitalize())


def all_figures(vehicle, cycle, params) -> dict:
    """Name -> (figure, data frame): every page's figures for this view (``ui.page_figures``), as the pages draw them."""
    return page_figures.view(vehicle, cycle, params)


def _usable(vehicle):
    return vehicle.usable_kwh if math.isfinite(vehicle.usable_kwh) else None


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
    residuals = services.residuals_pct(vehicle, params)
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
        "energy_table": page_figures.energy_table(vehicle, cycle, params),
        "transfer_function": services.transfer_table(vehicle, params),
        "uncertainty_intervals": uncertainty_view.report_table(vehicle, params),
        "label_values": label_view.label_table(vehicle_label(vehicle, params, usable_kwh=_usable(vehicle))),
    }


def html(vehicle, cycle, params, logs: dict | None = None) -> str:
    """The one-file HTML report: parameters, tables and every figure under readable headings.

    ``logs`` (``ui.logs_view.report_content()``, when trips are loaded) adds the Real-world logs page's
    summary, tables and figures at the end.
    """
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
    if logs:
        sections.append((heading("logs"), list(logs["lines"])))
        sections += [(heading(name), [df]) for name, df in logs["tables"].items()]
        sections += [(heading(name), [fig]) for name, (fig, _df) in logs["figures"].items()]
    return export.html_report(f"Willans EV Lab report: {vehicle.name} on {cycle.name}", sections)


#: The what-if of no change, which Label & range shows until an input is set.
NO_CHANGE = WhatIf()


def zip_figures(
    vehicle, cycle, params, *, usable_kwh="vehicle", whatif=NO_CHANGE, compare_vehicles=None, charge_efficiency=0.88
) -> dict:
    """Every chart a user can see on any page for this view, by the name the page gives it: the ZIP's contents.

    The view's pages (``all_figures``: the Tune panel's four charts, Learn, Vehicle & cycle, Plots, Validate, the
    uncertainty block, Label & range), the catalogue's charts on Label & range, Compare's net lines (of
    ``compare_vehicles``, the vehicles chosen there; by default the page's, the thesis vehicles; per tonne as
    ``compare_netlines_per_tonne``) and Fleet's over the whole catalogue at ``charge_efficiency``. Label & range's charts are drawn with its
    inputs: ``usable_kwh`` (None: unknown; by default the vehicle's own) and the what-if ``whatif`` (None: a
    refused input, so the page draws none; by default the what-if of no change the page opens with). The Real-world
    logs page's figures, when trips are loaded, are the Report page's to add (``ui.logs_view.report_content``).
    """
    from willans_core import ParameterError, load_vehicle, vehicle_ids
    from willans_core.fleet import fleet_results
    from willans_core.whatif import whatif_label

    usable = _usable(vehicle) if usable_kwh == "vehicle" else usable_kwh
    try:
        label_whatif = None if whatif is None else whatif_label(vehicle, params, whatif, usable_kwh=usable)
    except ParameterError:  # the page says why and draws no what-if
        label_whatif = None
    pages = tuple(page for page in page_figures.VIEW_PAGES if page is not page_figures.label)
    out = page_figures.view(vehicle, cycle, params, pages)
    label = page_figures.label(vehicle, cycle, params, usable_kwh=usable, whatif=label_whatif)
    out.update({name: label[name] for name in label})
    fleet_marked = page_figures.label_fleet(vehicle, cycle, params)
    out.update({name: fleet_marked[name] for name in fleet_marked})
    compared = compare_vehicles or [load_vehicle(vid) for vid in vehicle_ids()] + (
        [] if vehicle.vehicle_id in vehicle_ids() else [vehicle]
    )
    out["compare_netlines"] = page_figures.compare(compared)["compare_netlines"]
    out["compare_netlines_per_tonne"] = page_figures.compare(compared, per_tonne=True)["compare_netlines"]
    fleet = page_figures.fleet(pd.DataFrame(fleet_results(charge_efficiency=charge_efficiency).columns()))
    out.update({name: fleet[name] for name in fleet})
    return out
