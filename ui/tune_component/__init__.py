"""The Tune page's in-browser panel: four parameters evaluated in the browser, every chart redrawn in place.

The core reduces the vehicle and cycles to the sums the four tuned parameters act on
(:func:`willans_core.closed_form.tune_sums`, once per vehicle, cycle set, cutoff and regen limit); the
component (``frontend/``: index.html, tune.js and plotly.js's cartesian bundle, vendored: frontend/VENDORED.md)
evaluates the core's closed form on them at every slider step and updates the charts with
``Plotly.react``. It tells the server the value at most four times a second (the last value always),
and the page applies it before anything else runs (:func:`apply_pending`), so the URL, the sidebar,
the other pages, saved tunings, Auto-fit and the exports see it. On the Tune page the panel sits in a
fragment (pages/2_Tune.py ``_tuned``): its value reruns that fragment alone, which applies it again first
and keeps the URL and the sidebar's parameter lines current.

Bytes on the wire: the panel's arguments (the sums, the family of exact fits, the per-second points)
change only with vehicle, cycle, cutoff, regen limit, or when the server itself changes the parameters
(Auto-fit, reset, a link, a saved tuning). After a move made in the browser the arguments stay as they
were, so Streamlit sends a reference to the message the browser already has instead of the message.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from pathlib import Path

import numpy as np
import streamlit.components.v1 as components

from ui import components as ui_components
from ui import export, services, state, text
from willans_core import TUNED_PARAMETERS, ParameterError, PowertrainParams, exact_fit_family, limits, load_cycle
from willans_core.closed_form import tune_sums
from willans_core.netline import CITY_HIGHWAY
from willans_core.params import REGISTRY
from willans_core.simulation import simulate

FRONTEND = Path(__file__).resolve().parent / "frontend"


def _controls(registry=REGISTRY) -> dict:
    """How each tuned parameter is shown, from the parameter registry: label, unit, range, steps, definition.

    The panel's parameter list is this dict's keys, in the registry's order (sent as ``tuned``)."""
    out = {}
    for p in (p for p in registry if p.tuned):
        name = p.name
        decimals = int(p.fmt.split(".")[1].rstrip("f")) if "." in p.fmt else 0
        out[name] = {
            "label": p.display_label,
            "unit": p.display_unit,
            "factor": p.display_factor,
            "low": round(p.hard[0] * p.display_factor, 9),
            "high": round(p.hard[1] * p.display_factor, 9),
            "slider_step": p.step,
            "input_step": p.fine_step,  # the precision the box shows (it shows at least `decimals`)
            "decimals": decimals,
            "help": p.help,
        }
    return out


#: Label, unit, factor SI -> display, range, slider and box steps, decimals and definition of each tuned parameter.
CONTROLS = _controls()
CYCLE_NAMES = {"udds": "City", "hwfet": "Highway"}


_component = components.declare_component("willans_tune", path=str(FRONTEND))


# ---- the data the browser evaluates ------------------------------------------------------------------------------

_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 64


def _cycle_key(cycle) -> tuple:
    if cycle.built_in:
        return (cycle.cycle_id,)
    digest = hashlib.sha1(np.ascontiguousarray(cycle.time_s).tobytes() + cycle.speed_mps.tobytes()).hexdigest()
    return (cycle.cycle_id, cycle.name, digest)


