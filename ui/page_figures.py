"""Every page's figures, written once: one function per page (or view) from (vehicle, cycle, parameters).

Each function returns a :class:`Figures`: chart name -> (figure, data frame), the chart names the
pages draw them under (their download file names). The page draws what its function returns, the
HTML report and the figure ZIP join them (``ui.report``), and the figure-render test renders them:
a chart changes here, in one place, and a page's regression fails the render test.

A :class:`Figures` builds each figure when it is first read, so a page that draws its first chart
does not wait for the figures further down (or for those a toggle keeps hidden). Figures are also kept
across sessions (:data:`CACHE_SIZE`, keyed by the page and its arguments): building a Plotly figure took
a few hundred milliseconds, most of a page's server time before its first chart, and a new visitor's
view (the default vehicle, cycle and parameters) is the one the last visitor saw. Nobody may change a
figure these functions return.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping

import numpy as np

from ui import figures, label_figures, label_view, services, text
from willans_core import TUNED_PARAMETERS, epa_net_line, load_cycle
from willans_core.efficiency import willans_efficiency, willans_input_w
from willans_core.units import MPS_PER_MPH

#: The Plots page's first-505-s view of a cycle that starts with UDDS bag 1.
BAG1_RANGE_S = (0, 505)
#: Cycles whose first 505 s are UDDS bag 1 (the Plots page offers that view).
BAG1_CYCLES = ("udds", "ftp75")
EFFICIENCY_TITLE = "Powertrain efficiency over the power range of City and Highway"


#: Figures kept across sessions (each a few hundred kB at most).
CACHE_SIZE = 128
_CACHE: OrderedDict = OrderedDict()
_CACHE_LOCK = threading.Lock()


class Figures(Mapping):
    """Chart name -> (figure, data frame), each built on first read and kept.

    With a ``key`` (the page and every argument its figures depend on, hashable) a figure is also kept
    across sessions; without one (or an unhashable one) only for this object.
    """

    def __init__(self, builders: dict[str, Callable[[], tuple]], key: tuple | None = None):
        self._builders = builders
        self._built: dict[str, tuple] = {}
        try:
            hash(key)
        except TypeError:
            key = None
        self._key = key

    def __getitem__(self, name: str) -> tuple:
        if name not in self._built:
            self._built[name] = self._shared(name) if self._key is not None else self._builders[name]()
        return self._built[name]

    def _shared(self, name: str) -> tuple:
        full = (self._key, name)
        with _CACHE_LOCK:
            if full in _CACHE:
                _CACHE.move_to_end(full)
                return _CACHE[full]
        item = self._builders[name]()
        with _CACHE_LOCK:
            _CACHE[full] = item
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
        return item

    def __iter__(self) -> Iterator[str]:
        return iter(self._builders)

    def __len__(self) -> int:
        return len(self._builders)


def _names(vehicle, cycle=None) -> tuple[str, str]:
    """Vehicle and cycle names as chart text (Plotly reads its text as HTML)."""
    return text.chart(vehicle.name), text.chart(cycle.name) if cycle is not None else ""


# ---- pages -----------------------------------------------------------------------------------------------------


def learn(vehicle, cycle, params, *, slope: float = 2.5, offset_kw: float = 1.0, p_max_kw: float = 20.0) -> Figures:
    """Learn: one Willans line (the primer's sliders; the thesis's first example by default) and the car's net line."""
    vehicle_name, _ = _names(vehicle)

    def willans_line():
        p_out = np.linspace(0.0, p_max_kw, 200)
        return figures.primer(
            p_out,
            willans_input_w(p_out, slope, offset_kw),
            willans_efficiency(p_out, slope, offset_kw),
            slope,
            offset_kw,
        )

    return Figures(
        key=("learn", vehicle, slope, offset_kw, p_max_kw),
        builders={
            "learn_willans_line": willans_line,
            "learn_net_line": lambda: figures.learn_net_line(
                epa_net_line(vehicle), f"The EPA net Willans line: {vehicle_name}"
            ),
        },
    )


def vehicle_and_cycle(vehicle, cycle, params) -> Figures:
    """Vehicle & cycle: the speed trace, and the tractive energy split where the cycle covers a distance."""

    def tractive_split():
        split = services.run(vehicle, cycle, params).energies.tractive_wh_per_mi
        return figures.tractive_split(
            {
                "propel": float(split["propel"]),
                "brake": float(split["brake"]),
                "regen (to motor)": float(split["regen"]),
                "net": float(split["net"]),
            }
        )

    builders = {"speed_trace": lambda: figures.speed_trace(cycle, cycle.speed_mps / MPS_PER_MPH)}
    if services.run(vehicle, cycle, params).energies.distance_m > 0:
        builders["tractive_split"] = tractive_split
    return Figures(builders, key=("vehicle_and_cycle", vehicle, cycle, params))


