"""Argument checks at the top of the public functions: a bad argument gets a WillansError saying what is allowed.

Each public function of the core raises only the project's errors (``errors.WillansError``) or
``TypeError`` for an argument of the wrong kind. These checks run first, so degenerate input
(a repeated cycle, a cycle that does not move, every parameter locked, a non-finite number) gets
a message saying what to change instead of a numpy error or a silent NaN from deep inside.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from numbers import Real

from .cycles import load_cycle
from .errors import FitError, ParameterError
from .roadload import GRADE_LIMITS_PCT


def check_type(value, kind, name: str) -> None:
    """TypeError unless ``value`` is a ``kind`` (a class or a tuple of classes)."""
    if not isinstance(value, kind):
        names = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise TypeError(f"{name} must be a {names}, got {type(value).__name__}")


def check_real(value, name: str, low: float | None = None, high: float | None = None) -> float:
    """``value`` as a finite float inside [low, high]; TypeError for a non-number, ParameterError otherwise."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(f"{name} = {value!r} is not a finite number")
    if (low is not None and number < low) or (high is not None and number > high):
        raise ParameterError(f"{name} = {value!r} is out of range; allowed {low:g} to {high:g}")
    return number


def check_grade(grade_pct) -> float:
    """A road grade in percent inside GRADE_LIMITS_PCT."""
    return check_real(grade_pct, "grade_pct", *GRADE_LIMITS_PCT)


def check_cycle_ids(cycles, *, minimum: int = 2, exactly: int | None = None, what: str = "a fit") -> tuple[str, ...]:
    """Cycle ids for a net line or a fit: a sequence of distinct strings, enough of them, each covering distance.

    Raises TypeError for a bare string or non-string ids, FitError for a repeated id, too few cycles
    or a cycle that covers no distance; unknown ids raise UnknownIdError (from
    ``load_cycle``).
    """
    if isinstance(cycles, str) or not isinstance(cycles, Iterable):
        raise TypeError(f"cycles must be a sequence of cycle ids such as ('udds', 'hwfet'), got {cycles!r:.60}")
    ids = tuple(cycles)
    for cycle_id in ids:
        if not isinstance(cycle_id, str):
            raise TypeError(f"a cycle id is a string such as 'udds', got {type(cycle_id).__name__}")
    seen = set()
    for cycle_id in ids:
        if cycle_id in seen:
            raise FitError(
                f"each cycle may appear once in {what}: cycle {cycle_id!r} is given twice; give different cycles, "
                "e.g. udds,hwfet"
            )
        seen.add(cycle_id)
    if exactly is not None and len(ids) != exactly:
        raise FitError(f"{what} needs exactly {exactly} different cycles, got {len(ids)}: {list(ids)}")
    if len(ids) < minimum:
        raise FitError(f"{what} needs at least {minimum} different cycles, got {len(ids)}: {list(ids)}")
    for cycle_id in ids:
        if load_cycle(cycle_id).distance_m <= 0:
            raise FitError(
                f"cycle {cycle_id!r} covers no distance, so it has no energy per mile; pick cycles that move"
            )
    return ids


def check_simulation_args(vehicle, cycle, params, grade_pct) -> None:
    """The arguments of ``simulate``: a Vehicle, a Cycle, PowertrainParams or None, a grade in range."""
    from .cycles import Cycle
    from .powertrain import PowertrainParams
    from .vehicles import Vehicle

    check_type(vehicle, Vehicle, "vehicle")
    check_type(cycle, Cycle, "cycle")
    if params is not None:
        check_type(params, PowertrainParams, "params")
    check_grade(grade_pct)


def check_not_all_locked(locks: Mapping | None, tuned: Iterable[str]) -> None:
    """FitError when every tuned parameter is locked: a fit would have nothing to change."""
    names = list(tuned)
    if locks and all(name in locks for name in names):
        raise FitError(
            f"all {len(names)} parameters are locked, so there is nothing to fit; unlock at least one "
            f"of {', '.join(names)}"
        )


def check_finite_points(points) -> None:
    """FitError unless every net-line point has finite tractive and battery power."""
    for point in points:
        for field in ("tractive_kw", "battery_kw"):
            value = getattr(point, field, None)
            if isinstance(value, bool) or not isinstance(value, Real):
                raise TypeError(f"a net-line point's {field} must be a number, got {type(value).__name__}")
            if not math.isfinite(float(value)):
                raise FitError(
                    f"the point of cycle {getattr(point, 'cycle', '?')!r} has {field} = {value!r}; "
                    "every point needs finite powers"
                )
