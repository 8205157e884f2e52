"""Fleet fits: the EPA net line and an auto-fit of many vehicles at once (the whole catalogue by default).

:func:`fleet_results` simulates the whole catalogue (or any list of vehicles) on UDDS and HWFET at
once, draws each vehicle's EPA net Willans line and auto-fits the four parameters with a
vectorised form of :func:`willans_core.fitting.autofit` (City + Highway, no locks). The fit goes
through one function, :func:`fit_fleet`, so the fit engine can be swapped in one place.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np

from .catalogue import catalogue_vehicles, load_catalogue
from .cycles import load_cycle
from .epa import battery_kw_cycle_avg
from .errors import UnknownIdError
from .fitting import ME_STEP, RF_STEP, FitProblem, fit_problem
from .netline import CITY_HIGHWAY, line_through
from .params import TUNED_PARAMETERS
from .powertrain import PLAUSIBLE_RANGES, PowertrainParams
from .search import filter_vehicles
from .simulation import cycle_sums, vehicle_arrays
from .units import WH_PER_GALLON_EQUIVALENT
from .vehicles import Vehicle

# ---- fleet results ---------------------------------------------------------------------------------------------------

#: Keys of :meth:`FleetResults.rows` (and of :meth:`FleetResults.columns`), in order.
FLEET_COLUMNS = (
    "vehicle_id",
    "name",
    "make",
    "model",
    "model_year",
    "drive",
    "test_mass_kg",
    "charge_efficiency",
    "city_mpge",
    "highway_mpge",
    "city_dc_wh_per_mi",
    "highway_dc_wh_per_mi",
    "city_tractive_kw",
    "highway_tractive_kw",
    "city_battery_kw",
    "highway_battery_kw",
    "marginal_efficiency_net",
    "offset_net_kw",
    *(f"fit_{name}" for name in TUNED_PARAMETERS),  # the registry's tuned parameters, SI units
    "fit_residual_city_pct",
    "fit_residual_highway_pct",
    "fit_exact",
    "fit_plausible",
    "fit_status",
    "model_years",
    "city_highway_ratio",
    "model_ratio_min",
    "model_ratio_max",
    "eta_window_min",
    "eta_window_max",
    "eta_window",
    "eta_window_low_limit",
    "eta_window_high_limit",
    "binding_bound",
    "fit_class",
    "fit_class_text",
    "data_flags",
)

#: Fit classes (key -> plain words), in the order the Fleet page lists them. A vehicle with a
#: plausible exact fit at its η_chrg "fits"; otherwise suspect data come first (a row more than
#: 5 % from its own model's label, flag ``fe_far_from_label``), then the η window decides.
FIT_CLASSES = {
    "fits": "fits at the default η",
    "needs_lower_eta": "needs a lower η",
    "needs_higher_eta": "needs a higher η",
    "beyond_model": "beyond the model at any η",
    "suspect_data": "suspect data",
}
#: Catalogue flags that make a row's data suspect.
SUSPECT_FLAGS = ("fe_far_from_label",)


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetResults:
    """EPA net lines and auto-fits of many vehicles; arrays along axis 0 follow ``vehicles``.

    Per-cycle arrays have shape (S, 2): column 0 City (UDDS), column 1 Highway (HWFET).
    Powers are cycle averages [kW] (Eq. 3.24-3.25): ``tractive_kw`` the model's net tractive
    power, ``battery_kw`` EPA's (from MPGe and the charging efficiency). ``residual_pct`` is the
    fitted model's net battery energy minus EPA's, over EPA's, per cycle [%], from a simulation
    with the fitted parameters.
    """

    vehicles: tuple[Vehicle, ...]
    cycles: tuple[str, ...]
    tractive_kw: np.ndarray
    battery_kw: np.ndarray
    dc_wh_per_mi: np.ndarray
    marginal_efficiency_net: np.ndarray
    offset_net_kw: np.ndarray
    marginal_efficiency: np.ndarray
    offset_w: np.ndarray
    accessory_w: np.ndarray
    regen_fraction: np.ndarray
    residual_pct: np.ndarray
    exact: np.ndarray
    plausible: np.ndarray
    #: Lowest and highest η_chrg in :data:`ETA_SEARCH_RANGE` with a plausible exact fit (NaN: none).
    eta_min: np.ndarray
    eta_max: np.ndarray
    #: The bound that closes the window at its low and high end (empty when there is no window).
    eta_low_limit: tuple[str, ...]
    eta_high_limit: tuple[str, ...]
    #: Lowest and highest City/Highway MPGe ratio the model reaches with plausible parameters (η cannot move it).
    ratio_min: np.ndarray
    ratio_max: np.ndarray
    #: Catalogue flags per vehicle (empty for thesis and custom vehicles).
    data_flags: tuple[tuple[str, ...], ...]

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    def __len__(self) -> int:
        return len(self.vehicles)

    @property
    def vehicle_ids(self) -> list[str]:
        """Ids, in order."""
        return [v.vehicle_id for v in self.vehicles]

    @property
    def status(self) -> list[str]:
        """Per vehicle: ``"plausible exact fit"``, ``"exact fit outside plausible ranges"`` or ``"no exact fit"``."""
        return [
            "plausible exact fit" if e and p else "exact fit outside plausible ranges" if e else "no exact fit"
            for e, p in zip(self.exact.tolist(), self.plausible.tolist(), strict=True)
        ]

    def counts(self) -> dict:
        """Count the vehicles by fit outcome.

        ``vehicles``, ``plausible_exact`` (exact and plausible), ``without_plausible_exact`` and
        ``classes`` (vehicles per :data:`FIT_CLASSES` key).
        """
        good = int(np.count_nonzero(self.exact & self.plausible))
        classes = self.fit_class
        return {
            "vehicles": len(self),
            "plausible_exact": good,
            "without_plausible_exact": len(self) - good,
            "classes": {key: classes.count(key) for key in FIT_CLASSES},
        }

    @property
    def city_highway_ratio(self) -> np.ndarray:
        """City over Highway MPGe. η_chrg scales both cycles' energy alike, so it cannot change this ratio."""
        return self.dc_wh_per_mi[:, 1] / self.dc_wh_per_mi[:, 0]

    @property
    def binding_bounds(self) -> list[str]:
        """Per vehicle, at its η_chrg: the plausible bounds the auto-fit had to leave ("" when it fits)."""
        out = []
        for i in range(len(self)):
            if self.exact[i] and self.plausible[i]:
                out.append("")
                continue
            words = []
            for name, value in (
                ("marginal_efficiency", self.marginal_efficiency[i]),
                ("offset_w", self.offset_w[i]),
                ("accessory_w", self.accessory_w[i]),
                ("regen_fraction", self.regen_fraction[i]),
            ):
                lo, hi = PLAUSIBLE_RANGES[name]
                if value < lo - 1e-9:
                    words.append(f"{name} below {lo:g}")
                elif value > hi + 1e-9:
                    words.append(f"{name} above {hi:g}")
            if not self.exact[i]:
                words.append("no exact fit within the hard limits")
            out.append("; ".join(words))
        return out

    @property
    def fit_class(self) -> list[str]:
        """Per vehicle, a key of :data:`FIT_CLASSES`."""
        out = []
        for i, v in enumerate(self.vehicles):
            eta, lo, hi = v.charge_efficiency, self.eta_min[i], self.eta_max[i]
            if self.exact[i] and self.plausible[i]:
                out.append("fits")
            elif any(f in SUSPECT_FLAGS for f in self.data_flags[i]):
                out.append("suspect_data")
            elif np.isnan(lo):
                out.append("beyond_model")
            elif hi < eta:
                out.append("needs_lower_eta")
            else:
                out.append("needs_higher_eta")
        return out

    def eta_window_text(self, i: int) -> str:
        """The window in words: ``"0.76-0.88"`` or ``"none in 0.70-1.00"``."""
        if np.isnan(self.eta_min[i]):
            return f"none in {ETA_SEARCH_RANGE[0]:.2f}-{ETA_SEARCH_RANGE[1]:.2f}"
        return f"{self.eta_min[i]:.3f}-{self.eta_max[i]:.3f}"

    def fit_params(self, vehicle: int | str) -> PowertrainParams:
        """The fitted parameters of one vehicle (by position or id), cutoff and regen limit from its preset."""
        i = vehicle if isinstance(vehicle, int) else self.vehicle_ids.index(vehicle)
        return replace(
            self.vehicles[i].preset,
            marginal_efficiency=float(self.marginal_efficiency[i]),
            offset_w=float(self.offset_w[i]),
            accessory_w=float(self.accessory_w[i]),
            regen_fraction=float(self.regen_fraction[i]),
        )

    def columns(self) -> dict[str, list]:
        """Column name -> list of values (:data:`FLEET_COLUMNS`), e.g. for ``pandas.DataFrame``."""
        v = self.vehicles
        classes = self.fit_class
        return {
            "vehicle_id": [x.vehicle_id for x in v],
            "name": [x.name for x in v],
            "make": [x.make for x in v],
            "model": [x.model for x in v],
            "model_year": [x.model_year for x in v],
            "drive": [x.drive for x in v],
            "test_mass_kg": [x.test_mass_kg for x in v],
            "charge_efficiency": [x.charge_efficiency for x in v],
            "city_mpge": [x.mpge("udds") for x in v],
            "highway_mpge": [x.mpge("hwfet") for x in v],
            "city_dc_wh_per_mi": self.dc_wh_per_mi[:, 0].tolist(),
            "highway_dc_wh_per_mi": self.dc_wh_per_mi[:, 1].tolist(),
            "city_tractive_kw": self.tractive_kw[:, 0].tolist(),
            "highway_tractive_kw": self.tractive_kw[:, 1].tolist(),
            "city_battery_kw": self.battery_kw[:, 0].tolist(),
            "highway_battery_kw": self.battery_kw[:, 1].tolist(),
            "marginal_efficiency_net": self.marginal_efficiency_net.tolist(),
            "offset_net_kw": self.offset_net_kw.tolist(),
            **{f"fit_{name}": getattr(self, name).tolist() for name in TUNED_PARAMETERS},
            "fit_residual_city_pct": self.residual_pct[:, 0].tolist(),
            "fit_residual_highway_pct": self.residual_pct[:, 1].tolist(),
            "fit_exact": self.exact.tolist(),
            "fit_plausible": self.plausible.tolist(),
            "fit_status": self.status,
            "model_years": [list(x.model_years or (x.model_year,)) for x in v],
            "city_highway_ratio": self.city_highway_ratio.tolist(),
            "model_ratio_min": self.ratio_min.tolist(),
            "model_ratio_max": self.ratio_max.tolist(),
            "eta_window_min": [None if np.isnan(x) else float(x) for x in self.eta_min],
            "eta_window_max": [None if np.isnan(x) else float(x) for x in self.eta_max],
            "eta_window": [self.eta_window_text(i) for i in range(len(self))],
            "eta_window_low_limit": list(self.eta_low_limit),
            "eta_window_high_limit": list(self.eta_high_limit),
            "binding_bound": self.binding_bounds,
            "fit_class": classes,
            "fit_class_text": [FIT_CLASSES[c] for c in classes],
            "data_flags": [list(f) for f in self.data_flags],
        }

    def rows(self) -> list[dict]:
        """One JSON-ready dict per vehicle, keys :data:`FLEET_COLUMNS`."""
        cols = self.columns()
        return [{k: cols[k][i] for k in FLEET_COLUMNS} for i in range(len(self))]


