"""Uncertainty page pieces: cached computation and the small sections Tune, Validate and Report insert.

Each section is one call from its page (``tune_section``, ``validate_section``) and computes what it
shows through the cached wrappers here; figures and tables come from ``ui.uncertainty_figures``.
"""

from __future__ import annotations

import math
import threading
from dataclasses import replace
from typing import TYPE_CHECKING

import streamlit as st

from ui import components, glossary, labels, text
from willans_core import FitError, ParameterError, UnknownIdError, autofit, cycle_ids, load_cycle, model_net_line
from willans_core.epa import epa_dc_wh_per_mi
from willans_core.uncertainty import (
    DEFAULT_LEVEL,
    Spread,
    fit_uncertainty,
    measured_spread,
    predict_interval,
    spread_table,
    three_point_comparison,
)

if TYPE_CHECKING:
    import pandas as pd

LEVELS = (0.8, 0.9, 0.95)
#: Session key of the Tune page's "show the uncertainty" toggle.
TOGGLE_KEY = "w_unc_show"
#: Extra measured cycle of the three-point case.
THIRD_CYCLE = "us06"


@st.cache_resource(max_entries=32, show_spinner="Propagating EPA's test-to-test spread…")
def posterior(vehicle, cutoff_mps: float, max_regen_w: float, level: float = DEFAULT_LEVEL, spread_pct=None):
    """:func:`willans_core.uncertainty.fit_uncertainty` (City + Highway), cached per vehicle, regen settings, level
    and spread (``(City %, Highway %)``, None for the measured one; the measured correlation is kept)."""
    base = replace(vehicle.preset, cutoff_mps=cutoff_mps, max_regen_w=max_regen_w)
    spread = None
    if spread_pct is not None:
        measured = measured_spread()
        spread = Spread(
            city_pct=float(spread_pct[0]),
            highway_pct=float(spread_pct[1]),
            correlation=measured.correlation,
            source="set on the Tune page",
        )
    point = autofit(vehicle, base=base, with_family=False).params
    return fit_uncertainty(vehicle, level=level, base=base, spread=spread, point=point)


def point_rule(result) -> str:
    """How the fit and its intervals relate, in one sentence (the rule of docs/METHOD.md "The fit and its interval")."""
    return (
        f"Each interval is the shortest that holds {result.level * 100:g} % of the posterior and contains the "
        "Auto-fit value (the column Auto-fit): Auto-fit picks one member of the exact-fit family, often at a "
        "plausible bound, which an equal-tailed interval can leave out. A value marked 'outside plausible' lies "
        "outside the plausible ranges, where the prior puts no weight: its interval reaches out to it."
    )


@st.cache_resource(max_entries=16, show_spinner=False)
def three_point(vehicle, cutoff_mps: float, max_regen_w: float, level: float = DEFAULT_LEVEL):
    """The three-point comparison (None without a US06 measurement), cached."""
    base = replace(vehicle.preset, cutoff_mps=cutoff_mps, max_regen_w=max_regen_w)
    return three_point_comparison(vehicle, THIRD_CYCLE, level=level, base=base)


@st.cache_data(max_entries=32, show_spinner=False)
def prediction_rows(_result, key: tuple) -> list[dict]:
    """Prediction intervals on every built-in cycle (``key`` identifies ``_result`` for the cache)."""
    rows = []
    for cid in cycle_ids():
        cycle = load_cycle(cid)
        p = predict_interval(_result, cycle)
        rows.append(
            {
                "cycle": cid,
                "label": labels.cycle_label(cid),  # the words the validation chart and table use
                "name": cycle.name,
                "median_wh_per_mi": p.median_wh_per_mi,
                "low_wh_per_mi": p.interval[0],
                "high_wh_per_mi": p.interval[1],
                "measurement_low": p.measurement_interval[0],
                "measurement_high": p.measurement_interval[1],
                "measured_wh_per_mi": math.nan if p.measured_wh_per_mi is None else p.measured_wh_per_mi,
                "measured_inside": None if p.measured_within is None else p.measured_within,
            }
        )
    return rows


