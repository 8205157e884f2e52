"""The words the pages use, explained once (the Learn page's Glossary), the thesis the method comes from, and
links from a page's jargon to its explanation.

``link(term)`` gives a Markdown link to the term's entry on the Learn page (``TERMS``: anchor, words); pages put it
next to the jargon they print (MPGe, UDDS, prior, the 0.7 cap, ...) and the sidebar links the whole glossary.
"""

from __future__ import annotations

#: The thesis the method is taken from: author, title, degree, institution, place and year, and where to find it.
THESIS = {
    "author": "Dan Raymond Harvey",
    "title": "Willans Line Modeling for Powertrain Analysis and Energy Consumption of Electric Vehicles",
    "degree": "Master of Science thesis in Mechanical Engineering",
    "institution": "Virginia Polytechnic Institute and State University (Virginia Tech)",
    "place": "Blacksburg, VA",
    "year": 2021,
    "where": "Virginia Tech's open repository VTechWorks (vtechworks.lib.vt.edu; search for the title)",
}

#: One line naming the thesis, for captions and documents.
CITATION = (
    f"{THESIS['author']}, *{THESIS['title']}*, {THESIS['degree']}, {THESIS['institution']}, {THESIS['place']}, "
    f"June {THESIS['year']}; available from {THESIS['where']}."
)

#: The URL path of the Learn page (ui.components.NAVIGATION) and the anchor of the glossary section.
LEARN_PATH = "Learn"  # relative to the app root, where every page is
GLOSSARY_ANCHOR = "glossary"

#: term -> (anchor, explanation). Equation and table numbers are the thesis's (docs/METHOD.md says so too).
TERMS: dict[str, tuple[str, str]] = {
    "MPGe": (
        "mpge",
        "Miles per gallon equivalent: EPA's energy use figure, miles per 33.705 kWh taken from the wall (the energy "
        "in a gallon of gasoline). Higher is better; the app turns it into DC Wh/mi with the charging efficiency.",
    ),
    "UDDS / City": (
        "udds",
        "The Urban Dynamometer Driving Schedule, EPA's City test: 7.45 miles of stop-and-go driving in 1,369 s, "
        "with 17 stops.",
    ),
    "HWFET / Highway": (
        "hwfet",
        "The Highway Fuel Economy Test, EPA's Highway test: 10.26 miles in 765 s, about 48 mph on average, no stops.",
    ),
    "US06": ("us06", "EPA's aggressive test: hard accelerations and speeds up to 80 mph; its City and Highway parts."),
    "road load A, B, C": (
        "abc",
        "EPA's coast-down fit of the force that holds a car back: F = A + B·v + C·v² (lbf, v in mph). A is mostly "
        "rolling resistance, B speed-dependent drivetrain and tyre losses, C aerodynamic drag.",
    ),
    "test mass (ETW)": ("etw", "EPA's equivalent test weight: the mass the dynamometer simulates."),
    "Willans line": (
        "willans",
        "A straight line from output power to input power: input = slope·output + offset (Eq. 4.1); 1/slope is the "
        "marginal efficiency.",
    ),
    "net Willans line": (
        "net-line",
        "The line through a car's City and Highway points (cycle-average power at the wheels against from the "
        "battery); 1/slope is ME_net, which mixes driving, braking and standing and so can exceed 100 %.",
    ),
    "exact fit / family": (
        "family",
        "Four parameters and two EPA numbers: every (ME, RF) has one (offset, accessory load) that hits both, so "
        "the exact fits form a family; Auto-fit picks one of them by a stated rule.",
    ),
    "plausible range": (
        "plausible",
        "The range each parameter is expected in for a production EV (ME 86-98 %, offset 0-1000 W, accessory "
        "300-850 W, RF 75-95 %); the thesis's tuning ranges.",
    ),
    "prior": ("prior", "What is assumed before the data: here each parameter uniform over its plausible range."),
    "posterior": (
        "posterior",
        "What the prior becomes once the EPA numbers, with their test-to-test spread, are taken into account: the "
        "parameter sets consistent with the data, each with its weight.",
    ),
    "Monte Carlo": (
        "monte-carlo",
        "Computing with many random draws: here tens of thousands of parameter sets drawn and weighted to form the "
        "posterior; the result is fixed by its seed.",
    ),
    "interval (90 %)": (
        "interval",
        "A range holding 90 % of the posterior's weight. Shown with a fit, it is the shortest such range that "
        "contains the fit (docs/METHOD.md, The fit and its interval).",
    ),
    "0.7 cap": (
        "cap",
        "EPA's derived 5-cycle label method: the label value is at most 0.7 × the unadjusted test result (a 30 % "
        "cut), which binds for every EV above 65.6 MPGe City.",
    ),
    "charging efficiency η_chrg": (
        "eta",
        "The share of the wall energy that ends up usable in the battery (Eq. 3.22-3.23); EPA's catalogue gives "
        "none, so 0.88 is assumed there.",
    ),
    "Eq. 4.x, Table 4.x": (
        "thesis-numbers",
        "Equation and table numbers of the thesis the method comes from (see The thesis, below), so the app, its "
        "documents and the thesis point at the same place.",
    ),
}


def link(term: str, shown: str | None = None) -> str:
    """A Markdown link from a page's jargon to its explanation on the Learn page."""
    anchor = TERMS[term][0]
    return f"[{shown or term}]({LEARN_PATH}#{anchor})"


def citation() -> str:
    """The thesis, as one Markdown sentence (:data:`CITATION`)."""
    return CITATION


def glossary_link(shown: str = "Glossary") -> str:
    return f"[{shown}]({LEARN_PATH}#{GLOSSARY_ANCHOR})"


__all__ = ["CITATION", "TERMS", "THESIS", "citation", "glossary_link", "link"]
