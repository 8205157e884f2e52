"""Plotly figure builders: core results in, (figure, data frame) out.

No physics here: every number comes from ``willans_core``; this module only
arranges, labels and colours it. The data frame is what the chart shows,
for its CSV download. Colours are the same on every chart: EPA vs model,
propel vs brake.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go
import plotly.io as pio
from plotly import colors as px_colors
from plotly.subplots import make_subplots

from ui import labels, text

COLORS = {
    "epa": "#D62728",
    "model": "#1F77B4",
    "propel": "#FF7F0E",
    "brake": "#2CA02C",
    "idle": "#7F7F7F",
    "accessory": "#9467BD",
    "loss": "#8C564B",
    "speed": "#17BECF",
    "plausible": "#2CA02C",
}
PHASE_NAMES = {0: "idle", 1: "propel", 2: "brake"}
#: Enough distinct colours for every make of the EPA catalogue (37) without repeats.
FLEET_PALETTE = px_colors.qualitative.Alphabet + px_colors.qualitative.Dark24
FONT = {"family": "Arial, Helvetica, sans-serif", "size": 14, "color": "#222"}
#: The band across the figure's top that Plotly's toolbar (the modebar, top right, shown on hover) takes
#: [px]: titles start below it, so the toolbar never covers a title or subtitle however long it is.
MODEBAR_PX = 30
#: Top margins [px]: the toolbar's band, then the title (17 px) and, when there is one, the subtitle (13 px).
TOP_MARGIN_PX = MODEBAR_PX + 70
TOP_MARGIN_NO_SUBTITLE_PX = MODEBAR_PX + 48
#: Legends below the plot, at the foot of the figure (the bottom margin grows to hold them).
LEGEND_BELOW = {
    "orientation": "h",
    "xref": "container",
    "x": 0.0,
    "xanchor": "left",
    "yref": "container",
    "y": 0.0,
    "yanchor": "bottom",
    "entrywidthmode": "pixels",
}


def _template() -> go.layout.Template:
    """The report look, built once: white background, readable fonts, framed axes with light grids.

    Titles sit 12 px in from the left edge, below the toolbar's band (MODEBAR_PX), with the vehicle and
    cycle as a subtitle beneath (a long title is never clipped by a narrow column); legends sit below the plot, where the figure's
    bottom margin grows to hold them; axes grow their margins to hold tick labels and titles.
    """
    template = go.layout.Template(pio.templates["plotly_white"])
    template.layout.update(
        font=FONT,
        paper_bgcolor="white",
        plot_bgcolor="white",
        margin={"l": 16, "r": 24, "t": TOP_MARGIN_PX, "b": 16, "autoexpand": True},
        legend=LEGEND_BELOW,
        title={
            "x": 0.0,
            "xanchor": "left",
            "xref": "container",
            "y": 1.0,
            "yanchor": "top",
            "yref": "container",
            "pad": {"l": 12, "t": MODEBAR_PX + 4},
            "font": {"size": 17},
            "subtitle": {"font": {"size": 13, "color": "#555"}},
        },
    )
    axis = {
        "showline": True,
        "linecolor": "#444",
        "mirror": True,
        "gridcolor": "#e5e5e5",
        "zerolinecolor": "#bbb",
        "automargin": True,
        "title": {"standoff": 8},
    }
    template.layout.xaxis.update(axis, ticklabelstandoff=4)
    template.layout.yaxis.update(axis)
    return template


# Applying a template per figure costs tens of milliseconds; as the default it costs nothing. Importing Streamlit
# makes its own template plotly's default, so it is imported first: whatever imports this module and Streamlit, in
# either order, builds figures on the report look.
import streamlit  # noqa: E402, F401

pio.templates["willans"] = _template()
pio.templates.default = "willans"


def style(
    fig: go.Figure,
    title: str,
    x_title: str | None = None,
    y_title: str | None = None,
    height: int = 460,
    subtitle: str | None = None,
):
    """Title (and subtitle), height and axis titles (with units) on the report template.

    A title of the form "What: which vehicle on which cycle" is shown as the title "What" over the
    subtitle "which vehicle on which cycle", unless a subtitle is given.
    """
    if subtitle is None and ": " in title:
        title, subtitle = title.split(": ", 1)
    layout = {"title": {"text": title, "subtitle": {"text": subtitle or ""}}, "height": height}
    if not subtitle:
        layout["margin"] = {"t": TOP_MARGIN_NO_SUBTITLE_PX}  # no subtitle line to make room for
    if x_title:
        layout["xaxis"] = {"title": {"text": x_title}}
    if y_title:
        layout["yaxis"] = {"title": {"text": y_title}}
    fig.update_layout(layout)
    return fig


# ---- vehicle & cycle ----------------------------------------------------------------------------------------------


def speed_trace(cycle, speed_mph: np.ndarray):
    df = pd.DataFrame({"time_s": cycle.time_s, "speed_mph": speed_mph})
    fig = go.Figure(
        go.Scatter(x=df.time_s, y=df.speed_mph, mode="lines", line={"color": COLORS["speed"]}, name="speed")
    )
    style(fig, f"Speed trace: {text.chart(cycle.name)}", "time [s]", "speed [mph]", height=380)
    return fig, df


def tractive_split(rows: dict):
    """Bar chart of tractive energy per mile: propel, brake, net [Wh/mi]."""
    df = pd.DataFrame({"quantity": list(rows), "wh_per_mi": list(rows.values())})
    colors = [COLORS["propel"], COLORS["brake"], COLORS["brake"], COLORS["model"]][: len(df)]
    fig = go.Figure(go.Bar(x=df.quantity, y=df.wh_per_mi, marker_color=colors, text=df.wh_per_mi.round(1)))
    style(fig, "Tractive energy split", None, "energy [Wh/mi]", height=360)
    return fig, df


# ---- net Willans line ---------------------------------------------------------------------------------------------


def _line_xy(line, x_max: float):
    x = np.array([0.0, x_max])
    return x, line.battery_kw(x)


def net_line(epa, model, title: str = "Net Willans line"):
    """EPA points and line against the model points and line [kW]."""
    x_max = 1.15 * max(p.tractive_kw for p in (*epa.points, *model.points))
    fig = go.Figure()
    rows = []
    for key, line in (("epa", epa), ("model", model)):
        label = "EPA" if key == "epa" else "Model"
        x, y = _line_xy(line, x_max)
        fig.add_trace(
            go.Scatter(
                x=x,
                y=y,
                mode="lines",
                line={"color": COLORS[key], "dash": "solid" if key == "epa" else "dash", "width": 2},
                name=f"{label} line: P_bat = {line.slope:.4f}·P_TR + {line.offset_net_kw:.3f} kW "
                f"(ME_net {100 * line.marginal_efficiency_net:.2f} %)",
            )
        )
        fig.add_trace(
            go.Scatter(
                x=[p.tractive_kw for p in line.points],
                y=[p.battery_kw for p in line.points],
                mode="markers+text",
                marker={"color": COLORS[key], "size": 12, "symbol": "circle" if key == "epa" else "x"},
                text=[labels.cycle_label(p.cycle) for p in line.points],
                textposition="top left" if key == "epa" else "bottom right",
                name=f"{label} points",
            )
        )
        for p in line.points:
            rows.append({"source": key, "cycle": p.cycle, "tractive_kw": p.tractive_kw, "battery_kw": p.battery_kw})
    style(
        fig, title, "cycle-average net tractive power P_TR [kW]", "cycle-average battery power P_bat [kW]", height=520
    )
    df = pd.DataFrame(rows)
    for key, line in (("epa", epa), ("model", model)):
        df.loc[df.source == key, "slope"] = line.slope
        df.loc[df.source == key, "offset_net_kw"] = line.offset_net_kw
        df.loc[df.source == key, "marginal_efficiency_net"] = line.marginal_efficiency_net
    return fig, df


def bidirectional(traces: dict, lines: dict, avg_points: list[dict], title: str):
    """Per-second operating points with both Willans lines and the cycle averages [kW].

    ``lines`` holds arrays ``propel_x_kw, propel_y_kw, brake_x_kw, brake_y_kw``
    computed by the core; ``avg_points`` the cycle-average points.
    """
    phase = traces["phase"]
    counted = traces["counted"]
    df = pd.DataFrame(
        {
            "time_s": traces["time_s"],
            "tractive_kw": traces["p_tractive_w"] / 1000.0,
            "battery_kw": traces["p_battery_w"] / 1000.0,
            "phase": [PHASE_NAMES[int(p)] for p in phase],
            "counted": counted,
        }
    )
    fig = go.Figure()
    for name in ("propel", "brake"):
        sel = df[(df.phase == name) & df.counted]
        fig.add_trace(
            go.Scatter(
                x=sel.tractive_kw,
                y=sel.battery_kw,
                mode="markers",
                marker={"color": COLORS[name], "size": 7, "opacity": 0.5, "line": {"width": 0.5, "color": "#333"}},
                name=f"{name} seconds",
            )
        )
    fig.add_trace(
        go.Scatter(
            x=lines["propel_x_kw"],
            y=lines["propel_y_kw"],
            mode="lines",
            line={"color": COLORS["propel"], "width": 1.5},
            name="propel Willans line (slope 1/ME)",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=lines["brake_x_kw"],
            y=lines["brake_y_kw"],
            mode="lines",
            line={"color": COLORS["brake"], "width": 1.5},
            name="brake Willans line (slope RF·ME)",
        )
    )
    for point in avg_points:
        fig.add_trace(
            go.Scatter(
                x=[point["tractive_kw"]],
                y=[point["battery_kw"]],
                mode="markers",
                marker={"color": COLORS[point["source"]], "size": 14, "symbol": "diamond", "line": {"color": "white"}},
                name=f"{ {'epa': 'EPA', 'model': 'Model'}[point['source']] } cycle average "
                f"({labels.cycle_label(point['cycle'])})",
            )
        )
    style(fig, title, "tractive power P_TR [kW]", "battery power P_bat [kW]", height=560)
    return fig, df


def plausible_outline(me_pct, rf_pct, family, name: str) -> go.Contour:
    """The outline of a family of exact fits' plausible region over its (ME, RF) grid [%]."""
    return go.Contour(
        x=me_pct,
        y=rf_pct,
        z=family.plausible.T.astype(float),
        contours={"start": 0.5, "end": 0.5, "size": 1, "coloring": "none"},
        line={"color": COLORS["plausible"], "width": 3},
        showscale=False,
        hoverinfo="skip",
        name=name,
        showlegend=True,
    )