def panel_data(vehicle, cycle, cutoff_mps: float, max_regen_w: float) -> tuple[bytes, str]:
    """(JSON bytes, id) of everything the panel draws, for one vehicle, cycle, cutoff and regen limit (cached)."""
    key = (vehicle, _cycle_key(cycle), float(cutoff_mps), float(max_regen_w))
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    cycles = [load_cycle(c) for c in CITY_HIGHWAY]
    if cycle.cycle_id not in CITY_HIGHWAY or not cycle.built_in:
        cycles.append(cycle)
    sums = tune_sums(vehicle, cycles, cutoff_mps=cutoff_mps, max_regen_w=max_regen_w)
    base = PowertrainParams(**{**vehicle.preset.as_dict(), "cutoff_mps": cutoff_mps, "max_regen_w": max_regen_w})
    run = simulate(vehicle, cycle, base)
    tr = run.traces
    sel = tr["counted"] & (tr["phase"] > 0)
    regen_on = (tr["phase"] == 2) & (tr["speed_mps"] > cutoff_mps)
    kind = np.where(tr["phase"] == 1, "p", np.where(regen_on, "r", "b"))[sel]
    family = exact_fit_family(vehicle, base=base)
    ranges = family.ranges()
    # The frontend puts names into innerHTML and Plotly text: HTML-escaped here (ui.text.chart), as text.
    names = {**CYCLE_NAMES, cycle.cycle_id: CYCLE_NAMES.get(cycle.cycle_id, text.chart(cycle.name))}
    slug = state.slug_of(vehicle.name, cycle.cycle_id)
    stems = {
        name: export.toolbar_config(ui_components.file_stem(name, slug))
        for name in ("net_line", "bidirectional", "efficiency", "family")
    }
    data = {
        "sums": sums,
        "current": cycle.cycle_id,
        "cycle_names": names,
        "table_cycles": [c.cycle_id for c in cycles],
        "table_rows": services.ENERGY_ROWS,
        "point_labels": [CYCLE_NAMES[c] for c in CITY_HIGHWAY],
        # Title and subtitle (the vehicle and cycle on a line of their own, as ui.figures.style draws them):
        # a long vehicle and cycle name fits the panel's narrow chart column.
        "titles": {
            "net_line": {"text": "Net Willans line", "subtitle": text.chart(vehicle.name)},
            "bidirectional": {
                "text": "Bi-directional Willans line",
                "subtitle": f"{text.chart(vehicle.name)} on {text.chart(cycle.name)}",
            },
            "efficiency": {"text": "Powertrain efficiency", "subtitle": "over the power range of City and Highway"},
            "family": {"text": "Family of exact fits", "subtitle": "to EPA City and Highway"},
        },
        "toolbar": stems,
        "net_height": 410,
        "tuned": list(CONTROLS),
        "controls": CONTROLS,
        "steps": {"p_w": np.round(tr["p_tractive_w"][sel], 1).tolist(), "kind": "".join(kind.tolist())},
        "family": {
            "me_pct": (100.0 * family.marginal_efficiency).tolist(),
            "rf_pct": (100.0 * family.regen_fraction).tolist(),
            "accessory_w": np.round(family.accessory_w.T, 2).tolist(),
            "offset_w": np.round(family.offset_w.T, 2).tolist(),
            "plausible": family.plausible.T.astype(int).tolist(),
            "caption": _family_caption(ranges),
        },
    }
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).encode("utf-8")
    hit = (blob, hashlib.sha1(blob).hexdigest()[:16])
    _CACHE[key] = hit
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return hit


def _family_caption(ranges) -> str:
    if not ranges.count:
        return "No grid point fits both EPA points exactly inside the plausible ranges; Auto-fit names the bound that binds."
    r = ranges.ranges
    return (
        f"{ranges.count} of {ranges.total} grid points fit both EPA points exactly with all four parameters in their "
        f"plausible ranges: ME {100 * r['marginal_efficiency'][0]:.1f}–{100 * r['marginal_efficiency'][1]:.1f} %, "
        f"offset {r['offset_w'][0]:.0f}–{r['offset_w'][1]:.0f} W, accessory {r['accessory_w'][0]:.0f}–"
        f"{r['accessory_w'][1]:.0f} W, RF {100 * r['regen_fraction'][0]:.0f}–{100 * r['regen_fraction'][1]:.0f} %."
    )


# ---- the value the browser sends, applied before the page runs ----------------------------------------------------


def _tuned(params: PowertrainParams) -> dict:
    return {name: getattr(params, name) for name in TUNED_PARAMETERS}


def _valid_seq(seq) -> bool:
    """A panel value's ``seq``: a short string or a plain integer (the panel sends "<instance>:<step>")."""
    if isinstance(seq, str):
        return 0 < len(seq) <= limits.MAX_PANEL_SEQ_CHARS
    return isinstance(seq, int) and not isinstance(seq, bool) and abs(seq) < 2**53


