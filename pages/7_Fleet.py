"""Fleet: every battery-electric vehicle of the EPA Test Car List, fitted at once."""

from dataclasses import replace

import pandas as pd
import streamlit as st

from ui import components, glossary, page_figures, state
from willans_core import load_vehicle
from willans_core.catalogue import catalogue_facets
from willans_core.fleet import ETA_SEARCH_RANGE, FIT_CLASSES, fleet_results, platform_summary
from willans_core.search import models_by_year

components.page("Fleet")
st.title("Fleet")
_YEARS = catalogue_facets()["years"]
st.caption(
    f"Every battery-electric vehicle the EPA tested {_YEARS[0]:d}–{_YEARS[-1]:d} (Test Car List, one row per test; a test EPA listed "
    "again for later model years counts once and answers to each of those years): the EPA "
    f"{glossary.link('net Willans line')} of each, with its {glossary.link('charging efficiency η_chrg')}, "
    "an auto-fit of the four parameters (the Tune page's rule, vectorised) and why a fit fails. "
    "Click a point or a table row to tune that vehicle."
)


@st.cache_data(show_spinner=False)  # the page shows the running state (components.running)
def fleet_data(charge_efficiency: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """All catalogue vehicles' results and the platform summary (cached per charging efficiency)."""
    results = fleet_results(charge_efficiency=charge_efficiency)
    df = pd.DataFrame(results.columns())
    df["listed_years"] = [";".join(map(str, y)) for y in df.model_years]
    df["flags"] = [";".join(f) for f in df.data_flags]
    return df, pd.DataFrame(platform_summary(results))


@st.cache_data(show_spinner=False)
def make_models(make: str) -> pd.DataFrame:
    return pd.DataFrame(models_by_year(make))


charge = state.charge_efficiency()
with components.running(f"Fitting every vehicle of the Test Car List at charging efficiency {charge:.3f}…") as done:
    df, platforms = fleet_data(charge)  # seconds the first time per charging efficiency, then kept
    done(f"{len(df)} vehicles fitted at charging efficiency {charge:.3f}")
facets = catalogue_facets()
#: The filters' first values (the slider: every year).
FILTER_DEFAULTS = {
    "w_fleet_years": (min(facets["years"]), max(facets["years"])),
    "w_fleet_makes": [],
    "w_fleet_drives": [],
    "w_fleet_classes": [],
    "w_fleet_color": "fit_class_text",
}
# The filters and counts sit under the first chart, which they filter. On a session's first run the chart comes
# first and they come with the rest of the page (ui.components.rest_of_page), so the chart reads them from the session.
years, makes, drives, classes, color_by = state.widget_values(FILTER_DEFAULTS)
years = tuple(years)


def filters() -> None:
    """The filters (their values are read above, from the session) and what the fits assume."""
    c1, c2, c3, c4 = st.columns([2, 3, 2, 3])
    c1.slider("model years (any listed year)", min(facets["years"]), max(facets["years"]), key="w_fleet_years")
    c2.multiselect("makes (none = all)", facets["makes"], key="w_fleet_makes")
    c3.multiselect("drive (none = all)", facets["drives"], key="w_fleet_drives")
    c4.multiselect("fit class (none = all)", list(FIT_CLASSES), format_func=FIT_CLASSES.get, key="w_fleet_classes")
    st.radio(
        "colour by",
        ["fit_class_text", "make", "model_year", "drive"],
        format_func={"fit_class_text": "fit class", "make": "make", "model_year": "year", "drive": "drive"}.get,
        key="w_fleet_color",
        horizontal=True,
    )
    st.caption(
        f"Charging efficiency {charge:.3f} for every catalogue vehicle (change it on the Vehicle & cycle page); "
        f"the η window is searched over {ETA_SEARCH_RANGE[0]:.2f}–{ETA_SEARCH_RANGE[1]:.2f}."
    )


in_years = df.model_years.map(lambda ys: any(years[0] <= y <= years[1] for y in ys))
shown = df[in_years]
if makes:
    shown = shown[shown.make.isin(makes)]
if drives:
    shown = shown[shown.drive.isin(drives)]
if classes:
    shown = shown[shown.fit_class.isin(classes)]


def counts_and_why() -> None:
    """How many vehicles are shown, by fit class, and why a fit fails (drawn only while open)."""
    # Widths by what each shows: "314 of 314" and "beyond the model at any η" did not fit an equal column at 1366 px.
    metrics = st.columns([1.7] + [1.6 if len(words) > 20 else 1.1 for words in FIT_CLASSES.values()])
    metrics[0].metric("vehicles shown", f"{len(shown)} of {len(df)}")
    for column, (key, words) in zip(metrics[1:], FIT_CLASSES.items(), strict=True):
        column.metric(words, int((shown.fit_class == key).sum()))

    # Drawn only while open (a rerun on each toggle): its table loads the grid's code, which nothing above it needs.
    why = st.expander(
        "Why a fit fails: η_chrg, platforms and the City/Highway ratio", key="w_fleet_why", on_change="rerun"
    )
    if why.open:
        with why:
            st.markdown(
                "The Test Car List gives AC energy; the model needs the battery's DC energy, **η_chrg × AC** (Eq. 3.22). "
                "No source gives η_chrg per vehicle, so every catalogue vehicle uses the same guess "
                f"({charge:.2f}). For each vehicle the page finds the **η window**: the lowest and highest η_chrg in "
                f"{ETA_SEARCH_RANGE[0]:.2f}–{ETA_SEARCH_RANGE[1]:.2f} at which a fit inside the plausible ranges hits "
                "both EPA values exactly, and the bound that closes each end.\n\n"
                "- **fits at the default η**: the guess is inside the window.\n"
                "- **needs a lower / higher η**: the window lies below / above the guess. This is a wrong guess for that "
                "car, not a fault of the model. Such cars cluster by **platform** (table below): VW MEB, Toyota e-TNGA, "
                "Volvo/Polestar, Audi e-tron and Hyundai E-GMP fit only at lower η, Mercedes EQS/EQE only at higher η. "
                "Cars sharing a motor, inverter and charger share their losses, so a platform needing another η is what "
                "one would expect.\n"
                "- **beyond the model at any η**: η scales City and Highway alike, so it cannot change a car's "
                "**City/Highway MPGe ratio**. With plausible parameters the model reaches only a band of ratios for each "
                "car's road load (columns *model ratio min/max*, typically about 0.9 to 1.3); a car outside its band, or "
                "one needing η outside the range searched, is beyond what this model represents.\n"
                "- **suspect data**: no plausible fit, and the row is more than 5 % from its own model's fueleconomy.gov "
                "label (flag `fe_far_from_label`): the data are more likely wrong than the model."
            )
            components.table(platforms, "fleet_platforms", key="fleet_platforms")


if shown.empty:
    st.info("No vehicle matches these filters; widen the years or clear the makes, drives and classes.")
    filters()
    counts_and_why()
    st.stop()


def _open(vehicle_id: str, open_id: str | None = None) -> None:
    """Go to Tune with this vehicle and its auto-fit (from the cached table: no re-fit)."""
    row = df[df.vehicle_id == vehicle_id].iloc[0]
    state.set_vehicle(open_id or vehicle_id)
    preset = load_vehicle(vehicle_id).preset
    state.set_params(
        replace(
            preset,
            marginal_efficiency=float(row.fit_marginal_efficiency),
            offset_w=float(row.fit_offset_w),
            accessory_w=float(row.fit_accessory_w),
            regen_fraction=float(row.fit_regen_fraction),
        )
    )
    state.set_message(
        "info",
        f"Opened from the Fleet page with its auto-fit parameters ({open_id or vehicle_id}; {row.fit_class_text}, "
        f"η window {row.eta_window}).",
    )
    st.switch_page("pages/2_Tune.py")


def _open_point(event) -> None:
    points = (event or {}).get("selection", {}).get("points", [])
    if points:
        _open(points[0]["customdata"][0])


figs = page_figures.fleet(shown, color_by, key=(charge, years, tuple(makes), tuple(drives), tuple(classes)))
_open_point(components.chart(*figs["fleet_netlines"], "fleet_netlines", on_select="rerun"))
components.rest_of_page()
filters()
counts_and_why()
_open_point(components.chart(*figs["fleet_fits"], "fleet_fits", on_select="rerun"))

columns = [
    "vehicle_id",
    "name",
    "listed_years",
    "drive",
    "test_mass_kg",
    "city_mpge",
    "highway_mpge",
    "city_highway_ratio",
    "model_ratio_min",
    "model_ratio_max",
    "fit_class_text",
    "eta_window",
    "eta_window_low_limit",
    "eta_window_high_limit",
    "binding_bound",
    "flags",
    "marginal_efficiency_net",
    "offset_net_kw",
    "fit_marginal_efficiency",
    "fit_offset_w",
    "fit_accessory_w",
    "fit_regen_fraction",
    "fit_status",
]
table = shown[columns].reset_index(drop=True)
event = components.table(table, "fleet_table", key="fleet_table", on_select="rerun")
picked = (event or {}).get("selection", {}).get("rows", [])
if picked:
    _open(table.vehicle_id[picked[0]])

st.subheader("Browse a make")
st.caption("Pick a make to see its models by model year, carry-over years included, and open one on Tune.")
b1, b2 = st.columns([1, 3])
make = b1.selectbox("make", facets["makes"], index=None, placeholder="choose a make", key="w_fleet_browse_make")
if make:
    models = make_models(make)
    grid = models.pivot_table(index="model", columns="model_year", values="vehicle_id", aggfunc="count", fill_value=0)
    st.dataframe(grid.astype(int).astype(str).replace("0", ""), width="stretch")
    options = list(range(len(models)))
    choice = b2.selectbox(
        "vehicle and year",
        options,
        format_func=lambda i: f"{models.name[i]} · {models.drive[i]} · {models.listing[i]} · {models.open_id[i]}",
        key="w_fleet_browse_vehicle",
    )
    if b2.button("Open on Tune", key="w_fleet_browse_open", type="primary"):
        _open(models.vehicle_id[choice], models.open_id[choice])