def family_heatmap(family, current: dict, color_by: str = "accessory_w"):
    """The exact fits over (ME, RF): colour = offset or accessory; plausible region outlined."""
    me = family.marginal_efficiency * 100.0
    rf = family.regen_fraction * 100.0
    z = getattr(family, color_by)
    label = {"accessory_w": "accessory load [W]", "offset_w": "offset [W]"}[color_by]
    shown = np.where(family.plausible, z, np.nan)
    fig = go.Figure()
    fig.add_trace(
        go.Heatmap(
            x=me,
            y=rf,
            z=z.T,
            colorscale="Greys",
            showscale=False,
            opacity=0.35,
            hovertemplate="ME %{x:.2f} %<br>RF %{y:.1f} %<br>" + label + " %{z:.0f}<extra>not plausible</extra>",
            name="all exact fits",
        )
    )
    fig.add_trace(
        go.Heatmap(
            x=me,
            y=rf,
            z=shown.T,
            colorscale="Viridis",
            colorbar={"title": {"text": label}},
            hovertemplate="ME %{x:.2f} %<br>RF %{y:.1f} %<br>" + label + " %{z:.0f}<extra>plausible</extra>",
            name="plausible exact fits",
        )
    )
    fig.add_trace(plausible_outline(me, rf, family, "plausible region"))
    fig.add_trace(
        go.Scatter(
            x=[current["marginal_efficiency"] * 100.0],
            y=[current["regen_fraction"] * 100.0],
            mode="markers",
            marker={"symbol": "star", "size": 18, "color": COLORS["epa"], "line": {"color": "white", "width": 1}},
            name="current ME, RF",
        )
    )
    style(fig, "Family of exact fits to EPA City and Highway", "marginal efficiency ME [%]", "regen fraction RF [%]")
    mm, rr = np.meshgrid(family.marginal_efficiency, family.regen_fraction, indexing="ij")
    df = pd.DataFrame(
        {
            "marginal_efficiency": mm.ravel(),
            "regen_fraction": rr.ravel(),
            "offset_w": family.offset_w.ravel(),
            "accessory_w": family.accessory_w.ravel(),
            "plausible": family.plausible.ravel(),
        }
    )
    return fig, df


