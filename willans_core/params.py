"""The parameter registry: every fact about each powertrain parameter, written once.

Each :class:`Param` holds the SI field name, its public name and unit (the
CLI's, the JSON's and the URL's: fractions, W, mph, kW), the unit and factor
shown to people (percent for ME and RF), the hard, plausible and sweep
ranges, a label, symbol and one-sentence definition, the widget step and
format, the URL key and the CLI flag. ``PowertrainParams`` validation, the
CLI flags, the URL codec, the widget specs and the JSON, SQLite, report and
fleet rows are generated from :data:`REGISTRY`.

Adding a parameter: one :class:`Param` entry here, a field on
:class:`~willans_core.powertrain.PowertrainParams`, and its physics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from .errors import ParameterError
from .units import MPS_PER_MPH

#: Public (CLI, JSON, URL) value meaning "no regen power limit".
NO_LIMIT = "none"


@dataclass(frozen=True, kw_only=True)
class Param:
    """One powertrain parameter.

    Public value = SI value × ``public_factor``; displayed value = SI value ×
    ``display_factor``. Ranges are in SI units.
    """

    name: str  # PowertrainParams field, SI
    public_name: str  # CLI dest, JSON key
    public_unit: str
    public_factor: float  # public value = SI value × public_factor
    display_unit: str
    display_factor: float  # value shown to people = SI value × display_factor
    label: str
    symbol: str
    help: str
    hard: tuple[float, float]
    plausible: tuple[float, float] | None = None
    sweep: tuple[float, float] | None = None
    step: float  # slider step, display units (number inputs step a tenth of it)
    fmt: str  # printf format of a number input, display units: shows a tenth of ``step``
    url_key: str
    cli_flag: str
    tuned: bool = False
    none_is_inf: bool = False  # the public value None / "none" means +inf (no limit)

    def to_public(self, si_value: float):
        """SI value → public value (None for an infinite limit)."""
        if self.none_is_inf and math.isinf(si_value):
            return None
        return si_value * self.public_factor

    @property
    def fine_step(self) -> float:
        """Number-input step, display units (the precision ``fmt`` shows)."""
        return self.step / 10.0

    @property
    def display_label(self) -> str:
        """Label with symbol, as widgets and tables show it ("marginal efficiency ME")."""
        return f"{self.label} {self.symbol}" if self._symbol_is_a_name else self.label

    @property
    def short_label(self) -> str:
        """The name where space is short, as charts' axes and interval tables show it ("ME", "offset")."""
        return self.symbol if self._symbol_is_a_name else self.label

    @property
    def _symbol_is_a_name(self) -> bool:
        return self.symbol.isalpha() and self.symbol.isupper()  # ME, RF: the names people use

    @property
    def step_decimals(self) -> int:
        """Decimals that show a display value to the slider's step (step 0.1: 1, step 1: 0)."""
        return max(0, -math.floor(math.log10(self.step) + 1e-9))

    def format_display(self, si_value: float) -> str:
        """The value as people read it, with its unit ("92.00 %", "143.0 W", "none" for no limit)."""
        if self.none_is_inf and math.isinf(si_value):
            return "none"
        return f"{self.fmt % self.to_display(si_value)} {self.display_unit}"

    def to_display(self, si_value: float) -> float:
        """SI value → the value shown to people (display units)."""
        return si_value * self.display_factor

    def from_display(self, value: float) -> float:
        """Value shown to people (display units) → SI value."""
        return value / self.display_factor

    @property
    def public_range(self) -> tuple[float, float]:
        """The hard range in public units (the CLI's, the JSON's and the URL's)."""
        low, high = self.hard
        return low * self.public_factor, high * self.public_factor

    @property
    def allowed_text(self) -> str:
        """The allowed public values, in words."""
        if self.none_is_inf:
            return f"a positive number in {self.public_unit} or {NO_LIMIT!r}"
        low, high = self.public_range
        hint = " (fractions, not percent)" if self.public_unit == "fraction" else ""
        unit = "" if self.public_unit == "fraction" else f" {self.public_unit}"
        return f"{low:g} to {high:g}{unit}{hint}"

    def from_public(self, value, *, source: str | None = None, text: bool = True) -> float:
        """Public value (number, or None/"none" for a limit) → validated SI value.

        ``text``: also accept numbers written as text (a CLI flag, a URL value);
        JSON files must hold numbers. Raises ParameterError naming ``source``
        (e.g. ``--offset-w``) and what is allowed.
        """
        where = source or self.public_name
        if self.none_is_inf and value is None:
            return math.inf
        if self.none_is_inf and text and isinstance(value, str) and value.strip().lower() == NO_LIMIT:
            return math.inf
        if isinstance(value, str) and text:
            try:
                value = float(value)
            except ValueError:
                raise ParameterError(f"{where} = {value[:40]!r} is not a number; allowed {self.allowed_text}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where} must be a finite number, got {value!r:.40}; allowed {self.allowed_text}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"{where} must be a finite number, got {value!r}; allowed {self.allowed_text}")
        if self.none_is_inf and value <= 0:
            raise ParameterError(f"{where} must be positive, got {value:g}; allowed {self.allowed_text}")
        si = value / self.public_factor
        low, high = self.hard
        ok = low <= si <= high
        if not ok:
            raise ParameterError(f"{where} = {value:g} is out of range; allowed {self.allowed_text}")
        return si


REGISTRY: tuple[Param, ...] = (
    Param(
        name="marginal_efficiency",
        public_name="marginal_efficiency",
        public_unit="fraction",
        public_factor=1.0,
        display_unit="%",
        display_factor=100.0,
        label="marginal efficiency",
        symbol="ME",
        help="The slope of the Willans line: each extra watt at the wheels costs 1/ME watts from the battery when "
        "driving, and braking returns ME of each regen watt.",
        hard=(0.60, 1.00),  # METHOD.md §5
        plausible=(0.86, 0.98),  # METHOD.md §5, the thesis's tuning range
        sweep=(0.60, 1.00),  # METHOD.md §7
        step=0.1,
        fmt="%.2f",
        url_key="me",
        cli_flag="--marginal-efficiency",
        tuned=True,
    ),
    Param(
        name="offset_w",
        public_name="offset_w",
        public_unit="W",
        public_factor=1.0,
        display_unit="W",
        display_factor=1.0,
        label="offset",
        symbol="P_offset",
        help="A constant powertrain loss drawn in every second the car moves, whatever the load (the Willans "
        "line's intercept).",
        hard=(0.0, 2000.0),
        plausible=(0.0, 1000.0),
        sweep=(0.0, 1000.0),
        step=1.0,
        fmt="%.1f",
        url_key="offset_w",
        cli_flag="--offset-w",
        tuned=True,
    ),
    Param(
        name="accessory_w",
        public_name="accessory_w",
        public_unit="W",
        public_factor=1.0,
        display_unit="W",
        display_factor=1.0,
        label="accessory load",
        symbol="P_accy",
        help="Always-on electrical load (controls, pumps, cabin) drawn every second, standing still or moving.",
        hard=(0.0, 10000.0),  # a cabin heater in winter draws up to about 6-7 kW on top of the base load
        plausible=(300.0, 850.0),
        sweep=(0.0, 1500.0),
        step=1.0,
        fmt="%.1f",
        url_key="accessory_w",
        cli_flag="--accessory-w",
        tuned=True,
    ),
    Param(
        name="regen_fraction",
        public_name="regen_fraction",
        public_unit="fraction",
        public_factor=1.0,
        display_unit="%",
        display_factor=100.0,
        label="regen fraction",
        symbol="RF",
        help="The share of the braking power at the wheels that goes to the motor for recharging; friction "
        "brakes take the rest.",
        hard=(0.0, 1.0),
        plausible=(0.75, 0.95),
        sweep=(0.75, 1.00),
        step=0.1,
        fmt="%.2f",
        url_key="rf",
        cli_flag="--regen-fraction",
        tuned=True,
    ),
    Param(
        name="cutoff_mps",
        public_name="cutoff_mph",
        public_unit="mph",
        public_factor=1.0 / MPS_PER_MPH,
        display_unit="mph",
        display_factor=1.0 / MPS_PER_MPH,
        label="regen cutoff",
        symbol="v_cut",
        help="No regen braking at or below this speed (the thesis uses 5 mph for every vehicle).",
        hard=(0.0, 30.0 * MPS_PER_MPH),
        step=0.5,
        fmt="%.1f",
        url_key="cutoff_mph",
        cli_flag="--cutoff-mph",
    ),
    Param(
        name="max_regen_w",
        public_name="max_regen_kw",
        public_unit="kW",
        public_factor=1e-3,
        display_unit="kW",
        display_factor=1e-3,
        label="regen power limit",
        symbol="P_regen,max",
        help="The largest regen power at the wheel; braking beyond it goes to the friction brakes "
        "(default: the motor's power).",
        hard=(0.0, math.inf),
        step=1.0,
        fmt="%.1f",
        url_key="max_regen_kw",
        cli_flag="--max-regen-kw",
        none_is_inf=True,
    ),
)

#: Parameters by SI field name.
PARAMS: dict[str, Param] = {p.name: p for p in REGISTRY}
#: The four tuned parameters, in the order used by fits and sweeps.
TUNED_PARAMETERS: tuple[str, ...] = tuple(p.name for p in REGISTRY if p.tuned)
#: Hard limits [SI]: inputs outside are refused.
HARD_LIMITS: dict[str, tuple[float, float]] = {p.name: p.hard for p in REGISTRY}
#: Plausible ranges [SI] (METHOD.md §5).
PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {p.name: p.plausible for p in REGISTRY if p.plausible}
#: Sweep ranges of the sensitivity study [SI] (METHOD.md §7).
SWEEP_RANGES: dict[str, tuple[float, float]] = {p.name: p.sweep for p in REGISTRY if p.sweep}
#: Parameters by public name (CLI dest, JSON key) and by URL key.
BY_PUBLIC: dict[str, Param] = {p.public_name: p for p in REGISTRY}
BY_URL: dict[str, Param] = {p.url_key: p for p in REGISTRY}


def to_public(values: Mapping[str, float]) -> dict:
    """SI field values (``PowertrainParams.as_dict()``) → public names and units."""
    return {p.public_name: p.to_public(values[p.name]) for p in REGISTRY if p.name in values}


def from_public(values: Mapping, *, sources: Mapping[str, str] | None = None, text: bool = True) -> dict[str, float]:
    """Public names and values → validated SI field values (only the keys given).

    ``sources`` maps a public name to how the user wrote it (a CLI flag, a URL
    key) for the messages. Unknown keys are ignored: callers report them.
    """
    sources = sources or {}
    return {
        BY_PUBLIC[k].name: BY_PUBLIC[k].from_public(v, source=sources.get(k), text=text)
        for k, v in values.items()
        if k in BY_PUBLIC
    }


__all__ = [
    "BY_PUBLIC",
    "BY_URL",
    "HARD_LIMITS",
    "NO_LIMIT",
    "PARAMS",
    "PLAUSIBLE_RANGES",
    "REGISTRY",
    "SWEEP_RANGES",
    "TUNED_PARAMETERS",
    "Param",
    "from_public",
    "to_public",
]
