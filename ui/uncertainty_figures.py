"""Figure and table builders for the uncertainty views: core results in, (figure, data frame) out.

No physics here: every number comes from ``willans_core.uncertainty`` (posterior draws, intervals,
bands, prediction intervals) or ``willans_core.fitting`` (the exact-fit family); this module only
arranges, labels and colours them, on the same look and colours as ``ui.figures``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ui import labels, text
from ui.figures import COLORS, _wrap, plausible_outline, style
from willans_core.params import REGISTRY
from willans_core.powertrain import PLAUSIBLE_RANGES
from willans_core.uncertainty import LABELS, QUANTITIES

#: Most draws drawn in the cloud (a weighted resample of the kept draws; the browser stays quick).
CLOUD_POINTS = 1000


def display_table(registry=REGISTRY) -> dict[str, tuple]:
    """Label, display unit, factor and decimals per quantity: the tuned parameters' from ``registry`` (to the
    slider's step), then the net line's."""
    tuned = {p.name: (p.short_label, p.display_unit, p.display_factor, p.step_decimals) for p in registry if p.tuned}
    return {
        **tuned,
        "marginal_efficiency_net": ("ME_net", "%", 100.0, 1),
        "offset_net_kw": ("offset_net", "kW", 1.0, 3),
    }


#: Label, display unit, factor and decimals per quantity.
DISPLAY = display_table()
BAND_COLOR = "rgba(31, 119, 180, 0.18)"


def _level_pct(result) -> str:
    return f"{result.level * 100:g} %"


def cloud_sample(result, points: int = CLOUD_POINTS) -> np.ndarray:
    """Indices of a weighted resample of the kept draws (deterministic: the result's seed)."""
    n = len(result.weights)
    if n <= points:
        return np.arange(n)
    rng = np.random.default_rng([result.seed, 2])
    return np.sort(rng.choice(n, size=points, replace=False, p=result.weights / result.weights.sum()))


def family_cloud(family, result, current: dict):
    """The exact-fit family over (ME, RF) with the Monte Carlo posterior cloud and its interval box.

    Grey: every exact fit to EPA's own City and Highway values (plausible region outlined in green);
    dots: posterior draws (exact fits to EPA values moved by the test spread), coloured by accessory
    load; dashed box: the ME and RF intervals; star: the current parameters.
    """
    me = family.marginal_efficiency * 100.0
    rf = family.regen_fraction * 100.0
    fig = go.Figure()
    idx = cloud_sample(result)
    d = result.draws
    df = pd.DataFrame(
        {
            "marginal_efficiency": d["marginal_efficiency"][idx],
            "regen_fraction": d["regen_fraction"][idx],
            "offset_w": d["offset_w"][idx],
            "accessory_w": d["accessory_w"][idx],
            "weight": result.weights[idx],
        }
    )
    fig.add_trace(
        go.Scatter(
            x=df.marginal_efficiency * 100.0,
            y=df.regen_fraction * 100.0,
            mode="markers",
            marker={
                "size": 5,
                "opacity": 0.55,
                "color": df.accessory_w,
                "colorscale": "Viridis",
                "colorbar": {"title": {"text": "accessory load [W]"}},
            },
            customdata=np.stack([df.offset_w, df.accessory_w], axis=1),
            hovertemplate="ME %{x:.2f} %<br>RF %{y:.1f} %<br>offset %{customdata[0]:.0f} W<br>"
            "accessory %{customdata[1]:.0f} W<extra>posterior draw</extra>",
            name=f"posterior draws ({len(idx):,} of {result.accepted:,} kept)",
        )
    )
    fig.add_trace(
        plausible_outline(
            me,
            rf,
            family,
            "plausible exact fits to EPA's own values"
            if family.plausible.any()
            else "EPA's own values: no plausible exact fit (the cloud fits values within the spread)",
        )
    )
    (me_lo, me_hi), (rf_lo, rf_hi) = result.intervals["marginal_efficiency"], result.intervals["regen_fraction"]
    fig.add_trace(
        go.Scatter(
            x=[me_lo * 100, me_hi * 100, me_hi * 100, me_lo * 100, me_lo * 100],
            y=[rf_lo * 100, rf_lo * 100, rf_hi * 100, rf_hi * 100, rf_lo * 100],
            mode="lines",
            line={"color": COLORS["epa"], "dash": "dash", "width": 2},
            hoverinfo="skip",
            name=f"{_level_pct(result)} intervals of ME and RF",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=[current["marginal_efficiency"] * 100.0],
            y=[current["regen_fraction"] * 100.0],
            mode="markers",
            marker={"symbol": "star", "size": 18, "color": COLORS["epa"], "line": {"color": "white", "width": 1}},
            name="current ME, RF",
        )
    )
    (p_me_lo, p_me_hi), (p_rf_lo, p_rf_hi) = PLAUSIBLE_RANGES["marginal_efficiency"], PLAUSIBLE_RANGES["regen_fraction"]
    style(
        fig,
        f"Where the data leave ME and RF: {text.chart(result.vehicle.name)}",
        "marginal efficiency ME [%]",
        "regen fraction RF [%]",
        height=500,
    )
    fig.update_layout(
        xaxis={"range": [p_me_lo * 100 - 0.5, p_me_hi * 100 + 0.5]},
        yaxis={"range": [p_rf_lo * 100 - 1, p_rf_hi * 100 + 1]},
    )
    return fig, df


def net_line_band(epa_line, model_line, result, band: dict):
    """EPA's net line with the posterior band (``band`` from ``result.net_line_band``), EPA points with one
    test's spread as error bars, and the current model line. The lower panel shows the same relative to the
    EPA line, where the band's width can be read."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, row_heights=[0.62, 0.38], vertical_spacing=0.06)
    x = band["tractive_kw"]
    epa_y = epa_line.battery_kw(x)
    pts = []
    for p in epa_line.points:
        low_f, high_f = result.measurement_factor(p.cycle)
        pts.append((p.cycle, p.tractive_kw, p.battery_kw, p.battery_kw * low_f, p.battery_kw * high_f))
    for row, ref in ((1, np.zeros_like(x)), (2, epa_y)):
        show = row == 1
        fig.add_trace(
            go.Scatter(
                x=np.concatenate([x, x[::-1]]),
                y=np.concatenate([band["high_kw"] - ref, (band["low_kw"] - ref)[::-1]]),
                fill="toself",
                fillcolor=BAND_COLOR,
                line={"width": 0},
                hoverinfo="skip",
                name=f"{_level_pct(result)} band of the net line (EPA test spread)",
                showlegend=show,
                legendgroup="band",
            ),
            row=row,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=x,
                y=epa_y - ref,
                mode="lines",
                line={"color": COLORS["epa"], "width": 2},
                name=f"EPA line (ME_net {100 * epa_line.marginal_efficiency_net:.2f} %)",
                showlegend=show,
                legendgroup="epa",
            ),
            row=row,
            col=1,
        )
        fig.add_trace(
            go.Scatter(
                x=x,
                y=model_line.battery_kw(x) - ref,
                mode="lines",
                line={"color": COLORS["model"], "width": 2, "dash": "dash"},
                name=f"model line, current parameters (ME_net {100 * model_line.marginal_efficiency_net:.2f} %)",
                showlegend=show,
                legendgroup="model",
            ),
            row=row,
            col=1,
        )
        ref_pts = epa_line.battery_kw(np.array([p[1] for p in pts])) if row == 2 else np.zeros(len(pts))
        fig.add_trace(
            go.Scatter(
                x=[p[1] for p in pts],
                y=[p[2] - r for p, r in zip(pts, ref_pts, strict=True)],
                mode="markers+text" if show else "markers",
                marker={"color": COLORS["epa"], "size": 11},
                text=[p[0] for p in pts],
                textposition="top left",
                error_y={
                    "type": "data",
                    "symmetric": False,
                    "array": [p[4] - p[2] for p in pts],
                    "arrayminus": [p[2] - p[3] for p in pts],
                    "color": COLORS["epa"],
                    "thickness": 1.5,
                    "width": 6,
                },
                name=f"EPA points ± one test's spread ({_level_pct(result)})",
                showlegend=show,
                legendgroup="points",
            ),
            row=row,
            col=1,
        )
    style(fig, f"Net Willans line with its uncertainty: {text.chart(result.vehicle.name)}", height=640)
    fig.update_yaxes(title_text="battery power P_bat [kW]", row=1, col=1)
    fig.update_yaxes(title_text="minus EPA line [kW]", row=2, col=1)
    fig.update_xaxes(title_text="cycle-average net tractive power P_TR [kW]", row=2, col=1)
    # The legend sits below the plot by the report template (ui.figures), with room made for it.
    band_df = pd.DataFrame(
        {
            "kind": "net line band",
            "cycle": "",
            "tractive_kw": x,
            "low_kw": band["low_kw"],
            "middle_kw": band["median_kw"],
            "high_kw": band["high_kw"],
        }
    )
    pts_df = pd.DataFrame(
        [
            {
                "kind": "EPA point, one test's spread",
                "cycle": c,
                "tractive_kw": t,
                "low_kw": lo,
                "middle_kw": y,
                "high_kw": hi,
            }
            for c, t, y, lo, hi in pts
        ]
    )
    return fig, pd.concat([band_df, pts_df], ignore_index=True)


def correlation_heatmap(result):
    """The posterior correlation matrix of the six quantities: the ridge made visible."""
    labels = [LABELS[q] for q in QUANTITIES]
    corr = result.correlation
    fig = go.Figure(
        go.Heatmap(
            x=labels,
            y=labels,
            z=corr,
            zmin=-1,
            zmax=1,
            colorscale="RdBu",
            reversescale=True,
            text=np.round(corr, 2),
            texttemplate="%{text:.2f}",
            hovertemplate="%{y} vs %{x}: %{z:.2f}<extra></extra>",
            colorbar={"title": {"text": "correlation", "side": "right"}},
        )
    )
    style(fig, "Correlation between the parameters (posterior)", height=440)
    # Upright column labels: six of them side by side (or slanted) overlap in a half-width column.
    fig.update_layout(yaxis={"autorange": "reversed"}, xaxis={"tickangle": -90})
    df = pd.DataFrame(corr, columns=list(QUANTITIES))
    df.insert(0, "quantity", list(QUANTITIES))
    return fig, df


def _outside_plausible(name: str, value: float) -> bool:
    from willans_core.powertrain import PLAUSIBLE_RANGES

    rng = PLAUSIBLE_RANGES.get(name)
    return rng is not None and not (rng[0] - 1e-9 <= value <= rng[1] + 1e-9)


def _fmt(name: str, value) -> str:
    _, unit, factor, digits = DISPLAY[name]
    return "–" if value is None else f"{value * factor:.{digits}f}"


def interval_table(result, current: dict | None = None) -> pd.DataFrame:
    """One row per quantity: current value (if given), median and the interval, display units, and for the
    tuned parameters the share of the plausible range the data leave open."""
    share = result.open_share()
    rows = []
    for name in QUANTITIES:
        label, unit, factor, digits = DISPLAY[name]
        rng = result.intervals[name]
        row = {"quantity": f"{label} [{unit}]"}
        if current is not None:
            row["current"] = _fmt(name, current.get(name))
        if result.point is not None:
            value = _fmt(name, result.point[name])
            row["Auto-fit"] = f"{value} (outside plausible)" if _outside_plausible(name, result.point[name]) else value
        row["median"] = _fmt(name, result.medians[name])
        row[f"{_level_pct(result)} interval"] = "–" if rng is None else f"{_fmt(name, rng[0])} to {_fmt(name, rng[1])}"
        s = share.get(name)
        row["share of plausible range left open"] = "" if s is None else f"{100 * s:.0f} %"
        rows.append(row)
    return pd.DataFrame(rows)


def three_point_table(comparison) -> pd.DataFrame:
    """Two-point against three-point intervals and the width ratio per quantity."""
    two, three = comparison.two_point, comparison.three_point
    ratio = comparison.narrowing
    extra = ", ".join(three.extra_cycles)
    rows = []
    for name in QUANTITIES:
        label, unit, *_ = DISPLAY[name]
        a, b = two.intervals[name], three.intervals[name]
        rows.append(
            {
                "quantity": f"{label} [{unit}]",
                "City + Highway": "–" if a is None else f"{_fmt(name, a[0])} to {_fmt(name, a[1])}",
                f"+ {extra}": "–" if b is None else f"{_fmt(name, b[0])} to {_fmt(name, b[1])}",
                "width ratio": "–" if ratio[name] is None else f"{ratio[name]:.2f}",
            }
        )
    return pd.DataFrame(rows)


def prediction_intervals(rows: list[dict], title: str):
    """Predicted DC energy per cycle with the model's interval (thick) and a measurement's (thin), and the
    measured values where there are any."""
    df = pd.DataFrame(rows)
    # The cycles' names in words, broken into lines as on the validation chart (ids side by side overlap).
    df_names = pd.Series(
        [_wrap(text.chart(labels.cycle_label(c, n)), 9) for c, n in zip(df.cycle, df.name, strict=True)]
    )
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=df_names,
            y=df.median_wh_per_mi,
            mode="markers",
            marker={"color": COLORS["model"], "size": 1},
            error_y={
                "type": "data",
                "symmetric": False,
                "array": df.measurement_high - df.median_wh_per_mi,
                "arrayminus": df.median_wh_per_mi - df.measurement_low,
                "color": "rgba(31, 119, 180, 0.55)",
                "thickness": 1.5,
                "width": 10,
            },
            hoverinfo="skip",
            name="a single measurement should fall here",
        )
    )
    fig.add_trace(
        go.Scatter(
            x=df_names,
            y=df.median_wh_per_mi,
            mode="markers",
            marker={"color": COLORS["model"], "size": 10},
            error_y={
                "type": "data",
                "symmetric": False,
                "array": df.high_wh_per_mi - df.median_wh_per_mi,
                "arrayminus": df.median_wh_per_mi - df.low_wh_per_mi,
                "color": COLORS["model"],
                "thickness": 5,
                "width": 0,
            },
            name="model prediction, median and interval",
        )
    )
    measured = df.dropna(subset=["measured_wh_per_mi"])
    fig.add_trace(
        go.Scatter(
            x=df_names[measured.index],
            y=measured.measured_wh_per_mi,
            mode="markers",
            marker={"color": COLORS["epa"], "size": 13, "symbol": "diamond", "line": {"color": "white", "width": 1}},
            name="measured",
        )
    )
    style(fig, title, "cycle", "DC battery energy [Wh/mi]", height=460)
    # The legend sits below the plot by the report template (ui.figures), with room made for it.
    return fig, df