# ---- plots page ---------------------------------------------------------------------------------------------------


def _nice_step(span: float, most: int = 6) -> float:
    """The smallest 1-2-5 step that splits ``span`` into at most ``most`` intervals."""
    span = max(span, 1e-9)
    for exponent in range(-3, 7):
        for mantissa in (1, 2, 5):
            step = mantissa * 10.0**exponent
            if span / step <= most:
                return step
    return span


def _shared_zero_ranges(df: pd.DataFrame, x_range=None):
    """Axis ranges that put 0 mph and 0 kW at the same height (speed ticks at 0 and above only).

    Returns (speed range, speed tick values, power range) for the shown time window.
    """
    shown = df if x_range is None else df[(df.time_s >= x_range[0]) & (df.time_s <= x_range[1])]
    lo = min(float(shown.battery_kw.min()), 0.0)
    hi = max(float(shown.battery_kw.max()), 0.0, 1e-3)
    pad = 0.05 * (hi - lo)
    lo, hi = (lo - pad if lo < 0 else 0.0), hi + pad
    zero = -lo / (hi - lo)  # height of zero, as a fraction of the axis
    speed_hi = max(float(shown.speed_mph.max()), 1.0) * 1.05
    speed_lo = -zero / (1.0 - zero) * speed_hi
    step = _nice_step(speed_hi)
    ticks = list(np.arange(0.0, speed_hi + 1e-9, step))
    return [speed_lo, speed_hi], ticks, [lo, hi]