@st.cache_resource(max_entries=64, show_spinner=False)
def _tune_figures(vehicle, params, level, spread_pct) -> dict:
    """Tune's three uncertainty figures, cached: a rerun with the same parameters (the toggle, another control)
    draws them again without building them (they took most of the block's server time)."""
    from ui import page_figures

    figs = page_figures.uncertainty(vehicle, None, params, level=level, spread_pct=spread_pct)
    return {name: figs[name] for name in ("uncertainty_cloud", "uncertainty_net_line", "uncertainty_correlation")}


_WARMED: set = set()
_WARM_LOCK = threading.Lock()


def warm(vehicle, params) -> None:
    """In the background, once per vehicle and regen settings: import the uncertainty figures' plotting stack and
    compute the posterior, so that switching "How sure are we?" on finds both ready."""
    key = (vehicle, params.cutoff_mps, params.max_regen_w)
    with _WARM_LOCK:
        if key in _WARMED:
            return
        _WARMED.add(key)

    def run() -> None:
        try:
            from ui import uncertainty_figures  # noqa: F401  (the import is the work)

            result_or_none(vehicle, params)
        except Exception:  # the block computes (and reports) it itself when shown
            pass

    threading.Thread(target=run, name="willans-uncertainty-warm", daemon=True).start()


def result_or_none(vehicle, params, level: float | None = None, spread_pct=None):
    """The cached posterior for these parameters' regen settings, or None where it has no intervals."""
    try:
        result = posterior(vehicle, params.cutoff_mps, params.max_regen_w, level or DEFAULT_LEVEL, spread_pct)
    except (FitError, UnknownIdError, ParameterError):
        return None
    return result if result.identified else None


def _result_or_message(vehicle, params, level: float = DEFAULT_LEVEL, spread_pct=None):
    try:
        result = posterior(vehicle, params.cutoff_mps, params.max_regen_w, level, spread_pct)
    except (FitError, UnknownIdError, ParameterError) as exc:
        st.error(f"No uncertainty for this vehicle: {text.plain(exc)}")
        return None
    if not result.identified:
        st.warning(
            f"{text.plain(vehicle.name)}: too few plausible exact fits within EPA's test spread ({result.accepted:d} of "
            f"{result.samples:,d} draws kept), so no intervals: the EPA points need parameters outside their "
            "plausible ranges (Auto-fit names which)."
        )
        return None
    return result


def _spread_sentence() -> str:
    s = measured_spread()
    rows = {(r["scope"], r["cycle"]): r for r in spread_table()}
    city, hwy = rows[("all", "udds")], rows[("all", "hwfet")]
    return (
        f"EPA's own repeat tests of the same car differ by about {s.city_pct:.1f} % on the City test and "
        f"{s.highway_pct:.1f} % on the Highway test (pooled spread of {city['tests']} and {hwy['tests']} repeated "
        f"tests of {city['test_vehicles']} vehicles in the EPA Test Car List, MY2011–2023)"
    )


EXPLANATION_HEAD = """
**Why a ridge and not a peak.** EPA gives two numbers per car: energy per mile on the City test and on the
Highway test. The model has four knobs. Choose any ME and RF, and exactly one offset and one accessory load make
the model hit both numbers, so the data leave a whole ridge of equally good answers (the green outline holds the
ones with all four knobs in their plausible ranges).

**How sure we are.** """
EXPLANATION_TAIL = """. Moving the EPA numbers by that much and refitting, many times over, gives the cloud
below: narrow intervals are what the data pin down, intervals covering most of the plausible range are what they
leave free. The net line itself (ME_net, offset_net) is pinned well; the four knobs much less so.

**Why the accessory load is the last knob.** It adds the same power on every cycle, standing or driving, so it moves
the net line up or down without tilting it. ME and RF set the tilt (how much more the faster Highway costs, how much
City braking comes back). Once they are chosen, the accessory load, with the offset, only closes the remaining gap,
which is why those two are the least identified and trade against each other.

**What a third cycle adds.** A third measured cycle (US06, for the Tesla Model X) is a third equation: fits that
miss it lose weight. It narrows what the new cycle is sensitive to in a different way from City and Highway
(here mostly ME); it cannot separate offset from accessory load, and its own test spread limits how much it helps.
"""