def fleet_results(
    vehicles: Sequence[Vehicle] | None = None,
    *,
    year=None,
    make=None,
    drive=None,
    charge_efficiency: float | None = None,
) -> FleetResults:
    """Simulate, draw the EPA net line and auto-fit many vehicles at once (City + Highway).

    Parameters
    ----------
    vehicles : sequence of Vehicle, optional
        Defaults to the whole catalogue. Each needs EPA MPGe on ``udds`` and ``hwfet``.
    year, make, drive : optional
        Filters (one value or several), see :func:`filter_vehicles`.
    charge_efficiency : float, optional
        If given, replaces every vehicle's charging efficiency (a fraction), Eq. (3.22).

    Returns
    -------
    FleetResults
        Vehicles along axis 0. The fit is :func:`willans_core.fitting.fit_problem`, the engine
        :func:`~willans_core.fitting.autofit` runs on one vehicle; a preset's regen power limit
        is applied exactly.
    """
    if vehicles is None:
        vehicles = catalogue_vehicles() if charge_efficiency is None else catalogue_vehicles(charge_efficiency)
    elif charge_efficiency is not None:
        vehicles = [replace(v, charge_efficiency=float(charge_efficiency)) for v in vehicles]
    vehicles = tuple(filter_vehicles(vehicles, year=year, make=make, drive=drive))
    for v in vehicles:
        for cycle_id in CITY_HIGHWAY:
            if v.mpge(cycle_id) is None:
                raise UnknownIdError(f"{v.name} has no measured EPA energy on cycle {cycle_id!r}")
    cycles = [load_cycle(c) for c in CITY_HIGHWAY]
    n = len(vehicles)
    if n == 0:
        empty2, empty1 = np.empty((0, 2)), np.empty(0)
        return FleetResults(
            vehicles=(),
            cycles=CITY_HIGHWAY,
            tractive_kw=empty2,
            battery_kw=empty2.copy(),
            dc_wh_per_mi=empty2.copy(),
            marginal_efficiency_net=empty1,
            offset_net_kw=empty1.copy(),
            marginal_efficiency=empty1.copy(),
            offset_w=empty1.copy(),
            accessory_w=empty1.copy(),
            regen_fraction=empty1.copy(),
            residual_pct=empty2.copy(),
            exact=np.zeros(0, dtype=bool),
            plausible=np.zeros(0, dtype=bool),
            eta_min=empty1.copy(),
            eta_max=empty1.copy(),
            eta_low_limit=(),
            eta_high_limit=(),
            ratio_min=empty1.copy(),
            ratio_max=empty1.copy(),
            data_flags=(),
        )
    arrays = vehicle_arrays(vehicles)
    eta = np.array([v.charge_efficiency for v in vehicles])
    mpge = np.array([[v.mpge(c) for c in CITY_HIGHWAY] for v in vehicles])
    dc_wh_per_mi = WH_PER_GALLON_EQUIVALENT / mpge * eta[:, None]  # Eq. (3.21)-(3.22)
    battery_kw = np.stack([battery_kw_cycle_avg(dc_wh_per_mi[:, k], c) for k, c in enumerate(cycles)], axis=1)
    target_j = battery_kw * 1000.0 * np.array([c.duration_s for c in cycles])

    presets = [v.preset for v in vehicles]
    cutoff = np.array([p.cutoff_mps for p in presets])
    max_regen = np.array([p.max_regen_w for p in presets])
    per_cycle = [cycle_sums(c, cutoff_mps=cutoff, **arrays) for c in cycles]  # built once: fit, window, energies
    sums = FitProblem(per_cycle, target_j, max_regen, CITY_HIGHWAY)
    fit = fit_problem(sums)  # the one fit engine, as autofit (City + Highway, no locks)
    windows = eta_windows(sums, target_j / eta[:, None])
    good = fit["exact"] & fit["plausible"]
    flags = {row["vehicle_id"]: row["flags"] for row in load_catalogue()}

    # Simulate with the presets (EPA net line: model tractive power) and with the fitted parameters.
    fitted = {
        "marginal_efficiency": fit["marginal_efficiency"],
        "offset_w": fit["offset_w"],
        "accessory_w": fit["accessory_w"],
        "regen_fraction": fit["regen_fraction"],
        "cutoff_mps": cutoff,
        "max_regen_w": max_regen,
    }
    energies = [cs.energies(**fitted) for cs in per_cycle]  # Eq. (3.12)-(3.20) summed, as simulate_arrays
    tractive_kw = np.stack([e.tractive_kw_cycle_avg for e in energies], axis=1)
    model_j = np.stack([e.battery_net_j for e in energies], axis=1)
    slope, offset_net = line_through(tractive_kw, battery_kw)
    return FleetResults(
        vehicles=vehicles,
        cycles=CITY_HIGHWAY,
        tractive_kw=tractive_kw,
        battery_kw=battery_kw,
        dc_wh_per_mi=dc_wh_per_mi,
        marginal_efficiency_net=1.0 / slope,
        offset_net_kw=offset_net,
        marginal_efficiency=fit["marginal_efficiency"],
        offset_w=fit["offset_w"],
        accessory_w=fit["accessory_w"],
        regen_fraction=fit["regen_fraction"],
        residual_pct=(model_j - target_j) / target_j * 100.0,
        exact=fit["exact"],
        plausible=fit["plausible"],
        # The window's grid is coarser than the auto-fit's: where the fit is plausible and exact at
        # the vehicle's own η, the window includes that η.
        eta_min=np.where(good, np.fmin(windows["eta_min"], eta), windows["eta_min"]),
        eta_max=np.where(good, np.fmax(windows["eta_max"], eta), windows["eta_max"]),
        eta_low_limit=tuple(windows["low_limit"]),
        eta_high_limit=tuple(windows["high_limit"]),
        ratio_min=windows["ratio_min"],
        ratio_max=windows["ratio_max"],
        data_flags=tuple(flags.get(v.vehicle_id, ()) for v in vehicles),
    )


