"""Inputs that belong to one page but must survive a visit to another page and travel in a copied link.

Streamlit drops a widget's value when a page without that widget runs, so Label & range's usable energy and
what-ifs, and Compare's list of vehicles, were back at their defaults after a visit to Tune, and a copied URL
did not carry them. Each such input has a canonical value here (in the session, through ``ui.state``), the
widget is given it before it is drawn, and every value that differs from its default is in the URL
(``url_values``, written by ``state.sync_url``; read once per session by ``read_link``).

A value the user typed that is out of range is kept as typed (the box shows it for correction) and refused
with the reason below the box (:mod:`ui.field_checks`); the URL only ever carries allowed values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import streamlit as st

from ui import field_checks, state

#: Canonical values: url key -> value (``usable_kwh``: vehicle id -> kWh).
STORE = "wl_page_inputs"
#: The link's page inputs have been read (once per session).
READ = "wl_page_inputs_read"
#: How many vehicles a link's Compare list may name.
MAX_COMPARE = 60


@dataclass(frozen=True)
class Number:
    """A number box: its URL key, default, allowed range and unit (the range is the what-if engine's or the label's)."""

    key: str
    default: float
    low: float
    high: float
    unit: str = ""

    def problem(self, value) -> str | None:
        return field_checks.problem(value, self.low, self.high, self.unit)


NUMBERS = {
    spec.key: spec
    for spec in (
        Number("usable_kwh", 0.0, 0.0, 1000.0, "kWh"),
        Number("wi_mass", 0.0, -1000.0, 2000.0, "kg"),
        Number("wi_a", 100.0, 10.0, 300.0, "%"),
        Number("wi_b", 100.0, 10.0, 300.0, "%"),
        Number("wi_c", 100.0, 10.0, 300.0, "%"),
        Number("wi_cda", 0.0, -2.0, 2.0, "m²"),
        Number("wi_me", 0.0, -40.0, 40.0, "percentage points"),
        Number("wi_off", 0.0, -2000.0, 2000.0, "W"),
        Number("wi_acc", 0.0, -3000.0, 3000.0, "W"),
        Number("wi_rf", 0.0, -100.0, 100.0, "percentage points"),
        Number("wi_cut", 0.0, -30.0, 30.0, "mph"),
        Number("wi_limit", 0.0, 0.0, 2000.0, "kW"),
        Number("wi_extra", 0.0, 0.0, 8000.0, "W"),
    )
}
COMPARE = "compare"


def _store() -> dict:
    store = state.widget(STORE)
    if store is None:
        store = {"usable_kwh": {}}
        state.set_widget(STORE, store)
    return store


def read_link() -> None:
    """Take the link's page inputs (once per session, before the URL is first written); a bad one gets a notice."""
    if state.widget(READ):
        return
    state.set_widget(READ, True)
    store = _store()
    query = st.query_params
    for key, spec in NUMBERS.items():
        if key not in query:
            continue
        text = str(query.get(key))[:40]
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        why = spec.problem(value)
        if why is not None:
            state.add_notice(f"The link's {key}={text!r} is not used: {why}")
        elif key == "usable_kwh":
            store["usable_kwh"][state.vehicle_id()] = value
        else:
            store[key] = value
    if COMPARE in query:
        ids = [part.strip() for part in str(query.get(COMPARE)).split(",") if part.strip()][:MAX_COMPARE]
        store[COMPARE] = ids  # checked against the known vehicles by the Compare page, which names any it drops


def url_values() -> dict[str, str]:
    """The page inputs that differ from their defaults and are allowed, as URL values."""
    store = _store()
    out = {}
    usable = store["usable_kwh"].get(state.vehicle_id())
    if usable is not None and NUMBERS["usable_kwh"].problem(usable) is None and usable != _known_usable():
        out["usable_kwh"] = f"{usable:.6g}"
    for key, spec in NUMBERS.items():
        value = store.get(key)
        if key != "usable_kwh" and value is not None and value != spec.default and spec.problem(value) is None:
            out[key] = f"{value:.6g}"
    if store.get(COMPARE) is not None and store[COMPARE] != store.get("compare_default"):
        out[COMPARE] = ",".join(store[COMPARE])
    return out


def _known_usable() -> float:
    usable = state.current_vehicle().usable_kwh
    return float(usable) if math.isfinite(usable) else 0.0


def value(key: str):
    """The canonical value of a page input (the default when never set)."""
    store = _store()
    if key == "usable_kwh":
        return store["usable_kwh"].get(state.vehicle_id(), _known_usable())
    return store.get(key, NUMBERS[key].default)


def _keep(key: str, widget_key: str) -> None:
    store = _store()
    typed = state.widget(widget_key)
    if key == "usable_kwh":
        store["usable_kwh"][state.vehicle_id()] = typed
    else:
        store[key] = typed


def number(where, label: str, key: str, **kwargs):
    """A number box bound to page input ``key``: the value (None when refused, with the reason below the box)."""
    spec = NUMBERS[key]
    widget_key = f"w_pi_{key}"
    state.set_widget(widget_key, value(key))
    typed = where.number_input(label, key=widget_key, on_change=_keep, args=(key, widget_key), **kwargs)
    why = spec.problem(typed)
    if why is not None:
        field_checks.show(where, label, f"{why} Not applied; correct the value.")
        return None
    return typed


def whatif_from_values(params, values: dict, *, rolling_with_mass: bool = True):
    """The Label & range page's what-if from its inputs (display units, as the boxes show them)."""
    from willans_core.whatif import whatif_from_changes

    return whatif_from_changes(
        params,
        mass_delta_kg=values["wi_mass"],
        scale_a=values["wi_a"] / 100.0,
        scale_b=values["wi_b"] / 100.0,
        scale_c=values["wi_c"] / 100.0,
        cda_delta_m2=values["wi_cda"],
        marginal_efficiency_delta=values["wi_me"] / 100.0,
        offset_delta_w=values["wi_off"],
        accessory_delta_w=values["wi_acc"],
        regen_fraction_delta=values["wi_rf"] / 100.0,
        cutoff_delta_mph=values["wi_cut"],
        max_regen_kw=values["wi_limit"] if values["wi_limit"] > 0 else None,
        extra_load_w=values["wi_extra"],
        rolling_with_mass=rolling_with_mass,
    )


def whatif_values() -> dict | None:
    """The what-if inputs in use (None when one of them is refused: the page computes no what-if then)."""
    values = {key: value(key) for key in NUMBERS if key.startswith("wi_")}
    if any(NUMBERS[k].problem(v) is not None for k, v in values.items()):
        return None
    return values


def usable_kwh() -> float | None:
    """The usable energy in use for the range (None when unknown, zero or refused)."""
    usable = value("usable_kwh")
    return usable if usable and NUMBERS["usable_kwh"].problem(usable) is None else None


def compare_list(default: list[str]) -> list[str]:
    """Compare's chosen vehicle ids (``default`` until the user or a link chose)."""
    store = _store()
    store["compare_default"] = list(default)
    return list(store.get(COMPARE, default))


def chosen_compare() -> list[str] | None:
    """Compare's vehicle ids when the user or a link chose them (None: the page's default, the thesis vehicles)."""
    return _store().get(COMPARE)


def set_compare_list(ids: list[str]) -> None:
    _store()[COMPARE] = list(ids)


__all__ = ["NUMBERS", "compare_list", "number", "read_link", "set_compare_list", "url_values", "value"]
