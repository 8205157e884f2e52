"""Compare: any vehicles side by side (thesis, EPA catalogue, or the custom one): net lines, ME_net, fits."""

import streamlit as st

from ui import components, glossary, page_figures, page_inputs, services, state, text
from willans_core import load_vehicle, vehicle_ids
from willans_core.search import search_rows

current, _cycle, _params = components.page("Compare")
st.title("Compare")
st.caption(
    f"Any vehicles side by side: their EPA {glossary.link('net Willans line', 'net Willans lines')}, ME_net and net "
    "offset, their preset parameters and "
    "this tool's Auto-fit. The eight thesis vehicles come first; type part of a make, model or year to add any "
    "EPA catalogue vehicle, or your custom vehicle while it is the current one."
)

#: Every vehicle a user can add: thesis first, then the EPA catalogue; the custom one while it is in use.
NAMES = {row["id"]: row["label"] for row in search_rows("", limit=None)}
for vid in vehicle_ids():
    NAMES[vid] = load_vehicle(vid).name
if state.vehicle_id() not in NAMES:
    NAMES[state.vehicle_id()] = f"{current.name} (custom)"
# The list lives in the session and the URL (ui/page_inputs): a visit to another page or a copied link keeps it.
default = list(vehicle_ids()) + ([state.vehicle_id()] if state.vehicle_id() not in vehicle_ids() else [])
wanted = page_inputs.compare_list(default)
unknown = [v for v in wanted if v not in NAMES]
if unknown:  # a custom vehicle that is no longer current, or an id a link named that no vehicle has
    st.warning(
        f"Left out of the comparison, not known here: {text.plain(', '.join(unknown[:5]))}"
        + (" …" if len(unknown) > 5 else "")
        + ". (A custom vehicle can be compared while it is the current one.)"
    )
    wanted = [v for v in wanted if v in NAMES]
    if not state.first_run():  # a first run's rest (ui.components.rest_of_page) shows this warning again
        page_inputs.set_compare_list(wanted)
state.set_widget("w_compare_vehicles", wanted)


def pickers() -> None:
    """The list of vehicles (in the session and the URL, ui/page_inputs) and the per-tonne switch."""
    st.multiselect(
        "vehicles to compare",
        options=list(NAMES),
        format_func=NAMES.get,
        key="w_compare_vehicles",
        on_change=lambda: page_inputs.set_compare_list(state.widget("w_compare_vehicles")),
        placeholder="type part of a make, model or year",
        help="Thesis vehicles use their thesis presets (Table 4.6); EPA catalogue vehicles the charging efficiency "
        "set on the Vehicle & cycle page.",
    )
    st.toggle(
        "normalise by test mass (per tonne)",
        key="w_compare_norm",
        help="Divide each power by the vehicle's EPA test mass in tonnes, so heavy and light cars share one scale.",
    )


# The pickers sit under the chart they fill. On a session's first run the chart comes first and they come with the
# rest of the page (ui.components.rest_of_page), so the chart reads them from the session.
[per_tonne] = state.widget_values({"w_compare_norm": False})
if not wanted:
    st.info("Pick at least one vehicle to compare.")
    pickers()
    st.stop()


vehicles = [v for v in (state.compared_vehicle(vid, current) for vid in wanted) if v is not None]
with st.spinner("Fitting the chosen vehicles…"):
    df = services.compare_rows(vehicles)

components.chart(*page_figures.compare(vehicles, per_tonne=per_tonne)["compare_netlines"], "compare_netlines")
components.rest_of_page()
pickers()
columns = [
    "vehicle",
    "source",
    "test mass [kg]",
    "ME_net [%]",
    "offset_net [kW]",
    "preset ME [%]",
    "preset offset [W]",
    "preset accessory load [W]",
    "preset RF [%]",
    "fitted ME [%]",
    "fitted offset [W]",
    "fitted accessory load [W]",
    "fitted RF [%]",
    "plausible fit",
    "fit result",
]
#: Short headers without units, so the fifteen columns fit the main column at 1920 px; each header's
#: tooltip and the CSV keep the full name with its unit.
SHORT = {
    "test mass [kg]": "mass",
    "ME_net [%]": "ME_net",
    "offset_net [kW]": "offset_net",
    "preset ME [%]": "preset ME",
    "preset offset [W]": "preset offset",
    "preset accessory load [W]": "preset acc.",
    "preset RF [%]": "preset RF",
    "fitted ME [%]": "fit ME",
    "fitted offset [W]": "fit offset",
    "fitted accessory load [W]": "fit acc.",
    "fitted RF [%]": "fit RF",
    "plausible fit": "plausible",
}
#: Widths [px], each the header's or the widest value's, adding up to less than the main column's 1460 px
#: at 1920 × 1080 (the grid's border takes a little).
WIDTHS = dict(
    zip(
        columns,
        (218, 96, 64, 70, 84, 76, 90, 80, 74, 64, 78, 68, 60, 72, 240),
        strict=True,
    )
)
components.table(df[columns], "compare_table", key="compare_table", decimals=2, short=SHORT, widths=WIDTHS)
st.caption(
    "Preset: thesis Table 4.6 for a thesis vehicle, the middle of the plausible ranges for the others. "
    "Fitted: this tool's Auto-fit to EPA City and Highway (RF 94 % unless the data need less; see the Tune page). "
    "Where no exact fit exists the fitted columns hold the closest fit, and 'fit result' says how far it misses. "
    "Units: mass kg, ME and RF %, offset_net kW, offset and accessory load (acc.) W; each header's tooltip "
    "gives its full name."
)
