"""Exact unit conversions and physical constants, in one place.

EPA publishes speed in mph, road load in lbf, lbf/mph and lbf/mph², mass as
Equivalent Test Weight in lb and energy use in MPGe. The core converts once at
the loading edge with these constants and computes in SI inside.
"""

from __future__ import annotations

#: Metres per second in one mile per hour (exact, by definition of the mile).
MPS_PER_MPH = 0.44704
#: Metres per second in one kilometre per hour (exact).
MPS_PER_KMH = 1.0 / 3.6
#: Newtons in one pound-force (exact, 0.45359237 kg × 9.80665 m/s²).
N_PER_LBF = 4.4482216152605
#: Kilograms in one avoirdupois pound (exact).
KG_PER_LB = 0.45359237
#: Metres in one statute mile (exact).
M_PER_MI = 1609.344
#: Joules in one watt-hour.
J_PER_WH = 3600.0
#: Standard gravity [m/s²].
G_MPS2 = 9.80665
#: Rotating-inertia factor f_i applied to the test mass, Eq. (3.6) (here because the cycle's kinematic
#: basis, which carries a logged grade as g·sin θ / f_i, needs it as well as the road-load stage).
ROTATING_INERTIA_FACTOR = 1.04
#: EPA energy content of one gallon of gasoline equivalent [Wh/gal], Eq. (3.21).
WH_PER_GALLON_EQUIVALENT = 33_700.0


def road_load_to_si(a_lbf, b_lbf_per_mph, c_lbf_per_mph2):
    """Convert EPA road-load coefficients to SI.

    Returns
    -------
    tuple of float
        ``(a_n, b_n_per_mps, c_n_per_mps2)`` so that
        ``F = a_n + b_n_per_mps·v + c_n_per_mps2·v²`` [N] with v in m/s.
    """
    return (
        a_lbf * N_PER_LBF,
        b_lbf_per_mph * N_PER_LBF / MPS_PER_MPH,
        c_lbf_per_mph2 * N_PER_LBF / MPS_PER_MPH**2,
    )