def power_trace(traces: dict, title: str, x_range=None):
    """Speed and battery power on twin axes."""
    df = pd.DataFrame(
        {
            "time_s": traces["time_s"],
            "speed_mph": traces["speed_mph"],
            "battery_kw": traces["p_battery_w"] / 1000.0,
            "tractive_kw": traces["p_tractive_w"] / 1000.0,
        }
    )
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    fig.add_trace(
        go.Scatter(x=df.time_s, y=df.speed_mph, name="speed [mph]", line={"color": "#555555", "width": 1.5}),
        secondary_y=False,
    )
    fig.add_trace(
        go.Scatter(
            x=df.time_s, y=df.battery_kw, name="battery power [kW]", line={"color": COLORS["model"], "width": 1.5}
        ),
        secondary_y=True,
    )
    style(fig, title, "time [s]", None, height=460)
    speed_range, speed_ticks, power_range = _shared_zero_ranges(df, x_range)
    fig.update_yaxes(
        title_text="speed (step average) [mph]", secondary_y=False, range=speed_range, tickvals=speed_ticks
    )
    fig.update_yaxes(
        title_text="battery power [kW] (+ discharge)",
        secondary_y=True,
        showgrid=False,
        zeroline=False,
        range=power_range,
        tickmode="auto",
    )
    if x_range is not None:
        fig.update_xaxes(range=list(x_range))
    fig.update_layout(hovermode="x unified")
    return fig, df


def cumulative(traces: dict, title: str):
    df = pd.DataFrame(
        {
            "time_s": traces["time_s"],
            "battery_wh": traces["cum_battery_wh"],
            "tractive_wh": traces["cum_tractive_wh"],
            "regen_wh": traces["cum_regen_wh"],
        }
    )
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=df.time_s, y=df.battery_wh, name="battery, net", line={"color": COLORS["model"]}))
    fig.add_trace(go.Scatter(x=df.time_s, y=df.tractive_wh, name="tractive, net", line={"color": COLORS["propel"]}))
    fig.add_trace(go.Scatter(x=df.time_s, y=df.regen_wh, name="regen at the wheel", line={"color": COLORS["brake"]}))
    style(fig, title, "time [s]", "cumulative energy [Wh]", height=400)
    return fig, df


#: Where each node of the energy flow sits (x, y from the top-left, fractions): one column per stage, and the
#: nodes of neighbouring columns at different heights so that labels (right of a node; left in the last column)
#: never meet. "Regen" sits above the braking path, "Battery (recharge)" in the middle of the last column.
SANKEY_POSITIONS = {
    "Battery (discharge)": (0.001, 0.42),
    "Motor & inverter (propel)": (0.2, 0.4),
    "Accessories": (0.2, 0.97),
    "Wheels": (0.4, 0.4),
    "Road load (drag, rolling, grade)": (0.6, 0.3),
    "Braking": (0.6, 0.84),
    "Regen": (0.8, 0.72),
    "Friction brakes": (0.8, 0.98),
    "Battery (recharge)": (0.999, 0.5),
    "Powertrain losses": (0.999, 0.06),
}


def _wrap(text: str, width: int = 12) -> str:
    """Break a label at spaces into lines of about ``width`` characters (Plotly's <br>)."""
    lines: list[str] = []
    for word in text.split():
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return "<br>".join(lines)