def tune(vehicle, cycle, params, *, family_color: str = "accessory_w") -> Figures:
    """Tune's charts as its downloads and the report give them (the panel draws the same in the browser)."""
    vehicle_name, cycle_name = _names(vehicle, cycle)

    def net_line():
        epa_line, model_line = services.net_lines(vehicle, params)
        return figures.net_line(epa_line, model_line, f"Net Willans line: {vehicle_name}")

    def bidirectional():
        result = services.run(vehicle, cycle, params)
        traces, lines, points = services.bidirectional_inputs(result, vehicle, params)
        return figures.bidirectional(
            traces, lines, points, f"Bi-directional Willans line: {vehicle_name} on {cycle_name}"
        )

    return Figures(
        key=("tune", vehicle, cycle, params, family_color),
        builders={
            "net_line": net_line,
            "bidirectional": bidirectional,
            "efficiency": lambda: _efficiency(vehicle, params),
            "family": lambda: figures.family_heatmap(services.family(vehicle, params), params.as_dict(), family_color),
        },
    )


def _efficiency(vehicle, params):
    return figures.efficiency(services.efficiency(vehicle, params), params.marginal_efficiency, EFFICIENCY_TITLE)


def plots(vehicle, cycle, params, *, bag1: bool = False, sweeps=TUNED_PARAMETERS) -> Figures:
    """Plots: power trace (the whole cycle, or UDDS bag 1 with ``bag1``), cumulative energy, energy flow,
    efficiency and the sensitivity of each parameter in ``sweeps``."""
    vehicle_name, cycle_name = _names(vehicle, cycle)
    x_range = BAG1_RANGE_S if bag1 and cycle.cycle_id in BAG1_CYCLES else None

    def traces():
        return services.plot_traces(services.run(vehicle, cycle, params))

    def sensitivity(name):
        label, unit, factor = services.DISPLAY[name]
        return figures.sensitivity(
            services.sweep_one(vehicle, params, name), getattr(params, name), label, factor, unit
        )

    builders = {
        "power_trace": lambda: figures.power_trace(
            traces(), f"Speed and battery power: {vehicle_name} on {cycle_name}", x_range
        ),
        "cumulative": lambda: figures.cumulative(traces(), f"Cumulative energy: {vehicle_name} on {cycle_name}"),
        "sankey": lambda: figures.sankey(*services.sankey_args(services.run(vehicle, cycle, params), cycle_name)),
        "efficiency": lambda: _efficiency(vehicle, params),
    }
    for name in sweeps:
        builders[f"sensitivity_{name}"] = lambda name=name: sensitivity(name)
    return Figures(builders, key=("plots", vehicle, cycle, params, x_range, tuple(sweeps)))


def validate(vehicle, cycle, params, *, extra_cycle=None) -> Figures:
    """Validate: predicted against measured energy on every built-in cycle (and ``extra_cycle``, an uploaded one),
    and the three-point net line. ``validation`` raises ParameterError if ``extra_cycle`` cannot be simulated."""
    from willans_core import cycle_ids

    vehicle_name, _ = _names(vehicle)

    def validation():
        rows = services.validation_rows(vehicle, params, cycle_ids(), extra_cycle)
        return figures.validation_bars(rows, f"Predicted and measured DC energy: {vehicle_name}")

    def netline_3pt():
        epa_line, model_line, full = services.three_point_lines(vehicle, params)
        title = (
            "Three-point net Willans line (least squares)"
            if full
            else "Model three-point line against the two-point EPA line"
        )
        return figures.net_line(epa_line, model_line, title)

    return Figures(
        {"validation": validation, "netline_3pt": netline_3pt}, key=("validate", vehicle, params, extra_cycle)
    )


def uncertainty(vehicle, cycle, params, *, level: float | None = None, spread_pct=None) -> Figures:
    """Tune's "How sure are we?" and Validate's intervals (empty where EPA's spread leaves too few plausible fits)."""
    from ui import uncertainty_figures as uf
    from ui import uncertainty_view

    result = uncertainty_view.result_or_none(vehicle, params, level, spread_pct)
    if result is None:
        return Figures({})
    vehicle_name, _ = _names(vehicle)

    def net_line_band():
        epa_line, model_line = services.net_lines(vehicle, params)
        x_max = 1.15 * max(p.tractive_kw for p in epa_line.points)
        band = result.net_line_band([x_max * k / 40 for k in range(41)])
        return uf.net_line_band(epa_line, model_line, result, band)

    def prediction_intervals():
        rows = uncertainty_view.prediction_rows(result, (vehicle, params.cutoff_mps, params.max_regen_w, result.level))
        return uf.prediction_intervals(
            rows, f"Predicted DC energy with {result.level * 100:g} % intervals: {vehicle_name}"
        )

    return Figures(
        key=("uncertainty", vehicle, params, result.level, spread_pct),
        builders={
            "uncertainty_cloud": lambda: uf.family_cloud(services.family(vehicle, params), result, params.as_dict()),
            "uncertainty_net_line": net_line_band,
            "uncertainty_correlation": lambda: uf.correlation_heatmap(result),
            "prediction_intervals": prediction_intervals,
        },
    )