def _panel_value(value: dict) -> tuple[dict, set]:
    """The four parameters and the locks of a panel value; ValueError saying what is wrong with anything else.

    Only flat values of the expected kinds are read (numbers, a short list of names): a crafted websocket
    message with deep nesting or the wrong types is refused without walking into it.
    """
    params, locks = value.get("params"), value.get("locks", [])
    if not isinstance(params, dict):
        raise ValueError("the panel's parameters are not a set of named numbers")
    sent = {}
    for name in TUNED_PARAMETERS:
        number = params.get(name)
        if isinstance(number, bool) or not isinstance(number, (int, float)):
            raise ValueError(f"the panel's {name} is not a number")
        sent[name] = float(number)
    if not isinstance(locks, list) or len(locks) > limits.MAX_PANEL_LOCKS:
        raise ValueError(f"the panel's locks are not a list of at most {limits.MAX_PANEL_LOCKS} parameter names")
    if not all(isinstance(name, str) for name in locks):
        raise ValueError("the panel's locks are not parameter names")
    return sent, {name for name in locks if name in TUNED_PARAMETERS}


def apply_pending() -> None:
    """Apply a value the panel sent since the last run (parameters and locks); call before ``components.page``.

    A value is applied once (its ``seq`` names the panel instance and the step). A value out of range
    is refused with a message, and the panel is sent the server's parameters back.
    """
    state.init()
    value = state.widget(state.TUNE_WIDGET)
    state.set_widget(state.TUNE_LIVE, value is not None)
    if not isinstance(value, dict):
        return
    seq = value.get("seq")
    if not _valid_seq(seq):  # anything but a short id is not the panel's own value: refused, never compared
        if seq is not None and state.widget(state.TUNE_APPLIED) != "refused":
            state.set_widget(state.TUNE_APPLIED, "refused")
            state.set_message("error", "Not applied: the panel's value is not one the panel sends.")
        return
    if seq == state.widget(state.TUNE_APPLIED):
        return
    state.set_widget(state.TUNE_APPLIED, seq)
    try:
        sent, locks = _panel_value(value)
        params = PowertrainParams(**{**state.current_params().as_dict(), **sent})
    except (ParameterError, KeyError, TypeError, ValueError) as exc:
        state.set_message("error", f"Not applied: {text.clean(exc, 300)}")
        state.bump_revision()  # the panel shows what the server refused: send the state back
        return
    if params != state.current_params():
        state.set_params(params, from_panel=True)
    state.set_locks(locks, from_panel=True)


def panel(vehicle, cycle, params: PowertrainParams, locks: set, *, key: str):
    """Draw the panel. Its arguments change only when the server has set parameters or locks (``state.revision``)
    or the data change: the panel shows its arguments whenever their revision is new, whatever their values."""
    data, data_id = panel_data(vehicle, cycle, params.cutoff_mps, params.max_regen_w)
    current = (_tuned(params), sorted(locks))
    sent = state.widget(state.TUNE_SENT)
    rev = state.revision()
    if (
        sent is not None
        and sent["rev"] == rev
        and not state.widget(state.TUNE_LIVE)
        and (
            sent["params"],
            sent["locks"],
        )
        != current
    ):
        # A new panel (a new visit to the page) after moves made in the last one: it gets the state.
        rev = state.bump_revision()
    if sent is None or sent["rev"] != rev:
        sent = {"params": current[0], "locks": current[1], "rev": rev}
        state.set_widget(state.TUNE_SENT, sent)
    # Parameters and locks go as JSON text: Streamlit checks every dict or list argument for being a data
    # frame, and that check imports pandas and pyarrow (a second of the first page's cold start).
    return _component(
        data=data,
        data_id=data_id,
        params=json.dumps(sent["params"]),
        locks=json.dumps(sent["locks"]),
        rev=sent["rev"],
        key=key,
        default=None,
    )


__all__ = ["CONTROLS", "apply_pending", "panel", "panel_data"]