# ---- platform clusters -------------------------------------------------------------------------------------------------

#: Platforms whose vehicles fail the default-η fit together (make, and a text the model contains;
#: "" = every model of the make). Used to summarise fleet results by platform.
PLATFORMS = {
    "VW MEB": (("Volkswagen", "ID.4"), ("Audi", "Q4")),
    "Toyota e-TNGA": (("Toyota", "bZ4X"), ("Subaru", "Solterra"), ("Lexus", "RZ")),
    "Volvo / Polestar": (("Volvo", ""), ("Polestar", "")),
    "Audi e-tron (SUV)": (
        ("Audi", "e-tron 55"),
        ("Audi", "e-tron S"),
        ("Audi", "e-tron Sportback"),
        ("Audi", "e-tron"),
    ),
    "Hyundai E-GMP": (("Hyundai", "Ioniq 5"), ("Hyundai", "Ioniq 6"), ("Kia", "EV6"), ("Genesis", "GV60")),
    "Mercedes EQS / EQE": (("Mercedes-Benz", "EQS"), ("Mercedes-Benz", "EQE")),
}


def platform_of(vehicle: Vehicle) -> str:
    """The :data:`PLATFORMS` key of a vehicle, or "" (the Audi e-tron GT is a Porsche J1, not the e-tron SUV)."""
    model = vehicle.model.casefold()
    for platform, members in PLATFORMS.items():
        for make, text in members:
            if vehicle.make == make and text.casefold() in model and "e-tron gt" not in model:
                return platform
    return ""