def sankey(flows: list[tuple[str, str, float]], title: str, unit: str = "Wh/mi"):
    """Energy flow diagram; ``flows`` are (source, target, value in ``unit``) with positive values."""
    nodes = []
    for s, t, _ in flows:
        for n in (s, t):
            if n not in nodes:
                nodes.append(n)
    node_colors = {
        "Battery (discharge)": COLORS["model"],
        "Battery (recharge)": COLORS["model"],
        "Accessories": COLORS["accessory"],
        "Powertrain losses": COLORS["loss"],
        "Friction brakes": COLORS["idle"],
        "Regen": COLORS["brake"],
        "Braking": COLORS["brake"],
    }
    inflow = {n: sum(v for _, t, v in flows if t == n) for n in nodes}
    outflow = {n: sum(v for s, _, v in flows if s == n) for n in nodes}
    names = [f"{_wrap(n)}<br>{max(inflow[n], outflow[n]):.1f} {unit}" for n in nodes]
    fig = go.Figure(
        go.Sankey(
            arrangement="fixed",
            valueformat=".1f",
            valuesuffix=f" {unit}",
            node={
                "label": names,
                "pad": 22,
                "thickness": 18,
                "color": [node_colors.get(n, COLORS["propel"]) for n in nodes],
                "x": [SANKEY_POSITIONS.get(n, (0.5, 0.5))[0] for n in nodes],
                "y": [SANKEY_POSITIONS.get(n, (0.5, 0.5))[1] for n in nodes],
            },
            link={
                "source": [nodes.index(s) for s, _, _ in flows],
                "target": [nodes.index(t) for _, t, _ in flows],
                "value": [v for _, _, v in flows],
                "color": "rgba(150,150,150,0.35)",
            },
        )
    )
    style(fig, title, height=560)
    fig.update_layout(margin={"l": 20, "r": 20, "t": TOP_MARGIN_PX, "b": 20}, font={"size": 12})
    df = pd.DataFrame(flows, columns=["from", "to", "wh_per_mi" if unit == "Wh/mi" else "wh"])
    return fig, df


def efficiency(curves: dict, me: float, title: str):
    df_p = pd.DataFrame(
        {"power_kw": curves["propel_power_w"] / 1000.0, "efficiency_pct": 100 * curves["propel_efficiency"]}
    )
    df_r = pd.DataFrame(
        {"power_kw": curves["regen_power_w"] / 1000.0, "efficiency_pct": 100 * curves["regen_efficiency"]}
    )
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=df_p.power_kw,
            y=df_p.efficiency_pct,
            name="propel: P_out/(P_out/ME + offset)",
            line={"color": COLORS["propel"], "width": 3},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=df_r.power_kw,
            y=df_r.efficiency_pct,
            name="regen: (P_in·ME − offset)/P_in",
            line={"color": COLORS["brake"], "width": 3},
        )
    )
    fig.add_hline(
        y=100 * me,
        line={"dash": "dot", "color": "#444"},
        annotation_text=f"ME = {100 * me:.1f} %",
        # Above the line (the curves approach it from below) while the label fits under 100 %.
        annotation_position="top right" if me <= 0.93 else "bottom right",
    )
    style(fig, title, "power at the wheel [kW] (output when propelling, input when regenerating)", "efficiency [%]")
    fig.update_yaxes(range=[0, 100])
    df = pd.concat([df_p.assign(direction="propel"), df_r.assign(direction="regen")], ignore_index=True)
    return fig, df


def _flat(values) -> bool:
    """True when a computed series is constant up to float noise (it must then be drawn flat)."""
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    return finite.size > 0 and float(np.ptp(finite)) <= 1e-9 * max(1.0, float(np.abs(finite).max()))


def _flat_axis(fig, values, row: int, col: int, note: str, decimals: int) -> None:
    """A constant series on a sane axis (its value ± 1 %, plain ticks) with a note saying it does not move."""
    v = float(np.nanmean(values))
    half = max(abs(v) * 0.01, 10.0**-decimals)
    fig.update_yaxes(range=[v - half, v + half], tickformat=f".{decimals}f", row=row, col=col)
    fig.add_annotation(
        text=note,
        xref="x domain",
        yref="y domain",
        x=0.5,
        y=0.75,
        showarrow=False,
        font={"size": 13, "color": "#444"},
        bgcolor="rgba(255,255,255,0.8)",
        row=row,
        col=col,
    )


