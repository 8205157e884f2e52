"""Number boxes that accept any number and say, next to the box, what is wrong with a refused one.

A Streamlit ``number_input`` with ``min_value``/``max_value`` never sends a value outside them: the user's
entry sits in the box with "Press Enter to apply", and Enter does nothing, with no word on why. The pages'
boxes therefore take any number; :func:`number` draws the box and, below it, what is wrong and what is
allowed, and returns None for a refused value so the page does not use it. The box keeps the user's entry
for correction (its widget holds it).
"""

from __future__ import annotations

import math

from ui import text


def _g(x: float) -> str:
    return f"{x:,.10g}"


def problem(value, low: float, high: float, unit: str = "", *, above: bool = False) -> str | None:
    """What is wrong with ``value`` for the range [low, high] (``above``: low itself excluded), or None."""
    unit_text = f" {unit}" if unit else ""
    allowed = (f"above {_g(low)}" if above else f"from {_g(low)}") + f" to {_g(high)}{unit_text}"
    if value is None or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"Not a number: allowed {allowed}."
    if value < low or value > high or (above and value <= low):
        return f"{_g(value)}{unit_text} is out of range: allowed {allowed}."
    return None


def number(where, label: str, low: float, high: float, unit: str = "", *, above: bool = False, **kwargs):
    """A number box in ``where`` (``st``, a column, a form) and, when its value is refused, the reason below it.

    Returns the value, or None when it is refused.
    """
    value = where.number_input(label, **kwargs)
    why = problem(value, low, high, unit, above=above)
    if why is not None:
        where.error(f"{text.plain(label)}: {text.plain(why)} Not applied; correct the value.", icon=":material/error:")
        return None
    return value


def show(where, label: str, why: str | None) -> None:
    """The reason a box's value was refused, below it (nothing when ``why`` is None)."""
    if why is not None:
        where.error(f"{text.plain(label)}: {text.plain(why)}", icon=":material/error:")


__all__ = ["number", "problem", "show"]