def _spread_inputs():
    """Optional override of the test-to-test spread: (City %, Highway %), or None for the measured spread."""
    measured = measured_spread()
    with st.popover("Test-to-test spread", icon=":material/tune:"):
        st.caption("Default: the spread measured from EPA's repeat tests. Set your own to see what it changes.")
        city = st.number_input(
            "City test spread [%]",
            min_value=0.0,
            max_value=20.0,
            value=round(measured.city_pct, 2),
            step=0.1,
            key="w_unc_city",
        )
        highway = st.number_input(
            "Highway test spread [%]",
            min_value=0.0,
            max_value=20.0,
            value=round(measured.highway_pct, 2),
            step=0.1,
            key="w_unc_highway",
        )
    if abs(city - round(measured.city_pct, 2)) < 1e-9 and abs(highway - round(measured.highway_pct, 2)) < 1e-9:
        return None
    return (city, highway)


def tune_section(vehicle, params) -> None:
    """The Tune page's uncertainty block: explanation, intervals, the (ME, RF) cloud, the net-line band,
    correlations and the three-point case. Self-contained (its own section, cached computation); shown on a
    toggle, so the page's ordinary reruns do not draw it (charts hidden in a collapsed expander never draw)."""
    st.subheader("How sure are we?")
    shown = st.toggle(
        "Show the uncertainty from EPA's test-to-test spread: which parameters the data pin down",
        key=TOGGLE_KEY,
        help='Monte Carlo over the exact-fit family with the plausible ranges as prior; docs/METHOD.md "Uncertainty"',
    )
    if not shown:
        st.caption(
            "Two EPA numbers cannot pin down four parameters, and EPA's numbers themselves vary from test to test. "
            "Switch on to see how far each parameter can move."
        )
        return
    from ui import uncertainty_figures as uf  # with its plotting stack, only where a figure is drawn

    with st.container(border=True):
        st.markdown(EXPLANATION_HEAD + text.plain(_spread_sentence()) + EXPLANATION_TAIL)
        level = st.radio(
            "interval level",
            LEVELS,
            index=LEVELS.index(DEFAULT_LEVEL),
            format_func=lambda x: f"{x * 100:g} %",
            horizontal=True,
            key="w_unc_level",
        )
        spread_pct = _spread_inputs()
        result = _result_or_message(vehicle, params, level, spread_pct)
        if result is None:
            return
        band_note = (
            f"; charging efficiency {result.charge_efficiency_band[0] * 100:.1f}–"
            f"{result.charge_efficiency_band[1] * 100:.1f} % (assumed for catalogue vehicles)"
            if result.charge_efficiency_band
            else ""
        )
        st.caption(
            f"{result.accepted:,d} of {result.samples:,d} {glossary.link('Monte Carlo')} draws kept (seed {result.seed:d}); spread City "
            f"{result.spread.city_pct:.2f} %, Highway {result.spread.highway_pct:.2f} %, correlation "
            f"{result.spread.correlation:.2f}{text.plain(band_note)}. {glossary.link('prior', 'Prior')}: the plausible ranges; the cloud below is the "
            f"{glossary.link('posterior')}. Method: docs/METHOD.md "
            '"Uncertainty". ' + text.plain(point_rule(result))
        )
        line = model_net_line(vehicle, params)
        current = {
            **params.as_dict(),
            "marginal_efficiency_net": line.marginal_efficiency_net,
            "offset_net_kw": line.offset_net_kw,
        }
        components.table(uf.interval_table(result, current), "uncertainty_intervals", key="unc_intervals")
        figs = _tune_figures(vehicle, params, level, spread_pct)
        components.chart(*figs["uncertainty_cloud"], "uncertainty_cloud", key="unc_cloud")
        components.chart(*figs["uncertainty_net_line"], "uncertainty_net_line", key="unc_net_line")
        components.chart(*figs["uncertainty_correlation"], "uncertainty_correlation", key="unc_corr")
        comparison = three_point(vehicle, params.cutoff_mps, params.max_regen_w, level)
        if comparison is not None and comparison.three_point.identified:
            st.markdown(
                f"**The third point.** {text.plain(vehicle.name)} has a measured US06: adding it (the whole US06, its parts combined "
                "by distance) changes the intervals as below (width ratio below 1: narrower)."
            )
            components.table(uf.three_point_table(comparison), "uncertainty_three_point", key="unc_three")