def platform_summary(results: FleetResults) -> list[dict]:
    """Summarise the fleet's fits per platform of :data:`PLATFORMS` (then "other").

    Each row: ``platform``, ``vehicles``, the count per fit class, and the median low and high end
    of the η_chrg window (None if no vehicle has one).
    """
    classes = results.fit_class
    groups: dict[str, list[int]] = {}
    for i, v in enumerate(results.vehicles):
        groups.setdefault(platform_of(v) or "other", []).append(i)
    out = []
    for platform in [*PLATFORMS, "other"]:
        idx = groups.get(platform, [])
        if not idx:
            continue
        lows, highs = results.eta_min[idx], results.eta_max[idx]
        have = ~np.isnan(lows)
        out.append(
            {
                "platform": platform,
                "vehicles": len(idx),
                **{key: sum(classes[i] == key for i in idx) for key in FIT_CLASSES},
                "median_eta_min": float(np.median(lows[have])) if have.any() else None,
                "median_eta_max": float(np.median(highs[have])) if have.any() else None,
            }
        )
    return out


# ---- charging-efficiency windows -----------------------------------------------------------------------------------

#: The η_chrg range searched for a plausible exact fit (docs/METHOD.md §4's band is 0.85-0.92; this is wider on purpose).
ETA_SEARCH_RANGE = (0.70, 1.00)
#: Grid of the window search: every fourth ME and every fourth RF point of the auto-fit's
#: plausible grid (a subset, so a point found here is one the auto-fit finds too; without a regen
#: limit the exact offset and accessory are affine in RF, so a coarse RF grid loses little).
_WINDOW_GRID_STRIDE = {"marginal_efficiency": 4, "regen_fraction": 4}
_BOUND_WORDS = {
    ("offset_w", 0): "offset_w ≥ {:g} W",
    ("offset_w", 1): "offset_w ≤ {:g} W",
    ("accessory_w", 0): "accessory_w ≥ {:g} W",
    ("accessory_w", 1): "accessory_w ≤ {:g} W",
}


