"""Plotly figure builders of the Label & range page: core results in, (figure, data frame) out.

No physics here: every number comes from ``willans_core`` (label, whatif, label_check, cold); this
module arranges, labels and colours it, on the report template ``ui.figures`` registers. The data
frame is what the chart shows, for its CSV download.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from ui import figures as _figures  # noqa: F401  (registers the "willans" template as the default)
from ui import text

COLORS = {
    "baseline": "#1F77B4",
    "whatif": "#FF7F0E",
    "less": "#D62728",
    "more": "#2CA02C",
    "city": "#1F77B4",
    "highway": "#FF7F0E",
    "combined": "#2CA02C",
    "cap": "#1F77B4",
    "above": "#D62728",
    "below": "#9467BD",
    "current": "#D62728",
    "input_low": "#9ECAE1",
    "input_high": "#08519C",
    "other": "#7F7F7F",
}
PART_NAMES = {"city": "City", "highway": "Highway", "combined": "Combined"}


def _style(fig: go.Figure, title: str, x_title: str | None, y_title: str | None, height: int = 460) -> go.Figure:
    layout = {"title": {"text": title}, "height": height}
    if x_title:
        layout["xaxis"] = {"title": {"text": x_title}}
    if y_title:
        layout["yaxis"] = {"title": {"text": y_title}}
    fig.update_layout(layout)
    return fig


def label_compare(table: pd.DataFrame, title: str):
    """Baseline against what-if label MPGe, City / Highway / Combined (``ui.label_view.whatif_table``)."""
    df = table[table.quantity == "label MPGe"][["part", "baseline", "what-if", "Δ"]].reset_index(drop=True)
    fig = go.Figure()
    for column, key in (("baseline", "baseline"), ("what-if", "whatif")):
        fig.add_trace(
            go.Bar(
                x=df.part,
                y=df[column],
                name=column,
                marker_color=COLORS[key],
                text=df[column].round(1),
                textposition="outside",
                cliponaxis=False,
            )
        )
    fig.update_layout(barmode="group", yaxis={"rangemode": "tozero"})
    return _style(fig, title, None, "label MPGe", height=400), df


def tornado(table: pd.DataFrame, in_miles: bool, fraction: float, title: str):
    """Horizontal bars: Δ combined range for each input at (1 − f) and (1 + f) × its value.

    ``table`` is ``ui.label_view.tornado_table``; bars in miles when the usable energy is known,
    else in percent of range. The largest swing is at the top.
    """
    unit = "mi" if in_miles else "%"
    low_col, high_col = (
        ("delta_range_mi_low", "delta_range_mi_high") if in_miles else ("delta_range_pct_low", "delta_range_pct_high")
    )
    df = table.iloc[::-1].reset_index(drop=True)  # plotly draws the first row at the bottom
    labels = [f"{row.label}{' (clipped)' if row.clipped else ''}" for row in df.itertuples()]
    pct = round(100 * fraction)
    fig = go.Figure()
    sides = ((low_col, f"input −{pct} %", COLORS["input_low"]), (high_col, f"input +{pct} %", COLORS["input_high"]))
    for col, name, color in sides:
        values = df[col].astype(float)
        fig.add_trace(
            go.Bar(
                y=labels,
                x=values,
                orientation="h",
                name=name,
                marker_color=color,
                text=[f"{v:+.2f}" for v in values],
                textposition="outside",
                cliponaxis=False,
                customdata=np.stack([df.low_value if "low" in col else df.high_value, df.base_value], axis=-1),
                hovertemplate="%{y}: %{customdata[0]:.4g} (now %{customdata[1]:.4g})<br>Δ range %{x:+.2f} "
                + unit
                + "<extra></extra>",
            )
        )
    reach = float(np.nanmax(np.abs(df[[low_col, high_col]].to_numpy(dtype=float)))) or 1.0
    fig.update_layout(barmode="overlay", bargap=0.35, margin={"l": 200, "r": 40})
    fig.update_xaxes(range=[-1.3 * reach, 1.3 * reach])  # room for the value labels outside the bars
    fig.add_vline(x=0.0, line={"color": "#444", "width": 1})
    x_title = f"Δ combined label range [{unit}]"
    out = table[
        [
            "name",
            "label",
            "unit",
            "base_value",
            "low_value",
            "high_value",
            "clipped",
            low_col,
            high_col,
            "delta_kwh_per_100mi_low",
            "delta_kwh_per_100mi_high",
        ]
    ]
    return _style(fig, title, x_title, None, height=480), out


def accessory_range(curve, in_miles: bool, title: str):
    """Label range against accessory load, City / Highway / Combined, the current load marked.

    ``curve`` is ``willans_core.whatif.AccessoryCurve``; in miles when the usable energy is known,
    else in percent of the range at the current load.
    """
    values = curve.range_mi if in_miles else curve.range_pct
    per = curve.per_100w_mi if in_miles else curve.per_100w_pct
    unit = "mi" if in_miles else "%"
    df = pd.DataFrame({"accessory_w": curve.accessory_w})
    fig = go.Figure()
    for part in ("city", "highway", "combined"):
        df[f"{part}_range_{'mi' if in_miles else 'pct'}"] = values[part]
        fig.add_trace(
            go.Scatter(
                x=curve.accessory_w,
                y=values[part],
                mode="lines",
                line={"color": COLORS[part], "width": 3 if part == "combined" else 2},
                name=f"{PART_NAMES[part]}: {per[part]:+.2f} {unit} per +100 W",
            )
        )
    fig.add_vline(
        x=curve.current_accessory_w,
        line={"color": "#444", "dash": "dot"},
        annotation_text=f"now {curve.current_accessory_w:.0f} W",
        annotation_position="top right",
    )
    y_title = "label range [mi]" if in_miles else "label range vs now [%]"
    # The legend sits below the plot by the report template (ui.figures), with room made for it.
    return _style(fig, title, "accessory load [W]", y_title, height=480), df


def heating_bars(table: pd.DataFrame, current_id: str | None, title: str):
    """Fitted heating load of every vehicle with a 20 °F result (``ui.label_view.cold_fits_table``)."""
    df = table.sort_values("heating [W]").reset_index(drop=True)
    colors = [COLORS["current"] if vid == current_id else COLORS["baseline"] for vid in df["id"]]
    fig = go.Figure(
        go.Bar(
            y=df["vehicle"],
            x=df["heating [W]"],
            orientation="h",
            marker_color=colors,
            text=[
                f"{w:.0f} W · {inc:+.0f} %" for w, inc in zip(df["heating [W]"], df["cold vs warm [%]"], strict=True)
            ],
            textposition="outside",
            cliponaxis=False,
            hovertemplate="%{y}<br>heating %{x:.0f} W<extra></extra>",
        )
    )
    fig.update_layout(margin={"l": 300, "r": 40}, showlegend=False)
    fig.update_xaxes(range=[min(0.0, float(df["heating [W]"].min()) * 1.3), float(df["heating [W]"].max()) * 1.3])
    height = max(420, 26 * len(df) + 140)
    return _style(fig, title, "fitted extra load at 20 °F on FTP-75 [W]", None, height=height), df


def label_check_scatter(table: pd.DataFrame, current_id: str | None, title: str):
    """Model label against fueleconomy.gov's printed label, combined MPGe, coloured by how the label was made."""
    groups = (
        ("0.7 cap", COLORS["cap"], "printed = 0.7 × unadjusted"),
        ("above 0.7 (maker's 5-cycle tests)", COLORS["above"], "printed above 0.7 × (maker's 5-cycle tests)"),
        ("below 0.7 (label lowered by the maker)", COLORS["below"], "printed below 0.7 × (lowered by the maker)"),
    )
    fig = go.Figure()
    lo = float(min(table.label_combined_mpge.min(), table.model_combined_mpge.min())) * 0.95
    hi = float(max(table.label_combined_mpge.max(), table.model_combined_mpge.max())) * 1.05
    fig.add_trace(
        go.Scatter(x=[lo, hi], y=[lo, hi], mode="lines", line={"color": "#888", "dash": "dot"}, name="model = printed")
    )
    for method, color, name in groups:
        part = table[table.fueleconomy_method == method]
        fig.add_trace(
            go.Scatter(
                x=part.label_combined_mpge,
                y=part.model_combined_mpge,
                mode="markers",
                marker={"color": color, "size": 8, "opacity": 0.8},
                name=f"{name} ({len(part)})",
                text=[text.chart(name) for name in part["name"]],
                hovertemplate="%{text}<br>printed %{x:.0f}, model %{y:.1f} MPGe<extra></extra>",
            )
        )
    if current_id is not None and (table.vehicle_id == current_id).any():
        row = table[table.vehicle_id == current_id].iloc[0]
        fig.add_trace(
            go.Scatter(
                x=[row.label_combined_mpge],
                y=[row.model_combined_mpge],
                mode="markers",
                marker={"color": "rgba(0,0,0,0)", "size": 16, "line": {"color": "#000", "width": 2}},
                name="this vehicle",
            )
        )
    # The legend sits below the plot by the report template (ui.figures), with room made for it.
    df = table[
        [
            "vehicle_id",
            "name",
            "fueleconomy_gov_id",
            "label_combined_mpge",
            "model_combined_mpge",
            "error_combined_mpge_pct",
            "fueleconomy_method",
        ]
    ]
    return _style(fig, title, "fueleconomy.gov combined label [MPGe]", "model combined label [MPGe]", 520), df
