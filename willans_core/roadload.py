"""Tractive effort: the backward model, Eq. (3.1)-(3.9).

Road load ``F_RL = A + B·v + C·v²`` at the step speed (3.3), an optional
constant grade force ``m·g·sin θ`` (3.1), inertia ``F_i = m·f_i·a`` (3.6) and
tractive power ``P_TR = F_TR·v_avg`` (3.7). Braking tractive power is negative.
"""

from __future__ import annotations

import math

import numpy as np

from .cycles import Cycle
from .units import G_MPS2, ROTATING_INERTIA_FACTOR

#: Road grades the command line accepts [%].
GRADE_LIMITS_PCT = (-30.0, 30.0)

#: Phase codes of a step.
IDLE, PROPEL, BRAKE = 0, 1, 2


def grade_force_n(mass_kg, grade_pct):
    """Grade force ``m·g·sin θ`` [N] for a grade in percent (rise/run × 100), Eq. (3.1)."""
    theta = np.arctan(np.asarray(grade_pct, dtype=float) / 100.0)
    return np.asarray(mass_kg, dtype=float) * G_MPS2 * np.sin(theta)


def tractive_coefficients(
    mass_kg, a_n, b_n_per_mps, c_n_per_mps2, grade_pct=0.0, inertia_factor: float = ROTATING_INERTIA_FACTOR
) -> np.ndarray:
    """``[A + m·g·sin θ, B, C, m·f_i]``, shape S + (4,), so that ``P_TR = coeffs @ cycle.kinematic_basis`` [W].

    Scalars (one vehicle) skip broadcasting; arrays of shape ``S`` broadcast together.
    """
    inputs = (mass_kg, a_n, b_n_per_mps, c_n_per_mps2, grade_pct)
    if all(isinstance(x, (float, int)) for x in inputs):
        a = a_n + (float(grade_force_n(mass_kg, grade_pct)) if grade_pct else 0.0)
        return np.array([a, b_n_per_mps, c_n_per_mps2, mass_kg * inertia_factor], dtype=float)
    mass = np.asarray(mass_kg, dtype=float)
    a = np.asarray(a_n, dtype=float)
    if np.any(np.asarray(grade_pct) != 0.0):
        a = a + grade_force_n(mass, grade_pct)
    b = np.asarray(b_n_per_mps, dtype=float)
    c = np.asarray(c_n_per_mps2, dtype=float)
    return np.stack(np.broadcast_arrays(a, b, c, mass * inertia_factor), axis=-1)


def tractive_power_w(
    cycle: Cycle,
    *,
    mass_kg,
    a_n,
    b_n_per_mps,
    c_n_per_mps2,
    grade_pct=0.0,
    inertia_factor: float = ROTATING_INERTIA_FACTOR,
) -> np.ndarray:
    """Tractive power per step [W], Eq. (3.2)-(3.7).

    ``F_TR = A + B·v + C·v² + m·g·sin θ + m·f_i·a`` at the step speed and
    acceleration, ``P_TR = F_TR·v``: a linear combination of the cycle's
    ``kinematic_basis`` rows ``v, v², v³, a·v``.

    Parameters
    ----------
    cycle : Cycle
        The drive cycle; its N steps form the last axis of the result.
    mass_kg, a_n, b_n_per_mps, c_n_per_mps2, grade_pct : float or ndarray
        Test mass [kg], road-load coefficients in SI [N, N/(m/s), N/(m/s)²]
        and road grade [%]. Arrays broadcast together: shape ``S`` gives a
        result of shape ``S + (N,)`` (a batch of vehicles is axis 0).
    inertia_factor : float
        ``f_i``, the rotating-inertia factor on the mass (1.04 for every vehicle, as in the thesis).

    Returns
    -------
    ndarray
        ``P_TR`` [W], positive when propelling, negative when braking, zero
        when standing still.
    """
    coeffs = tractive_coefficients(mass_kg, a_n, b_n_per_mps, c_n_per_mps2, grade_pct, inertia_factor)
    return coeffs @ cycle.kinematic_basis


def phases(cycle: Cycle, p_tractive_w: np.ndarray) -> np.ndarray:
    """Phase of each step: ``IDLE`` (v_avg = 0), ``PROPEL`` (P_TR >= 0) or ``BRAKE``."""
    code = np.where(p_tractive_w < 0.0, BRAKE, PROPEL)
    return np.where(cycle.moving, code, IDLE)


#: Length of road over which logged elevation is averaged before grade is taken from it [m].
ELEVATION_SMOOTHING_M = 200.0
#: Spacing of the distance grid the elevation is smoothed on [m].
ELEVATION_GRID_M = 5.0
#: Largest grade kept after smoothing, as ``sin θ`` (about ±30 %).
MAX_GRADE_SIN = math.sin(math.atan(0.30))


def elevation_grade_sin(time_s, speed_mps, elevation_m, *, window_m: float = ELEVATION_SMOOTHING_M) -> np.ndarray:
    """Road grade per step, ``sin θ``, from a logged elevation trace, Eq. (3.1).

    Logged elevation is noisy and often rounded to whole metres, so it is
    smoothed **over distance**, not time: the samples are placed at their
    travelled distance ``s`` (trapezoid sum of speed), averaged where the car
    stood still, interpolated onto a grid every :data:`ELEVATION_GRID_M` m and
    smoothed with a centred moving average ``window_m`` long (shortened
    symmetrically near the ends, so the first and last elevations are kept). The grade of step ``n`` is then
    ``sin θ_n = Δh_n / Δs_n``, the rise of the smoothed profile over the
    distance driven in the step, so the grade power ``m·g·sin θ·v`` sums to
    ``m·g·(h_end - h_start)`` of the smoothed profile, and a stop adds none.
    Steps that cover no distance have grade 0.

    Parameters
    ----------
    time_s, speed_mps, elevation_m : ndarray, shape (N+1,)
        Sample times [s], speeds [m/s] and elevations [m].
    window_m : float
        Smoothing length [m].

    Returns
    -------
    ndarray, shape (N,)
        ``sin θ`` per step (positive uphill), clipped to ±:data:`MAX_GRADE_SIN`.
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(speed_mps, dtype=float)
    h = np.asarray(elevation_m, dtype=float)
    ds = 0.5 * (v[1:] + v[:-1]) * np.diff(t)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    if s[-1] < ELEVATION_GRID_M:
        return np.zeros(ds.shape)
    h_s = _smoothed_elevation(s, h, window_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        sin = np.where(ds > 1e-9, np.diff(h_s) / np.where(ds > 1e-9, ds, 1.0), 0.0)
    return np.clip(sin, -MAX_GRADE_SIN, MAX_GRADE_SIN)


def _smoothed_elevation(s: np.ndarray, h: np.ndarray, window_m: float) -> np.ndarray:
    """Elevation at distances ``s`` after a moving average over ``window_m`` of road."""
    unique_s, inverse = np.unique(s, return_inverse=True)
    h_unique = np.bincount(inverse, weights=h) / np.bincount(inverse)
    grid = np.arange(0.0, unique_s[-1] + ELEVATION_GRID_M, ELEVATION_GRID_M)
    h_grid = np.interp(grid, unique_s, h_unique)
    half = max(0, int(round(window_m / ELEVATION_GRID_M)) // 2)
    i = np.arange(grid.size)
    k = np.minimum(np.minimum(i, grid.size - 1 - i), half)  # the window shrinks at the ends, centred all along
    cum = np.concatenate([[0.0], np.cumsum(h_grid)])
    smooth = (cum[i + k + 1] - cum[i - k]) / (2 * k + 1)
    return np.interp(s, grid, smooth)
