"""Search and filters over any list of vehicles (the thesis vehicles and the EPA catalogue by default)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from functools import lru_cache

import numpy as np

from .catalogue import DRIVES, catalogue_ids, catalogue_vehicles, load_catalogue
from .errors import ParameterError, UnknownIdError
from .units import KG_PER_LB
from .vehicles import Vehicle, all_vehicles

# ---- search ----------------------------------------------------------------------------------------------------------


def search_vehicles(text: str, limit: int | None = 20) -> list[Vehicle]:
    """Thesis and catalogue vehicles whose id, name, make, model, year or drive match ``text``.

    Case-insensitive. ``text`` is split into words at spaces and punctuation; every word must
    begin a word of the vehicle's text (a one- or two-digit number must equal one), or, from
    three characters on, occur anywhere in it. So ``"model 3 2019"``, ``"mach-e"``, ``"xd219"``
    and ``"aycan"`` all work, while ``"3"`` does not match every 2013 vehicle. The thesis vehicles come first, then the catalogue in its
    order (make, model, year). An empty ``text`` matches every vehicle.

    Parameters
    ----------
    text : str
        What the user typed.
    limit : int or None
        Largest number of vehicles returned (None for all).
    """
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ParameterError(f"limit must be a positive whole number or None, got {limit!r}")
    query = _words(str(text or ""))
    found = []
    for vehicle, words, joined in _haystacks():
        if all(_matches(q, words, joined) for q in query):
            found.append(vehicle)
            if limit is not None and len(found) >= limit:
                break
    return found


def _matches(word: str, words: tuple[str, ...], joined: str) -> bool:
    if len(word) >= 3 and word in joined:
        return True
    if word.isdigit():  # "3" is Model 3, not every id or year holding a 3
        return word in words
    return any(w.startswith(word) for w in words)


def _words(text: str) -> tuple[str, ...]:
    return tuple(re.findall(r"[0-9a-z]+", text.casefold()))


def search_rows(text: str, limit: int | None = 20) -> list[dict]:
    """:func:`search_vehicles` as JSON-ready rows (the search box's options).

    Keys: ``id``, ``name``, ``label`` (name, drive, ETW and id: unique, for a select box),
    ``source`` (``"thesis"`` or ``"catalogue"``), ``make``, ``model``, ``model_year``, ``drive``,
    ``test_mass_kg``, ``city_mpge``, ``highway_mpge``.
    """
    return [vehicle_row(v) for v in search_vehicles(text, limit)]


def vehicle_row(vehicle: Vehicle) -> dict:
    """One vehicle as a search row (see :func:`search_rows`)."""
    source = "catalogue" if vehicle.vehicle_id in _catalogue_id_set() else "thesis"
    mass_lb = vehicle.test_mass_kg / KG_PER_LB
    return {
        "id": vehicle.vehicle_id,
        "name": vehicle.name,
        "label": f"{vehicle.name} · {vehicle.drive or '?'} · {mass_lb:.0f} lb · {vehicle.vehicle_id}",
        "source": source,
        "make": vehicle.make,
        "model": vehicle.model,
        "model_year": vehicle.model_year,
        "drive": vehicle.drive,
        "test_mass_kg": round(vehicle.test_mass_kg, 1),
        "city_mpge": vehicle.mpge("udds"),
        "highway_mpge": vehicle.mpge("hwfet"),
    }


@lru_cache(maxsize=1)
def _catalogue_id_set() -> frozenset[str]:
    return frozenset(catalogue_ids())


@lru_cache(maxsize=1)
def _haystacks() -> tuple[tuple[Vehicle, tuple[str, ...], str], ...]:
    texts = [(v, f"{v.vehicle_id} {v.name} {v.make} {v.model} {v.model_year} {v.drive}") for v in all_vehicles()]
    for v, row in zip(catalogue_vehicles(), load_catalogue(), strict=True):
        extra = f"{row['test_vehicle_id']} {row.get('epa_make', '')} {row.get('epa_model', '')}"
        texts.append((v, f"{v.vehicle_id} {v.name} {v.drive} {extra}"))
    return tuple((v, _words(text), " ".join(_words(text))) for v, text in texts)


# ---- filters ---------------------------------------------------------------------------------------------------------


def _as_list(value) -> list | None:
    if value is None:
        return None
    if isinstance(value, (str, int, np.integer)):
        return [value]
    if isinstance(value, Iterable):
        return list(value)
    return [value]


def filter_vehicles(vehicles: Sequence[Vehicle], *, year=None, make=None, drive=None) -> list[Vehicle]:
    """Keep the vehicles matching every filter given (in their order).

    Each filter is one value or several (any of them matches). ``year`` is a model year;
    ``make`` matches case-insensitively, as the whole make or part of it (``"mercedes"``);
    ``drive`` is one of AWD, 4WD, FWD, RWD (any case). Each value is checked against all of
    ``vehicles``, so valid filters whose combination matches nothing give an empty list.

    Raises
    ------
    UnknownIdError
        If a value matches none of the vehicles (the message lists the values there are).
    ParameterError
        If a year is not a whole number.
    """
    vehicles = list(vehicles)
    keep = [True] * len(vehicles)
    years = _as_list(year)
    if years is not None:
        have = sorted({v.model_year for v in vehicles})
        wanted = set()
        for y in years:
            try:
                y_int = int(y)
            except (TypeError, ValueError):
                raise ParameterError(f"year {y!r} is not a whole number; years here: {_span(have)}") from None
            if not isinstance(y, str) and y_int != y:
                raise ParameterError(f"year {y!r} is not a whole number; years here: {_span(have)}")
            if y_int not in have:
                raise UnknownIdError(f"no vehicle of model year {y_int}; years here: {_span(have)}")
            wanted.add(y_int)
        keep = [k and v.model_year in wanted for k, v in zip(keep, vehicles, strict=True)]
    makes = _as_list(make)
    if makes is not None:
        have = sorted({v.make for v in vehicles}, key=str.casefold)
        wanted = set()
        for m in makes:
            needle = str(m).strip().casefold()
            exact = {h for h in have if h.casefold() == needle}
            hits = exact or {h for h in have if needle and needle in h.casefold()}
            if not hits:
                raise UnknownIdError(f"no vehicle of make {m!r}; makes here: {', '.join(have)}")
            wanted |= hits
        keep = [k and v.make in wanted for k, v in zip(keep, vehicles, strict=True)]
    drives = _as_list(drive)
    if drives is not None:
        wanted = set()
        for d in drives:
            label = str(d).strip().upper()
            if label not in DRIVES:
                raise UnknownIdError(f"unknown drive {d!r}; allowed: {', '.join(DRIVES)}")
            wanted.add(label)
        keep = [k and v.drive.upper() in wanted for k, v in zip(keep, vehicles, strict=True)]
    return [v for k, v in zip(keep, vehicles, strict=True) if k]


def _span(years: list[int]) -> str:
    return f"{years[0]}-{years[-1]}" if years else "none"


__all__ = ["filter_vehicles", "search_rows", "search_vehicles", "vehicle_row"]
