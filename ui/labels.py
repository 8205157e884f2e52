"""Words for people: cycle names, parameter labels with a one-sentence definition, column names with units.

One place for the text every page shows (tooltips ``help=``, chart legends, table headers), so a
parameter is called and explained the same way everywhere. The definitions follow METHOD.md §2–§7
and the thesis's equation numbers. The powertrain parameters' labels and definitions are the core's
registry's (``willans_core.params.REGISTRY``); ``PARAMETERS`` holds the other quantities' until the
registry covers them.
"""

from __future__ import annotations

from willans_core.params import REGISTRY

#: What a reader calls each built-in cycle (titles and legends keep the official name nearby).
CYCLE_LABELS = {
    "udds": "City",
    "hwfet": "Highway",
    "us06": "US06",
    "us06-city": "US06 City",
    "us06-highway": "US06 Highway",
    "ftp75": "FTP-75",
    "sc03": "SC03",
    "nycc": "New York City",
    "wltc3b": "WLTC 3b",
}


def cycle_label(cycle_id: str, name: str | None = None) -> str:
    """City, Highway, … for a cycle id; an uploaded cycle keeps its own ``name`` (or its id)."""
    return CYCLE_LABELS.get(cycle_id, name or cycle_id)


#: The powertrain parameters' labels, units and definitions come from the core's registry (one place).
_REGISTRY = {**{p.name: p for p in REGISTRY}, **{p.public_name: p for p in REGISTRY}}

#: Every other quantity a page names: label (with symbol), unit as shown, one-sentence definition.
#: (Candidates for the registry when it grows beyond the powertrain parameters.)
PARAMETERS = {
    "charge_efficiency": {
        "label": "charging efficiency η_chrg",
        "unit": "%",
        "help": "The share of the AC energy from the wall that ends up usable in the battery, E_usable/E_recharge,AC; "
        "it turns EPA's MPGe into DC battery energy (Eq. 3.22–3.23).",
    },
    "inertia_factor": {
        "label": "rotating-inertia factor f_i",
        "unit": "",
        "help": "How much heavier the car feels when it speeds up, because wheels and motor spin up too: "
        "the inertia force is m·f_i·a with f_i = 1.04 (Eq. 3.6).",
    },
    "alpha": {
        "label": "regen-active share α",
        "unit": "",
        "help": "The share of the cycle's braking energy at the wheels that falls in seconds where regen works "
        "(above the cutoff, below the power limit); α = 1 with neither (Eq. 4.4).",
    },
    "beta": {
        "label": "moving share β",
        "unit": "",
        "help": "The share of the cycle's time the car is moving, so the share of time the offset is paid (Eq. 4.5).",
    },
    "marginal_efficiency_net": {
        "label": "net marginal efficiency ME_net",
        "unit": "%",
        "help": "1/slope of the net Willans line through the City and Highway points; it mixes propel, regen and "
        "idle, so it is not an efficiency and may exceed 100 %.",
    },
    "offset_net_kw": {
        "label": "net offset offset_net",
        "unit": "kW",
        "help": "Where the net Willans line meets zero tractive power: the battery power the line gives for a car "
        "that needs no power at the wheels.",
    },
    "a_lbf": {"label": "road-load A", "unit": "lbf", "help": "EPA's constant road-load term (rolling resistance)."},
    "b_lbf_per_mph": {
        "label": "road-load B",
        "unit": "lbf/mph",
        "help": "EPA's road-load term that grows with speed (drivetrain and tyre losses).",
    },
    "c_lbf_per_mph2": {
        "label": "road-load C",
        "unit": "lbf/mph²",
        "help": "EPA's road-load term that grows with the square of speed (aerodynamic drag).",
    },
    "test_mass_kg": {
        "label": "test mass",
        "unit": "kg",
        "help": "EPA's equivalent test weight (ETW): the mass the dynamometer simulates.",
    },
}


def label(name: str, with_unit: bool = True) -> str:
    """A parameter's label, with its unit in brackets unless it has none ("marginal efficiency ME [%]")."""
    if name in _REGISTRY:
        spec = _REGISTRY[name]
        text, unit = spec.display_label, spec.display_unit
    else:
        text, unit = PARAMETERS[name]["label"], PARAMETERS[name]["unit"]
    return f"{text} [{unit}]" if with_unit and unit else text


def help_text(name: str) -> str:
    """A parameter's one-sentence definition (for ``help=``)."""
    return _REGISTRY[name].help if name in _REGISTRY else PARAMETERS[name]["help"]


#: Column names in words with units, for tables people read (the CSV keeps the same words).
COLUMNS = {
    "vehicle_id": "vehicle id",
    "name": "vehicle",
    "make": "make",
    "model_year": "model year",
    "drive": "drive",
    "test_mass_kg": "test mass [kg]",
    "city_mpge": "City [MPGe]",
    "highway_mpge": "Highway [MPGe]",
    "marginal_efficiency_net": "ME_net [%]",
    "offset_net_kw": "offset_net [kW]",
    **{f"fit_{p.name}": f"fitted {p.display_label} [{p.display_unit}]" for p in REGISTRY if p.tuned},
    "fit_status": "fit result",
    "fit_plausible": "plausible fit",
}


def signed_pct(value: float, decimals: int = 2) -> str:
    """A signed percentage that never shows "-0.00 %" (a value that rounds to zero shows as +0.00 %)."""
    rounded = round(value, decimals)
    return f"{0.0 if rounded == 0 else rounded:+.{decimals}f} %"