def sensitivity(sweep, current_value: float, label: str, scale: float, unit: str):
    """One input swept, the others held: the change in and the new net battery power per cycle, and how the
    model net Willans line moves (ME_net, offset_net), in four panels.

    A quantity that does not depend on the input (ME_net does not depend on the accessory load) is drawn flat on
    an axis of its value ± 1 %, with a note saying so.
    """
    x = sweep.values * scale
    has_line = sweep.marginal_efficiency_net is not None
    fig = make_subplots(
        rows=2,
        cols=2,
        subplot_titles=(
            "change in battery power [kW]",
            "new battery power [kW]",
            "model net line: ME_net [%]",
            "model net line: offset_net [kW]",
        ),
        horizontal_spacing=0.12,
        vertical_spacing=0.2,
    )
    cycle_colors = {"udds": COLORS["propel"], "hwfet": COLORS["model"]}
    rows = {"value": sweep.values}
    for cycle in sweep.cycles:
        color = cycle_colors.get(cycle, COLORS["idle"])
        name = labels.cycle_label(cycle)
        change = sweep.change_kw(cycle)
        fig.add_trace(go.Scatter(x=x, y=change, name=name, line={"color": color}, legendgroup=cycle), row=1, col=1)
        fig.add_trace(
            go.Scatter(
                x=x, y=sweep.battery_kw[cycle], name=name, line={"color": color}, legendgroup=cycle, showlegend=False
            ),
            row=1,
            col=2,
        )
        fig.add_trace(
            go.Scatter(
                x=x,
                y=sweep.linear_battery_kw[cycle],
                name=f"{name}, Eq. (4.3) with α fixed",
                line={"color": color, "dash": "dot"},
                legendgroup=cycle,
            ),
            row=1,
            col=2,
        )
        rows[f"{cycle}_battery_kw"] = sweep.battery_kw[cycle]
        rows[f"{cycle}_change_kw"] = change
        rows[f"{cycle}_eq43_kw"] = sweep.linear_battery_kw[cycle]
    if has_line:
        me_net_pct = 100 * sweep.marginal_efficiency_net
        fig.add_trace(
            go.Scatter(x=x, y=me_net_pct, name="ME_net", line={"color": COLORS["epa"]}, showlegend=False), row=2, col=1
        )
        fig.add_trace(
            go.Scatter(
                x=x,
                y=sweep.offset_net_kw,
                name="offset_net",
                line={"color": COLORS["accessory"], "dash": "dash"},
                showlegend=False,
            ),
            row=2,
            col=2,
        )
        what = label.split(" ME")[0].split(" RF")[0].split(" P_accy")[0]
        if _flat(me_net_pct):
            _flat_axis(fig, me_net_pct, 2, 1, f"ME_net does not depend<br>on the {what}", 2)
        if _flat(sweep.offset_net_kw):
            _flat_axis(fig, sweep.offset_net_kw, 2, 2, f"offset_net does not depend<br>on the {what}", 3)
        rows["marginal_efficiency_net"] = sweep.marginal_efficiency_net
        rows["offset_net_kw"] = sweep.offset_net_kw
    else:
        for col in (1, 2):
            fig.add_annotation(
                text="no net line: fewer than two cycles",
                xref="x domain",
                yref="y domain",
                x=0.5,
                y=0.5,
                showarrow=False,
                row=2,
                col=col,
            )
    # The current value on each panel: one layout update (add_vline per panel re-walks the subplot grid: a fifth
    # of the Plots page's server time went to it).
    x_now = current_value * scale
    line = {"color": "#444", "dash": "dot"}
    fig.update_layout(
        shapes=list(fig.layout.shapes)
        + [
            {
                "type": "line",
                "xref": f"x{k}",
                "yref": f"y{k} domain",
                "x0": x_now,
                "x1": x_now,
                "y0": 0,
                "y1": 1,
                "line": line,
            }
            for k in ("", "2", "3", "4")
        ]
    )
    style(fig, f"Sensitivity to the {label}", None, None, height=660, subtitle="each input swept, the others held")
    fig.update_xaxes(title_text=f"{label} [{unit}]", row=2)
    fig.update_layout(margin={"t": TOP_MARGIN_PX + 18})  # and the panel titles
    return fig, pd.DataFrame(rows)


# ---- validate / compare / primer ----------------------------------------------------------------------------------


