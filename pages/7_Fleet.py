"""Fleet: every battery-electric vehicle of the EPA Test Car List, fitted at once."""

import pandas as pd
import streamlit as st

from ui import components, figures, state
from willans_core.catalogue import catalogue_facets
from willans_core.fleet import fleet_results

components.page("Fleet")
st.title("Fleet")
st.caption(
    "Every battery-electric vehicle the EPA tested 2011–2023 (Test Car List, first listings): the EPA net Willans "
    "line of each, and an auto-fit of the four parameters (the Tune page's rule, vectorised). "
    "Click a point to tune that vehicle."
)


@st.cache_data(show_spinner="Fitting every vehicle…")
def fleet_table(charge_efficiency: float) -> pd.DataFrame:
    """All catalogue vehicles' results (about half a second; cached per charging efficiency)."""
    return pd.DataFrame(fleet_results(charge_efficiency=charge_efficiency).columns())


charge = st.session_state[state.CHARGE]
df = fleet_table(charge)
facets = catalogue_facets()
c1, c2, c3, c4 = st.columns([2, 3, 2, 2])
years = c1.slider(
    "model years",
    min(facets["years"]),
    max(facets["years"]),
    (min(facets["years"]), max(facets["years"])),
    key="w_fleet_years",
)
makes = c2.multiselect("makes (none = all)", facets["makes"], key="w_fleet_makes")
drives = c3.multiselect("drive (none = all)", facets["drives"], key="w_fleet_drives")
color_by = c4.radio(
    "colour by",
    ["make", "model_year", "drive"],
    format_func={"make": "make", "model_year": "year", "drive": "drive"}.get,
    key="w_fleet_color",
    horizontal=True,
)
st.caption(f"Charging efficiency {charge:.3f} for every catalogue vehicle (change it on the Vehicle & cycle page).")

shown = df[(df.model_year >= years[0]) & (df.model_year <= years[1])]
if makes:
    shown = shown[shown.make.isin(makes)]
if drives:
    shown = shown[shown.drive.isin(drives)]

m1, m2, m3 = st.columns(3)
m1.metric("vehicles shown", f"{len(shown)} of {len(df)}")
m2.metric("with a plausible exact fit", int(shown.fit_plausible.sum()))
m3.metric("without", int((~shown.fit_plausible).sum()))

if shown.empty:
    st.info("No vehicle matches these filters; widen the years or clear the makes and drives.")
    st.stop()

plot = shown.assign(
    me_net_pct=100 * shown.marginal_efficiency_net,
    fit_me_pct=100 * shown.fit_marginal_efficiency,
)


def _open(event) -> None:
    points = (event or {}).get("selection", {}).get("points", [])
    if not points:
        return
    vehicle_id = points[0]["customdata"][0]
    state.set_vehicle(vehicle_id)
    results = fleet_results(vehicles=None, charge_efficiency=charge)
    state.set_params(results.fit_params(vehicle_id))
    st.session_state[state.FIT_MESSAGE] = (
        "info",
        f"Opened from the Fleet page with its auto-fit parameters ({vehicle_id}).",
    )
    st.switch_page("pages/2_Tune.py")


fig, data = figures.fleet_scatter(
    plot, "offset_net_kw", "me_net_pct", color_by, "EPA net Willans lines", "offset_net [kW]", "ME_net [%]"
)
_open(components.chart(fig, data, "fleet_netlines", on_select="rerun"))
fig, data = figures.fleet_scatter(
    plot,
    "fit_offset_w",
    "fit_me_pct",
    color_by,
    "Auto-fit: ME against offset (× = not plausible)",
    "fitted offset [W]",
    "fitted ME [%]",
)
_open(components.chart(fig, data, "fleet_fits", on_select="rerun"))

columns = [
    "vehicle_id",
    "name",
    "make",
    "model_year",
    "drive",
    "test_mass_kg",
    "city_mpge",
    "highway_mpge",
    "marginal_efficiency_net",
    "offset_net_kw",
    "fit_marginal_efficiency",
    "fit_offset_w",
    "fit_accessory_w",
    "fit_regen_fraction",
    "fit_status",
]
components.table(shown[columns], "fleet_table", key="fleet_table")