def _subgrid(name: str, step: float) -> np.ndarray:
    fine = _grid(PLAUSIBLE_RANGES[name], step)
    coarse = fine[:: _WINDOW_GRID_STRIDE[name]]
    return coarse if coarse[-1] == fine[-1] else np.append(coarse, fine[-1])


def eta_windows(sums, target_at_unit_eta_j: np.ndarray, search_range: tuple[float, float] = ETA_SEARCH_RANGE) -> dict:
    """For each vehicle, the η_chrg range in which a plausible exact fit exists, and what closes it.

    The EPA net battery energy is ``η_chrg·E_AC`` (Eq. 3.22), so at a fixed (ME, RF) the exact
    offset and accessory of the 2×2 solve (Eq. 3.12-3.20 summed over City and Highway) are
    affine in η_chrg, and each plausible bound on them holds on a half-line of η. Intersecting
    the four half-lines with ``search_range`` gives, at every point of a (ME, RF) grid over the
    plausible ranges, an exact interval of η; the window runs from the lowest to the highest
    end over the grid.

    Parameters
    ----------
    sums
        The vehicles' City and Highway cycle sums (as :func:`fleet_results` builds them).
    target_at_unit_eta_j : ndarray, shape (S, 2)
        EPA AC energy per cycle [J] (the net battery energy at η_chrg = 1).
    search_range : (float, float)
        The lowest and highest η_chrg searched, fractions (:data:`ETA_SEARCH_RANGE` by default).

    Returns
    -------
    dict
        ``eta_min``, ``eta_max`` (S,), NaN where no plausible exact fit exists in the range;
        ``low_limit``, ``high_limit`` (lists of S strings): the bound that closes the window at
        each end (``"accessory_w ≤ 850 W"``, or ``"η_chrg ≥ 0.7"`` for the search range itself).
    """
    n = len(target_at_unit_eta_j)
    lo_eta, hi_eta = search_range
    me = _subgrid("marginal_efficiency", ME_STEP)
    rf = _subgrid("regen_fraction", RF_STEP)
    out: dict = {
        "eta_min": np.full(n, np.nan),
        "eta_max": np.full(n, np.nan),
        "low_limit": [""] * n,
        "high_limit": [""] * n,
        "ratio_min": np.full(n, np.nan),
        "ratio_max": np.full(n, np.nan),
    }
    if n == 0:
        return out
    rows = np.arange(n)
    y = np.asarray(target_at_unit_eta_j, dtype=float)
    p = sums.propel_j
    regen = sums.regen_j(np.tile(rf, (n, 1)))  # (S,B,2)
    t, d = sums.moving_s, sums.duration_s
    det = t[0] * d[1] - t[1] * d[0]
    inv_me = (1.0 / me)[None, :, None]
    me3 = me[None, :, None]
    # Exact solution = η·K + C, per parameter (offset: row 0, accessory: row 1).
    k = np.stack([(y[:, 0] * d[1] - y[:, 1] * d[0]) / det, (t[0] * y[:, 1] - t[1] * y[:, 0]) / det])  # (2,S)
    b = np.stack([-(p[:, 0] * d[1] - p[:, 1] * d[0]) / det, -(t[0] * p[:, 1] - t[1] * p[:, 0]) / det])
    q = np.stack(
        [-(regen[..., 0] * d[1] - regen[..., 1] * d[0]) / det, -(t[0] * regen[..., 1] - t[1] * regen[..., 0]) / det]
    )  # (2,S,B)
    bounds = {}  # per parameter: (η at the end giving the lowest η, at the end giving the highest) (S,A,B)
    ends = {}  # per parameter and vehicle: which plausible end (0 low, 1 high) limits the lowest η
    for j, name in enumerate(("offset_w", "accessory_w")):
        kk = np.where(k[j] == 0.0, 1e-300, k[j])  # K = 0 (never seen): bounds at ±inf, the same verdict
        box = PLAUSIBLE_RANGES[name]
        first = np.where(kk > 0, box[0], box[1])  # K > 0: the lower bound gives the lowest η; K < 0 the upper
        second = np.where(kk > 0, box[1], box[0])
        with np.errstate(over="ignore", invalid="ignore"):
            inv_k = 1.0 / kk
            # η at a bound = (bound - C)/K, with C/K = (B/K)/ME + ME·(Q/K) built directly (S,A,B)
            c_k = me3 * (q[j] * inv_k[:, None])[:, None, :]
            c_k += (b[j] * inv_k)[:, None, None] * inv_me
            low_j = (first * inv_k)[:, None, None] - c_k
            high_j = np.subtract((second * inv_k)[:, None, None], c_k, out=c_k)
        bounds[name] = (low_j, high_j)
        ends[name] = np.where(kk > 0, 0, 1)
    low = np.maximum(bounds["offset_w"][0], bounds["accessory_w"][0])
    np.maximum(low, lo_eta, out=low)
    high = np.minimum(bounds["offset_w"][1], bounds["accessory_w"][1])
    np.minimum(high, hi_eta, out=high)
    infeasible = low > high
    low[infeasible] = np.inf
    high[infeasible] = -np.inf
    flat_low, flat_high = low.reshape(n, -1), high.reshape(n, -1)
    i_low, i_high = flat_low.argmin(axis=1), flat_high.argmax(axis=1)
    eta_min, eta_max = flat_low[rows, i_low], flat_high[rows, i_high]
    have = np.isfinite(eta_min)
    out["eta_min"] = np.where(have, eta_min, np.nan)
    out["eta_max"] = np.where(have, eta_max, np.nan)
    out["ratio_min"], out["ratio_max"] = _ratio_range(sums, rows)
    # Which bound is active at the two grid points that set the ends (the one equal to the end).
    for side, index, value, key in ((0, i_low, eta_min, "low_limit"), (1, i_high, eta_max, "high_limit")):
        at = {name: pair[side].reshape(n, -1)[rows, index] for name, pair in bounds.items()}
        use_offset = np.abs(at["offset_w"] - value) <= np.abs(at["accessory_w"] - value)
        for s in np.flatnonzero(have).tolist():
            if value[s] == search_range[side]:
                out[key][s] = f"η_chrg {'≥' if side == 0 else '≤'} {search_range[side]:g} (the range searched)"
                continue
            name = "offset_w" if use_offset[s] else "accessory_w"
            end = int(ends[name][s]) if side == 0 else 1 - int(ends[name][s])
            out[key][s] = _BOUND_WORDS[(name, end)].format(PLAUSIBLE_RANGES[name][end])
    return out