def validation_bars(rows: list[dict], title: str):
    df = pd.DataFrame(rows)
    # Escaped first (an uploaded file's name is the user's text), then broken into lines with Plotly's <br>.
    names = [_wrap(text.chart(labels.cycle_label(c, n)), 9) for c, n in zip(df.cycle, df.name, strict=True)]
    fig = go.Figure()
    fig.add_trace(
        go.Bar(
            x=names,
            y=df.predicted_wh_per_mi,
            name="model prediction",
            marker_color=COLORS["model"],
        )
    )
    measured = df.measured_wh_per_mi.notna().to_numpy()
    fig.add_trace(
        go.Bar(
            x=[n for n, m in zip(names, measured, strict=True) if m],
            y=df.measured_wh_per_mi[measured],
            name="measured",
            marker_color=COLORS["epa"],
        )
    )
    style(fig, title, "cycle", "DC battery energy [Wh/mi]", height=440)
    fig.update_layout(barmode="group")
    return fig, df


def compare_lines(lines: list[dict], per_tonne: bool):
    """EPA net lines of many vehicles on one chart; ``lines`` hold name, slope, offset, x range and points."""
    fig = go.Figure()
    rows = []
    unit = "kW/t" if per_tonne else "kW"
    palette = ["#1F77B4", "#FF7F0E", "#2CA02C", "#D62728", "#9467BD", "#8C564B", "#E377C2", "#17BECF", "#BCBD22"]
    for i, line in enumerate(lines):
        color = palette[i % len(palette)]
        fig.add_trace(
            go.Scatter(
                x=line["x"],
                y=line["y"],
                mode="lines",
                line={"color": color},
                name=text.chart(line["name"]),
                legendgroup=line["name"],
            )
        )
        fig.add_trace(
            go.Scatter(
                x=line["points_x"],
                y=line["points_y"],
                mode="markers",
                marker={"color": color, "size": 9},
                showlegend=False,
                legendgroup=line["name"],
                hovertext=[text.chart(label) for label in line["points_label"]],
            )
        )
        for px, py, label in zip(line["points_x"], line["points_y"], line["points_label"], strict=True):
            rows.append({"vehicle": line["name"], "cycle": label, f"tractive_{unit}": px, f"battery_{unit}": py})
    style(
        fig,
        "EPA net Willans lines" + (" per tonne of test mass" if per_tonne else ""),
        f"net tractive power [{unit}]",
        f"battery power [{unit}]",
        height=520,
    )
    return fig, pd.DataFrame(rows)


def primer(p_out_kw: np.ndarray, p_in_kw: np.ndarray, eff: np.ndarray, slope: float, offset_kw: float):
    df = pd.DataFrame({"output_kw": p_out_kw, "input_kw": p_in_kw, "efficiency_pct": 100 * eff})
    fig = make_subplots(
        rows=1, cols=2, subplot_titles=("Willans line: P_in = slope·P_out + offset", "efficiency P_out/P_in")
    )
    fig.add_trace(
        go.Scatter(x=df.output_kw, y=df.input_kw, name="Willans line", line={"color": COLORS["model"], "width": 3}),
        row=1,
        col=1,
    )
    fig.add_trace(
        go.Scatter(x=df.output_kw, y=df.output_kw, name="ideal (P_in = P_out)", line={"color": "#999", "dash": "dot"}),
        row=1,
        col=1,
    )
    fig.add_trace(
        go.Scatter(
            x=df.output_kw, y=df.efficiency_pct, name="efficiency", line={"color": COLORS["propel"], "width": 3}
        ),
        row=1,
        col=2,
    )
    fig.add_hline(
        y=100 / slope,
        line={"dash": "dash", "color": COLORS["epa"]},
        row=1,
        col=2,
        annotation_text=f"marginal efficiency 1/slope = {100 / slope:.1f} %",
        annotation_position="top right" if slope >= 1 / 0.93 else "bottom right",
    )
    style(fig, f"A generic Willans line: slope {slope:g}, offset {offset_kw:g} kW", None, None, height=480)
    fig.update_layout(margin={"t": TOP_MARGIN_PX + 22})  # and the panel titles
    fig.update_xaxes(title_text="output power P_out [kW]")
    fig.update_yaxes(title_text="input power P_in [kW]", row=1, col=1)
    fig.update_yaxes(title_text="efficiency [%]", range=[0, 100], row=1, col=2)
    return fig, df


