"""Auto-fit's messages in the page's words, built from the fit's records, never by rewriting the core's English.

A :class:`~willans_core.fitting.FitResult` carries its status, its residuals per cycle and a
:class:`~willans_core.fitting.BoundHit` for each parameter at or outside a bound. Each is put in words here with
the parameter registry's label and display format (``willans_core.params``: percent for ME and RF, W for the
loads), so "regen_fraction at its hard upper limit 1" reads "regen fraction RF at its hard upper limit 100 %"
and a residual reads "+0.000 %" once, with one percent sign.
"""

from __future__ import annotations

from ui.labels import cycle_label, signed_pct
from willans_core.params import PARAMS, PLAUSIBLE_RANGES


def _limit(name: str, si_value: float) -> str:
    """A bound as people read it: "98 %", "300 W" (no trailing zeros: bounds are round numbers)."""
    spec = PARAMS[name]
    return f"{spec.to_display(si_value):g} {spec.display_unit}"


def bound_text(hit) -> str:
    """One BoundHit in words: "marginal efficiency ME 98.40 %, above its plausible range (86 % to 98 %)"."""
    spec = PARAMS[hit.parameter]
    label, value = spec.display_label, spec.format_display(hit.value)
    plausible = PLAUSIBLE_RANGES.get(hit.parameter)
    span = f"{_limit(hit.parameter, plausible[0])} to {_limit(hit.parameter, plausible[1])}" if plausible else ""
    if hit.kind == "hard-lower":
        return f"{label} at its hard lower limit {_limit(hit.parameter, hit.limit)}"
    if hit.kind == "hard-upper":
        return f"{label} at its hard upper limit {_limit(hit.parameter, hit.limit)}"
    if hit.kind == "below-plausible":
        return f"{label} {value}, below its plausible range ({span})"
    if hit.kind == "above-plausible":
        return f"{label} {value}, above its plausible range ({span})"
    return f"{label} at the edge of its plausible range ({_limit(hit.parameter, hit.limit)})"


def bounds_text(result) -> str:
    return "; ".join(bound_text(b) for b in result.binding_bounds)


def residuals_text(result, decimals: int = 3) -> str:
    """ "City +0.000 %, Highway -0.001 %" (model minus EPA, % of EPA)."""
    return ", ".join(f"{cycle_label(c)} {signed_pct(r, decimals)}" for c, r in result.residual_pct.items())


def status_text(result) -> str:
    """What the fit found, in words (the status of the FitResult, with its bounds)."""
    worst = max(abs(r) for r in result.residual_pct.values())
    bounds = bounds_text(result)
    if result.status == "exact":
        return "exact fit inside the plausible ranges" + (f" ({bounds})" if bounds else "")
    if result.status == "exact-implausible":
        return "exact fit, but outside the plausible ranges: " + bounds
    if result.status == "least-squares":
        cycles = ", ".join(cycle_label(c) for c in result.cycles)
        return f"least-squares fit to {cycles}, largest residual {worst:.2f} %" + (
            f"; bounds reached: {bounds}" if bounds else ""
        )
    return f"no exact fit within the limits (largest residual {worst:.2f} %); bounds reached: {bounds or 'none'}"


def autofit_message(result) -> tuple[str, str]:
    """(kind, text) of the Tune page's message after Auto-fit."""
    kind = "success" if result.exact and result.plausible else "warning"
    return kind, f"Auto-fit: {status_text(result)}. Residuals: {residuals_text(result)}."


def opening_message(result, charge_efficiency: float) -> tuple[str, str]:
    """(kind, text) of the banner of a catalogue vehicle opened at its Auto-fit."""
    eta = f"{100 * charge_efficiency:.1f} %"
    if result.exact:
        return (
            "info" if result.plausible else "warning",
            f"Opened at Auto-fit (charging efficiency {eta}): {status_text(result)}.",
        )
    worst = max(abs(r) for r in result.residual_pct.values())
    return "warning", (
        f"Opened at the closest fit: no exact fit exists at the assumed charging efficiency {eta} (the closest "
        f"leaves {worst:.1f} %; {bounds_text(result) or 'no bound reached'}). The charging efficiency is the lever "
        "to try: it scales both EPA points (Vehicle & cycle page)."
    )


__all__ = ["autofit_message", "bound_text", "bounds_text", "opening_message", "residuals_text", "status_text"]