#: Points of the City/Highway ratio band's grid in ME and in RF (offset and accessory at their ends).
_RATIO_GRID = {"marginal_efficiency": 13, "regen_fraction": 3}


def _ratio_range(sums, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest City/Highway MPGe ratio the model gives each vehicle with plausible parameters.

    η_chrg scales City and Highway energy alike (Eq. 3.22), so it cannot change a vehicle's
    City/Highway MPGe ratio (Highway over City net battery energy): a vehicle whose EPA ratio is
    outside this range fits at no η. Battery energy is affine in offset and accessory, so their
    extremes lie at the ends of their ranges; without a regen limit the same holds for RF (the
    ratio is then linear-fractional in RF), and ME is sampled on a grid.
    """
    me = np.linspace(*PLAUSIBLE_RANGES["marginal_efficiency"], _RATIO_GRID["marginal_efficiency"])
    me = me[None, :, None, None]
    rf = np.linspace(*PLAUSIBLE_RANGES["regen_fraction"], _RATIO_GRID["regen_fraction"])
    regen = sums.regen_j(np.tile(rf, (len(rows), 1)))[:, None, :, None, :]  # (S,1,B,1,2)
    corners = np.array([(o, a) for o in PLAUSIBLE_RANGES["offset_w"] for a in PLAUSIBLE_RANGES["accessory_w"]])  # (4,2)
    fixed = corners[:, :1] * sums.moving_s + corners[:, 1:] * sums.duration_s  # (4,2) J
    energy = sums.propel_j[:, None, None, None, :] / me[..., None] + me[..., None] * regen + fixed  # (S,A,B,4,2)
    per_mile = (
        sums.sums[0].distance_m / sums.sums[1].distance_m
    )  # energy per mile, Highway over City = City over Highway MPGe
    ratio = (energy[..., 1] / energy[..., 0] * per_mile).reshape(len(rows), -1)
    return ratio.min(axis=1), ratio.max(axis=1)


def _grid(box: tuple[float, float], step: float) -> np.ndarray:
    low, high = box
    return np.linspace(low, high, int(round((high - low) / step)) + 1)


__all__ = [
    "ETA_SEARCH_RANGE",
    "FIT_CLASSES",
    "FLEET_COLUMNS",
    "SUSPECT_FLAGS",
    "FleetResults",
    "PLATFORMS",
    "eta_windows",
    "fleet_results",
    "platform_of",
    "platform_summary",
]