def validate_section(vehicle, params) -> None:
    """The Validate page's block: predictions with intervals on every built-in cycle next to the measured values."""
    import pandas as pd

    from ui import page_figures  # with its plotting stack, only where a figure is drawn

    st.subheader("Predictions with their uncertainty")
    result = _result_or_message(vehicle, params)
    if result is None:
        return
    rows = prediction_rows(result, (vehicle, params.cutoff_mps, params.max_regen_w, result.level))
    fig, df = page_figures.uncertainty(vehicle, None, params)["prediction_intervals"]
    components.chart(fig, df, "prediction_intervals", missing_ok=("measured_wh_per_mi", "measured_inside"))
    table = pd.DataFrame(
        [
            {
                "cycle": r["label"],
                "predicted (median) [DC Wh/mi]": r["median_wh_per_mi"],
                "model interval [DC Wh/mi]": f"{r['low_wh_per_mi']:.1f} to {r['high_wh_per_mi']:.1f}",
                "a measurement's interval [DC Wh/mi]": f"{r['measurement_low']:.1f} to {r['measurement_high']:.1f}",
                "measured [DC Wh/mi]": r["measured_wh_per_mi"],
                "inside?": "" if r["measured_inside"] is None else ("yes" if r["measured_inside"] else "no"),
            }
            for r in rows
        ]
    )
    components.table(
        table,
        "prediction_intervals_table",
        key="prediction_intervals_table",
        decimals=1,
        no_data=("measured [DC Wh/mi]",),
    )
    st.caption(
        f"Model interval: the spread of the predictions of every parameter set consistent with EPA's City and Highway "
        f"values moved by their test-to-test spread ({result.level * 100:g} %). A measurement's interval adds one "
        "test's own spread (the City spread off HWFET: the data hold no repeated US06 tests). City and Highway are "
        "the fitted points. The median here is the middle of all those parameter sets' predictions, so it differs "
        "from the prediction with the current parameters in the table above (one parameter set, not the middle)."
    )
    beyond = [r for r in rows if r["cycle"] not in ("udds", "hwfet") and epa_dc_wh_per_mi(vehicle, r["cycle"])]
    if beyond:
        st.markdown(
            "Measured beyond City and Highway: "
            + "; ".join(
                f"**{text.plain(r['cycle'])}** measured {r['measured_wh_per_mi']:.0f}, predicted {r['low_wh_per_mi']:.0f}–"
                f"{r['high_wh_per_mi']:.0f} (a measurement {r['measurement_low']:.0f}–{r['measurement_high']:.0f}): "
                + ("inside" if r["measured_inside"] else "outside")
                for r in beyond
            )
            + " [DC Wh/mi]."
        )


def report_table(vehicle, params) -> pd.DataFrame:
    """The intervals table for the HTML report (a one-row note when there are none)."""
    import pandas as pd

    from ui import uncertainty_figures as uf  # with its plotting stack, only where a figure is drawn

    try:
        result = posterior(vehicle, params.cutoff_mps, params.max_regen_w)
    except (FitError, UnknownIdError, ParameterError) as exc:
        return pd.DataFrame([{"note": f"no uncertainty: {exc}"}])
    if not result.identified:
        return pd.DataFrame([{"note": "too few plausible exact fits within EPA's test spread for intervals"}])
    line = model_net_line(vehicle, params)
    current = {
        **params.as_dict(),
        "marginal_efficiency_net": line.marginal_efficiency_net,
        "offset_net_kw": line.offset_net_kw,
    }
    return uf.interval_table(result, current)