def _known_usable(vehicle):
    return vehicle.usable_kwh if math.isfinite(vehicle.usable_kwh) else None


def label(vehicle, cycle, params, *, usable_kwh="vehicle", whatif=None) -> Figures:
    """Label & range, this vehicle's charts: the what-if's label (``whatif``: a ``whatif_label`` result), the tornado
    and range against the accessory load.

    ``usable_kwh``: the usable energy the page's input holds (None: unknown); by default the vehicle's own."""
    from willans_core.whatif import TORNADO_FRACTION, accessory_curve, tornado

    usable = _known_usable(vehicle) if usable_kwh == "vehicle" else usable_kwh
    vehicle_name, _ = _names(vehicle)
    in_miles = usable is not None
    builders = {}
    if whatif is not None:
        builders["whatif_label"] = lambda: label_figures.label_compare(
            label_view.whatif_table(whatif), f"Label MPGe, baseline and what-if: {vehicle_name}"
        )
    builders["tornado"] = lambda: label_figures.tornado(
        label_view.tornado_table(tornado(vehicle, params, usable_kwh=usable)),
        in_miles,
        TORNADO_FRACTION,
        f"What ±10 % of each input is worth: {vehicle_name}",
    )
    builders["accessory_range"] = lambda: label_figures.accessory_range(
        accessory_curve(vehicle, params, usable_kwh=usable),
        in_miles,
        f"Label range against accessory load: {vehicle_name}",
    )
    return Figures(builders, key=("label", vehicle, params, usable, whatif))


def label_fleet(vehicle, cycle, params) -> Figures:
    """Label & range, the catalogue's charts with this vehicle marked: heating loads at 20 °F and the label check."""
    current = label_view.catalogue_id_of(vehicle)
    builders = {}
    builders["heating"] = lambda: label_figures.heating_bars(
        label_view.cold_fits_table(), current, "Fitted heating load at 20 °F, every vehicle with a result"
    )
    builders["label_check"] = lambda: label_figures.label_check_scatter(
        label_view.label_check_table(), current, "Combined label: model against fueleconomy.gov"
    )
    return Figures(builders, key=("label_fleet", current))


def compare(vehicles, *, per_tonne: bool = False) -> Figures:
    """Compare: the chosen vehicles' net lines (per tonne of test mass with ``per_tonne``)."""
    return Figures(
        {
            "compare_netlines": lambda: figures.compare_lines(
                services.compare_lines(services.compare_rows(vehicles), per_tonne), per_tonne
            )
        },
        key=("compare", tuple(vehicles), per_tonne),
    )


def fleet(shown, color_by: str = "fit_class_text", *, key: tuple | None = None) -> Figures:
    """Fleet: the shown vehicles' EPA net lines and auto-fits (``shown``: rows of ``fleet_results().columns()``).

    ``key``: what ``shown`` was selected by (charging efficiency and filters), to keep the figures across sessions.
    """
    plot = shown.assign(me_net_pct=100 * shown.marginal_efficiency_net, fit_me_pct=100 * shown.fit_marginal_efficiency)
    return Figures(
        key=None if key is None else ("fleet", key, color_by),
        builders={
            "fleet_netlines": lambda: figures.fleet_scatter(
                plot, "offset_net_kw", "me_net_pct", color_by, "EPA net Willans lines", "offset_net [kW]", "ME_net [%]"
            ),
            "fleet_fits": lambda: figures.fleet_scatter(
                plot,
                "fit_offset_w",
                "fit_me_pct",
                color_by,
                "Auto-fit: ME against offset (× = not plausible)",
                "fitted offset [W]",
                "fitted ME [%]",
            ),
        },
    )


#: The pages whose figures follow the view (vehicle, cycle, parameters), in the report's order.
VIEW_PAGES = (tune, plots, vehicle_and_cycle, learn, validate, uncertainty, label)


def view(vehicle, cycle, params, pages=VIEW_PAGES) -> dict:
    """Every figure of ``pages`` for this view, joined in page order (a name two pages share is drawn once)."""
    out: dict = {}
    for page in pages:
        built = page(vehicle, cycle, params)
        for name in built:
            if name not in out:
                out[name] = built[name]
    return out


def energy_table(vehicle, cycle, params):
    """The energy table (Table 4.4 layout) of City, Highway and the current cycle."""
    results = {cid: services.run(vehicle, load_cycle(cid), params) for cid in ("udds", "hwfet")}
    if cycle.cycle_id not in results:
        results[cycle.cycle_id] = services.run(vehicle, cycle, params)
    return services.energy_table(results)
