"""Willans EV Lab core: the bi-directional Willans line model on public EPA data.

Pure numpy (scipy where it earns its place); no streamlit, no plotly, no I/O
at import time. See docs/METHOD.md (the method) and the README (the glossary).
"""

# The submodules whose names are not re-exported below: reachable as willans_core.label etc. after one import.
from . import cold, label, sensitivity, whatif
from .catalogue import catalogue_vehicles
from .cycles import Cycle, CycleStats, cycle_from_csv, cycle_ids, load_cycle, load_cycle_or_file
from .errors import (
    AssetError,
    CycleDataError,
    FitError,
    MissingDataError,
    ParameterError,
    UnknownIdError,
    WillansError,
)
from .fitting import BoundHit, FitFamily, FitProblem, FitResult, autofit, exact_fit_family, fit_vehicles
from .fleet import FleetResults, fleet_results
from .logfit import LogParams, LogsFitReport, TripPrediction, TripSums, fit_logs, predict_trip, trip_sums
from .logs import TripLog, read_log
from .netline import NetLine, NetPoint, epa_net_line, fit_line, model_net_line
from .powertrain import HARD_LIMITS, PLAUSIBLE_RANGES, SWEEP_RANGES, TUNED_PARAMETERS, PowertrainParams
from .search import search_vehicles
from .simulation import CycleSums, Energies, SimulationResult, simulate, simulate_batch
from .uncertainty import ParameterUncertainty, Spread, fit_uncertainty, predict_interval
from .vehicles import Vehicle, all_vehicles, custom_vehicle, load_vehicle, vehicle_ids

__version__ = "0.1.0"

__all__ = [
    "HARD_LIMITS",
    "PLAUSIBLE_RANGES",
    "SWEEP_RANGES",
    "TUNED_PARAMETERS",
    "AssetError",
    "BoundHit",
    "Cycle",
    "CycleDataError",
    "CycleStats",
    "CycleSums",
    "Energies",
    "FitError",
    "FitFamily",
    "FitProblem",
    "FitResult",
    "FleetResults",
    "LogParams",
    "LogsFitReport",
    "MissingDataError",
    "NetLine",
    "NetPoint",
    "ParameterError",
    "ParameterUncertainty",
    "PowertrainParams",
    "SimulationResult",
    "TripLog",
    "TripPrediction",
    "TripSums",
    "Spread",
    "UnknownIdError",
    "Vehicle",
    "WillansError",
    "all_vehicles",
    "autofit",
    "catalogue_vehicles",
    "cold",
    "custom_vehicle",
    "cycle_from_csv",
    "cycle_ids",
    "epa_net_line",
    "exact_fit_family",
    "fit_line",
    "fit_logs",
    "fit_uncertainty",
    "fit_vehicles",
    "fleet_results",
    "label",
    "load_cycle",
    "load_cycle_or_file",
    "load_vehicle",
    "model_net_line",
    "predict_interval",
    "predict_trip",
    "read_log",
    "search_vehicles",
    "sensitivity",
    "simulate",
    "simulate_batch",
    "trip_sums",
    "vehicle_ids",
    "whatif",
]