def fleet_scatter(df: pd.DataFrame, x: str, y: str, color_by: str, title: str, x_title: str, y_title: str):
    """One point per vehicle, coloured by make, year or drive; hover names the vehicle; points are selectable."""
    fig = go.Figure()
    palette = [
        "#1F77B4",
        "#FF7F0E",
        "#2CA02C",
        "#D62728",
        "#9467BD",
        "#8C564B",
        "#E377C2",
        "#7F7F7F",
        "#BCBD22",
        "#17BECF",
    ]
    groups = sorted(df[color_by].unique(), key=str)
    for i, group in enumerate(groups):
        sel = df[df[color_by] == group]
        fig.add_trace(
            go.Scatter(
                x=sel[x],
                y=sel[y],
                mode="markers",
                name=str(group),
                marker={
                    "color": palette[i % len(palette)],
                    "size": 9,
                    "symbol": [("circle" if ok else "x") for ok in sel["fit_plausible"]],
                    "line": {"width": 0.5, "color": "#333"},
                },
                customdata=sel[["vehicle_id"]].to_numpy(),
                text=[text.chart(name) for name in sel["name"]],
                hovertemplate="%{text}<br>"
                + x_title
                + " %{x:.3g}<br>"
                + y_title
                + " %{y:.3g}<extra>%{fullData.name}</extra>",
            )
        )
    # The legend (up to 37 makes) sits below the plot; the figure grows by its rows so the plot keeps its size.
    style(fig, title, x_title, y_title, height=520 + 22 * (len(groups) // 6))
    fig.update_layout(clickmode="event+select")
    return fig, df[["vehicle_id", "name", color_by, x, y, "fit_plausible"]]


def learn_net_line(line, title: str):
    """A net Willans line for students: the two EPA points, the line through them, and its rise over run.

    ``line`` is a two-point :class:`willans_core.NetLine`; the triangle's sides are the differences of the
    points' cycle-average powers (ΔP_TR along, ΔP_bat up), so the slope reads off as ΔP_bat/ΔP_TR.
    """
    (p1, p2) = sorted(line.points, key=lambda p: p.tractive_kw)
    x_max = 1.15 * p2.tractive_kw
    x = np.array([0.0, x_max])
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=x,
            y=line.battery_kw(x),
            mode="lines",
            line={"color": COLORS["epa"], "width": 2},
            name=f"net Willans line: slope {line.slope:.3f}, ME_net = 1/slope = {100 * line.marginal_efficiency_net:.1f} %",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=[p1.tractive_kw, p2.tractive_kw, p2.tractive_kw],
            y=[p1.battery_kw, p1.battery_kw, p2.battery_kw],
            mode="lines",
            line={"color": "#444", "dash": "dot", "width": 1.5},
            name="rise over run: ΔP_bat / ΔP_TR",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=[p1.tractive_kw, p2.tractive_kw],
            y=[p1.battery_kw, p2.battery_kw],
            mode="markers+text",
            marker={"color": COLORS["epa"], "size": 13},
            text=[labels.cycle_label(p1.cycle), labels.cycle_label(p2.cycle)],
            textposition="top left",
            name="EPA points (cycle averages)",
        )
    )
    fig.add_annotation(
        x=(p1.tractive_kw + p2.tractive_kw) / 2,
        y=p1.battery_kw,
        text=f"ΔP_TR = {p2.tractive_kw - p1.tractive_kw:.2f} kW",
        showarrow=False,
        yshift=-14,
    )
    fig.add_annotation(
        x=p2.tractive_kw,
        y=(p1.battery_kw + p2.battery_kw) / 2,
        text=f"ΔP_bat = {p2.battery_kw - p1.battery_kw:.2f} kW",
        showarrow=False,
        xanchor="left",
        xshift=8,
    )
    fig.add_annotation(
        x=0,
        y=line.offset_net_kw,
        text=f"offset_net = {line.offset_net_kw:.2f} kW",
        showarrow=True,
        ax=60,
        ay=-30,
    )
    style(fig, title, "cycle-average net tractive power P_TR [kW]", "cycle-average battery power P_bat [kW]", 520)
    fig.update_xaxes(range=[-0.05 * x_max, 1.3 * x_max])
    df = pd.DataFrame(
        [{"cycle": p.cycle, "tractive_kw": p.tractive_kw, "battery_kw": p.battery_kw} for p in line.points]
    )
    return fig, df
