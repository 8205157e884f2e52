"""Plotly figures of the real-world-logs page: core results in, (figure, data frame) out.

No physics here: the numbers come from ``willans_core.logfit`` and ``logplot`` through ``ui.logs_view``.
Titles and legends that hold a file name get it through ``ui.text.chart`` from the caller (Plotly reads its
text as HTML). Colours follow ``ui.figures``: measured in grey, model in blue, propel orange, brake green.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ui import text
from ui.figures import COLORS, style

MEASURED = "#A8A8A8"
HVAC = COLORS["accessory"]
PHASE_LABELS = ("standing seconds", "propelling seconds", "braking seconds")
PHASE_COLORS = (COLORS["idle"], COLORS["propel"], COLORS["brake"])


def power_over_time(view, title: str):
    """Measured and predicted battery power over a trip, with the measured HVAC power and the speed."""
    pts = view.points
    df = pd.DataFrame(
        {
            "time_s": pts["time_s"],
            "speed_kmh": view.speed_kmh,
            "measured_battery_kw": pts["battery_less_hvac_kw"] + pts["hvac_kw"],
            "predicted_battery_kw": pts["predicted_less_hvac_kw"] + pts["hvac_kw"],
            "hvac_kw": pts["hvac_kw"],
        }
    )
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, row_heights=[0.28, 0.72], vertical_spacing=0.04)
    fig.add_trace(
        go.Scatter(x=df.time_s, y=df.speed_kmh, name="speed [km/h]", line={"color": COLORS["speed"], "width": 1.2}),
        row=1,
        col=1,
    )
    fig.add_trace(
        go.Scatter(
            x=df.time_s, y=df.measured_battery_kw, name="measured P_bat [kW]", line={"color": MEASURED, "width": 2.4}
        ),
        row=2,
        col=1,
    )
    fig.add_trace(
        go.Scatter(
            x=df.time_s,
            y=df.predicted_battery_kw,
            name="predicted P_bat [kW]",
            line={"color": COLORS["model"], "width": 1.1},
        ),
        row=2,
        col=1,
    )
    fig.add_trace(
        go.Scatter(
            x=df.time_s, y=df.hvac_kw, name="measured HVAC [kW]", line={"color": HVAC, "width": 1.2, "dash": "dot"}
        ),
        row=2,
        col=1,
    )
    style(fig, title, None, None, height=560)  # the lower panel holds its axis title at a column's width
    fig.update_yaxes(title_text="speed [km/h]", rangemode="tozero", row=1, col=1)
    fig.update_yaxes(title_text="battery power [kW] (+ discharge)", row=2, col=1)
    fig.update_xaxes(title_text="time [s]", row=2, col=1)
    fig.update_layout(hovermode="x unified")
    return fig, df


def _willans_lines(fig, lines: dict, params_label: str) -> None:
    for part, color, slope in (("propel", COLORS["model"], "1/ME"), ("brake", COLORS["epa"], "ME·RF")):
        fig.add_trace(
            go.Scatter(
                x=lines[f"{part}_x_kw"],
                y=lines[f"{part}_y_kw"],
                mode="lines",
                line={"color": color, "width": 2.5},
                name=f"{params_label}: {part}, slope {slope}",
            )
        )


def willans_lines(lines: dict, title: str, params_label: str):
    """The bi-directional Willans line alone (the page before any trip is loaded), on the cloud's axes."""
    df = pd.DataFrame(
        {
            "tractive_kw": np.concatenate([lines["brake_x_kw"], lines["propel_x_kw"]]),
            "battery_less_hvac_kw": np.concatenate([lines["brake_y_kw"], lines["propel_y_kw"]]),
            "part": ["brake"] * len(lines["brake_x_kw"]) + ["propel"] * len(lines["propel_x_kw"]),
        }
    )
    fig = go.Figure()
    _willans_lines(fig, lines, params_label)
    style(fig, title, "tractive power P_TR [kW]", "P_bat − P_HVAC [kW]", height=420)
    return fig, df


def willans_cloud(view, title: str, params_label: str):
    """Each second's (P_TR, P_bat − P_HVAC) with the bi-directional Willans line of ``params_label`` over it."""
    pts = view.points
    df = pd.DataFrame(
        {
            "time_s": pts["time_s"],
            "tractive_kw": pts["tractive_kw"],
            "battery_less_hvac_kw": pts["battery_less_hvac_kw"],
            "phase": [PHASE_LABELS[int(p)].split()[0] for p in pts["phase"]],
        }
    )
    fig = go.Figure()
    for index, (label, color) in enumerate(zip(PHASE_LABELS, PHASE_COLORS, strict=True)):
        sel = pts["phase"] == index
        if not np.any(sel):
            continue
        fig.add_trace(
            go.Scatter(
                x=pts["tractive_kw"][sel],
                y=pts["battery_less_hvac_kw"][sel],
                mode="markers",
                name=label,
                marker={"color": color, "size": 5, "opacity": 0.45},
            )
        )
    _willans_lines(fig, view.lines, params_label)
    if view.cold_lines is not None:
        cold = view.cold_lines
        fig.add_trace(
            go.Scatter(
                x=np.concatenate([cold["brake_x_kw"], cold["propel_x_kw"]]),
                y=np.concatenate([cold["brake_y_kw"], cold["propel_y_kw"]]),
                mode="lines",
                line={"color": COLORS["model"], "width": 1.5, "dash": "dash"},
                name=f"the same, with this trip's mean cold term (+{view.cold_w / 1000:.2f} kW)",
            )
        )
    style(fig, title, "tractive power P_TR [kW]", "P_bat − P_HVAC [kW]", height=560)
    return fig, df


def cold_curve(curve: dict, marks: list[dict], reference_c: float, k_w_per_k: float, title: str):
    """The cold term's extra battery power against battery temperature, with each trip's mean."""
    df = pd.DataFrame({"battery_temperature_c": curve["temperature_c"], "extra_kw": curve["extra_kw"]})
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=df.battery_temperature_c,
            y=df.extra_kw,
            mode="lines",
            line={"color": COLORS["model"], "width": 2.5},
            name=f"k_cold·max({reference_c:g} °C − T, 0), k_cold = {k_w_per_k:.0f} W/K",
        )
    )
    if marks:
        fig.add_trace(
            go.Scatter(
                x=[m["temperature_c"] for m in marks],
                y=[m["extra_kw"] for m in marks],
                mode="markers",
                text=[text.chart(m["label"]) for m in marks],
                hovertemplate="%{text}<br>%{x:.1f} °C, %{y:.2f} kW<extra></extra>",
                marker={"color": COLORS["epa"], "size": 9, "symbol": "diamond"},
                name="trips (mean temperature and term)",
            )
        )
    style(fig, title, "battery temperature [°C]", "extra battery power [kW]", height=420)
    fig.update_yaxes(rangemode="tozero")
    return fig, df
