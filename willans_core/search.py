"""Search and filters over any list of vehicles (the thesis vehicles and the EPA catalogue by default)."""

from __future__ import annotations

import difflib
import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .catalogue import DRIVES, catalogue_ids, catalogue_vehicles, excluded_tests, load_catalogue
from .errors import ParameterError, UnknownIdError
from .units import KG_PER_LB
from .vehicles import Vehicle, all_vehicles

# ---- search ----------------------------------------------------------------------------------------------------------

#: Other names people type for a make (all matched as the make itself).
MAKE_ALIASES = {
    "chevrolet": ("chevy",),
    "volkswagen": ("vw",),
    "mercedes-benz": ("mercedes", "benz", "merc"),
    "mini": ("cooper",),
}
#: Words that stand for each other in model names (EPA writes both "Electric" and "EV").
WORD_ALIASES = (("electric", "ev"),)
#: Words users add that EPA does not print (every vehicle here is battery-electric): a query word among
#: these that a vehicle does not answer to is passed over, as long as the query has another word.
GENERIC_WORDS = frozenset({"ev", "evs", "bev", "electric", "electrics", "battery"})
#: Close-match cut-off of the "did you mean" fallback (difflib ratio; "porche" -> "porsche" is 0.92).
CLOSE_MATCH_CUTOFF = 0.8


@dataclass(frozen=True)
class SearchResult:
    """What a search found and how.

    ``vehicles``; ``query_used`` (the corrected query when nothing matched the typed one and a
    close spelling did, else None); ``excluded`` (tests the catalogue leaves out that match the
    query, each with ``name`` and ``reason``).
    """

    vehicles: tuple[Vehicle, ...]
    query_used: str | None
    excluded: tuple[dict, ...]

    def notes(self, text: str) -> list[str]:
        """Plain sentences for the user: the correction made, then the excluded tests that match (by rule).

        :meth:`lead_notes` and :meth:`excluded_notes` give the two parts, for a caller that prints the
        vehicles between them (a query that found vehicles must not open with "not in the catalogue").
        """
        return [*self.lead_notes(text), *self.excluded_notes()]

    def lead_notes(self, text: str) -> list[str]:
        """The correction made, if any: what to say before the vehicles found."""
        if self.query_used is not None:
            return [f"nothing matches {text!r}; showing results for {self.query_used!r}"]
        return []

    def excluded_notes(self) -> list[str]:
        """The excluded tests that match, one sentence per rule: what to say after the vehicles found.

        With no vehicle found: "not in the catalogue, because ...: <names>"; with vehicles found the
        sentence says the excluded tests matched as well ("also matched, not in the catalogue: ...").
        """
        by_reason: dict[str, dict[str, list[str]]] = {}
        for row in self.excluded:
            names = by_reason.setdefault(row["reason"], {})
            names.setdefault(row["name"], []).append(row.get("detail", ""))
        out = []
        for reason, names in by_reason.items():
            shown = []
            for name, details in list(names.items())[:6]:
                label = f"{name} ({len(details)} tests)" if len(details) > 1 else name
                if len(names) == 1 and len(details) == 1 and details[0]:
                    label += f" ({details[0]})"
                shown.append(label)
            more = f" and {len(names) - 6} more" if len(names) > 6 else ""
            listed = f"{', '.join(shown)}{more}"
            if self.vehicles:
                out.append(f"also matched, not in the catalogue: {listed}, because {reason}")
            else:
                out.append(f"not in the catalogue, because {reason}: {listed}")
        return out


def search(text: str, limit: int | None = 20, vehicles: Sequence[Vehicle] | None = None) -> SearchResult:
    """Search vehicles, with a close-spelling fallback and the excluded tests that match.

    Matching is that of :func:`search_vehicles`. When nothing matches, each word that is not a
    known word is replaced by its closest known word (``porche`` -> ``porsche``) and the search
    is run again. Excluded tests (``assets/vehicles/epa_excluded.csv``) that match the query
    are listed with the rule that excluded them (only for the default vehicle list).
    """
    _check_limit(limit)
    stacks = _haystacks() if vehicles is None else _build_haystacks(vehicles)
    query = _words(str(text or ""))
    found = _find(query, stacks, limit)
    used = None
    words = query
    if not found and query:
        vocabulary = _vocabulary(stacks)
        closest = [_closest(q, vocabulary) for q in query]
        corrected = tuple(c for c in closest if c is not None)
        if len(corrected) == len(query) and corrected != query:
            found = _find(corrected, stacks, limit)
            if found:
                used, words = " ".join(corrected), corrected
    excluded: tuple[dict, ...] = ()
    if vehicles is None and any(len(q) >= 3 and not q.isdigit() for q in query):
        excluded = tuple(
            {
                "name": name,
                "reason": row["reason"],
                "detail": row.get("detail", ""),
                "vehicle_id": row["vehicle_id"],
                "rule": row["rule"],
            }
            for row, name, stack in _excluded_haystacks()
            if _all_match(words, stack)
        )
    return SearchResult(vehicles=tuple(found), query_used=used, excluded=excluded)


def search_vehicles(text: str, limit: int | None = 20, vehicles: Sequence[Vehicle] | None = None) -> list[Vehicle]:
    """Vehicles whose id, name, make, model, listed years or drive match ``text``.

    Forgiving: case, spaces and punctuation do not matter (``ioniq5``, ``f150``, ``etron``,
    ``ipace``, ``modelx``, ``ev 6``, ``id4``); makes answer to their usual other names
    (:data:`MAKE_ALIASES`: ``chevy``, ``vw``), ``EV`` and ``Electric`` stand for each other and,
    with another word beside them, may be left out like ``BEV`` (:data:`GENERIC_WORDS`),
    Mach-E rows answer to ``Mustang``, and a catalogue row answers to every model year EPA
    listed its test under and to its alias ids. Every word of ``text`` must begin a word of the
    vehicle's text (a number of one or two digits must equal one), or, from three characters on,
    occur in it with spaces and punctuation removed; adjacent words may also match together
    (``ev 6`` as ``ev6``). So ``"3"`` does not match every 2013 vehicle. When nothing matches,
    the closest spelling is used (see :func:`search`). The thesis vehicles come first, then the
    catalogue in its order (make, model, year). An empty ``text`` matches every vehicle.

    Parameters
    ----------
    text : str
        What the user typed.
    limit : int or None
        Largest number of vehicles returned (None for all).
    vehicles : sequence of Vehicle, optional
        The vehicles to search (default: the thesis vehicles and the catalogue).
    """
    return list(search(text, limit, vehicles).vehicles)


def _check_limit(limit) -> None:
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ParameterError(f"limit must be a positive whole number or None, got {limit!r}")


def _find(query: tuple[str, ...], stacks, limit) -> list[Vehicle]:
    found = []
    for vehicle, stack in stacks:
        if _all_match(query, stack):
            found.append(vehicle)
            if limit is not None and len(found) >= limit:
                break
    return found


class _Stack(NamedTuple):
    """What one vehicle answers to: its words, and its fields compacted (spaces and punctuation removed).

    ``word_set``, ``word_starts`` and ``field_text`` hold the text for one lookup each: a word begins
    with ``piece`` when ``SEP + piece`` occurs in ``word_starts``, and a compacted field holds ``piece``
    when ``field_text`` does (``SEP`` is in no word, so no match spans two).
    """

    words: tuple[str, ...]
    word_set: frozenset[str]
    word_starts: str
    field_text: str


_SEP = "\x00"


def _all_match(query: tuple[str, ...], stack: _Stack) -> bool:
    """Every query word matches, alone or joined with the words after it (``ev`` ``6`` as ``ev6``)."""
    optional = any(q not in GENERIC_WORDS for q in query)
    for q in query:  # necessary: every word, alone or inside a joined piece, is in the compacted fields
        if q not in stack.field_text and not (optional and q in GENERIC_WORDS):
            return False
    i = 0
    while i < len(query):
        for j in range(len(query), i, -1):
            piece = "".join(query[i:j])
            if _matches(piece, stack, joined=j - i > 1):
                i = j
                break
        else:
            if not (optional and query[i] in GENERIC_WORDS):
                return False
            i += 1  # "kia ev9 electric", "ioniq 5 ev", "bev": EPA does not print the word
    return True


def _matches(piece: str, stack: _Stack, *, joined: bool = False) -> bool:
    if piece.isdigit() and len(piece) <= 2 and not joined:  # "3" is Model 3, not every id or year holding a 3
        return piece in stack.word_set
    if piece.isdigit():
        return piece in stack.word_set or (joined and piece in stack.field_text)
    if len(piece) >= 3 and piece in stack.field_text:
        return True
    return _SEP + piece in stack.word_starts


def _words(text: str) -> tuple[str, ...]:
    return tuple(re.findall(r"[0-9a-z]+", unicodedata.normalize("NFKD", text).casefold()))


def _compact(text: str) -> str:
    return "".join(_words(text))


def _closest(word: str, vocabulary: tuple[str, ...]) -> str | None:
    if word.isdigit() or word in vocabulary or any(v.startswith(word) for v in vocabulary):
        return word
    close = difflib.get_close_matches(word, vocabulary, n=1, cutoff=CLOSE_MATCH_CUTOFF)
    return close[0] if close else None


def _vocabulary(stacks) -> tuple[str, ...]:
    return tuple(sorted({w for _, stack in stacks for w in stack.words if len(w) >= 3 and not w.isdigit()}))


def _texts(make: str, model: str, extra: str = "") -> list[str]:
    """The fields a vehicle answers to, with make aliases and EV/Electric."""
    texts = [f"{make} {model}", model, extra]
    low = f"{make} {model}".casefold()
    for canonical, aliases in MAKE_ALIASES.items():
        if make.casefold() == canonical:
            texts += [f"{alias} {model}" for alias in aliases]
    for a, b in WORD_ALIASES:
        for x, y in ((a, b), (b, a)):
            if re.search(rf"\b{x}\b", low):
                texts.append(re.sub(rf"\b{x}\b", y, model, flags=re.I))
    if "mach-e" in low and "mustang" not in low:
        texts.append(f"Mustang {model}")
    return texts


def _stack(fields: list[str]) -> _Stack:
    words = tuple(dict.fromkeys(w for f in fields for w in _words(f)))
    compact = tuple(c for c in dict.fromkeys(_compact(f) for f in fields) if c)
    return _Stack(words, frozenset(words), "".join(_SEP + w for w in words), _SEP.join(compact))


def _vehicle_fields(v: Vehicle, row: dict | None) -> list[str]:
    years = " ".join(str(y) for y in (v.model_years or (v.model_year,)))
    fields = [v.vehicle_id, v.name, years, v.drive, *_texts(v.make, v.model)]
    if row is not None:
        fields += [row["test_vehicle_id"], row.get("epa_name", ""), *row["aliases"]]
        fields += _texts(v.make, row.get("epa_model", ""))
    return fields


@lru_cache(maxsize=1)
def _haystacks():
    return _build_haystacks(all_vehicles() + list(catalogue_vehicles()))


def _build_haystacks(vehicles: Sequence[Vehicle]):
    rows = {row["vehicle_id"]: row for row in load_catalogue()}
    return tuple((v, _stack(_vehicle_fields(v, rows.get(v.vehicle_id)))) for v in vehicles)


@lru_cache(maxsize=1)
def _excluded_haystacks():
    out = []
    for row in excluded_tests():
        years = row["model_years"]
        span = f"{years[0]}" if len(years) == 1 else f"{years[0]}-{years[-1]}"
        name = f"{span} {row['make']} {row['model']}"
        fields = [row["vehicle_id"], " ".join(map(str, years)), row["epa_name"], *row["aliases"]]
        out.append((row, name, _stack(fields + _texts(row["make"], row["model"]))))
    return tuple(out)


def search_rows(text: str, limit: int | None = 20) -> list[dict]:
    """:func:`search_vehicles` as JSON-ready rows (the search box's options).

    Keys: ``id``, ``name``, ``label`` (name, drive, ETW and id: unique, for a select box),
    ``source`` (``"thesis"`` or ``"catalogue"``), ``make``, ``model``, ``model_year``,
    ``model_years`` (every listed year), ``drive``, ``test_mass_kg``, ``city_mpge``, ``highway_mpge``.
    """
    return [vehicle_row(v) for v in search_vehicles(text, limit)]


def _results(vehicle: Vehicle) -> str:
    """EPA's unadjusted results as "City 132 / Highway 108 MPGe" (they differ between test configurations)."""
    mpge = dict(vehicle.epa_mpge)
    city, highway = mpge.get("udds"), mpge.get("hwfet")
    if city is None or highway is None:
        return "no City/Highway result"
    return f"City {city:.0f} / Highway {highway:.0f} MPGe"


def vehicle_row(vehicle: Vehicle) -> dict:
    """One vehicle as a search row (see :func:`search_rows`)."""
    source = "catalogue" if vehicle.vehicle_id in _catalogue_id_set() else "thesis"
    mass_lb = vehicle.test_mass_kg / KG_PER_LB
    years = vehicle.model_years or (vehicle.model_year,)
    listed = f" · listed MY{years[0]}-{years[-1]}" if len(years) > 1 else ""
    return {
        "id": vehicle.vehicle_id,
        "name": vehicle.name,
        # What tells lookalikes apart comes before the id (cut off first in a narrow box): EPA's own results.
        "label": f"{vehicle.name} · {vehicle.drive or '?'} · {mass_lb:.0f} lb · {_results(vehicle)}{listed} · "
        f"{vehicle.vehicle_id}",
        "source": source,
        "make": vehicle.make,
        "model": vehicle.model,
        "model_year": vehicle.model_year,
        "model_years": list(years),
        "drive": vehicle.drive,
        "test_mass_kg": round(vehicle.test_mass_kg, 1),
        "city_mpge": vehicle.mpge("udds"),
        "highway_mpge": vehicle.mpge("hwfet"),
    }


@lru_cache(maxsize=1)
def _catalogue_id_set() -> frozenset[str]:
    return frozenset(catalogue_ids())


# ---- browsing --------------------------------------------------------------------------------------------------------

_ID_YEAR = re.compile(r"^epa-(\d{4})-")


def models_by_year(make: str) -> list[dict]:
    """A make's catalogue models by model year, carry-over years included (the Fleet page's browser).

    One entry per (listed model year, catalogue row), sorted by year, then model: ``model_year``,
    ``model``, ``name``, ``drive``, ``city_mpge``, ``highway_mpge``, ``vehicle_id`` (the row's id),
    ``open_id`` (the id to open it by: the row's id in its test's year, the carry-over listing's
    own alias id in a later year; both load the same vehicle) and ``listing`` (``"tested"`` or
    ``"carry-over of the MY<year> test"``). ``make`` matches as in :func:`filter_vehicles`.

    Raises
    ------
    UnknownIdError
        If no catalogue vehicle has that make.
    """
    vehicles = filter_vehicles(catalogue_vehicles(), make=make)
    rows = {row["vehicle_id"]: row for row in load_catalogue()}
    out: list[dict] = []
    for v in vehicles:
        row = rows[v.vehicle_id]
        by_year = {v.model_year: v.vehicle_id}
        for alias in row["aliases"]:
            match = _ID_YEAR.match(alias)
            if match:
                by_year.setdefault(int(match.group(1)), alias)
        for year in v.model_years:
            open_id = by_year.get(year, v.vehicle_id)
            out.append(
                {
                    "model_year": year,
                    "model": v.model,
                    "name": f"{year} {v.make} {v.model}",
                    "drive": v.drive,
                    "city_mpge": v.mpge("udds"),
                    "highway_mpge": v.mpge("hwfet"),
                    "vehicle_id": v.vehicle_id,
                    "open_id": open_id,
                    "listing": "tested" if year == v.model_year else f"carry-over of the MY{v.model_year} test",
                }
            )
    out.sort(key=lambda r: (int(r["model_year"]), str(r["model"]).casefold(), str(r["vehicle_id"])))
    return out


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
    ``year`` matches any model year the vehicle is listed under (a catalogue row's test may be
    listed for several); ``make`` matches case-insensitively, as the whole make, part of it (``"mercedes"``) or a usual other name (``"chevy"``);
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
        have = sorted({y for v in vehicles for y in _years(v)})
        wanted: set[int] = set()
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
        keep = [k and not wanted.isdisjoint(_years(v)) for k, v in zip(keep, vehicles, strict=True)]
    makes = _as_list(make)
    if makes is not None:
        have_makes = sorted({v.make for v in vehicles}, key=str.casefold)
        wanted_makes: set[str] = set()
        for m in makes:
            needle = str(m).strip().casefold()
            needle = next((c for c, names in MAKE_ALIASES.items() if needle in names), needle)  # chevy, vw
            exact = {h for h in have_makes if h.casefold() == needle}
            hits = exact or {h for h in have_makes if needle and needle in h.casefold()}
            if not hits:
                raise UnknownIdError(f"no vehicle of make {m!r}; makes here: {', '.join(have_makes)}")
            wanted_makes |= hits
        keep = [k and v.make in wanted_makes for k, v in zip(keep, vehicles, strict=True)]
    drives = _as_list(drive)
    if drives is not None:
        wanted_drives: set[str] = set()
        for d in drives:
            label = str(d).strip().upper()
            if label not in DRIVES:
                raise UnknownIdError(f"unknown drive {d!r}; allowed: {', '.join(DRIVES)}")
            wanted_drives.add(label)
        keep = [k and v.drive.upper() in wanted_drives for k, v in zip(keep, vehicles, strict=True)]
    return [v for k, v in zip(keep, vehicles, strict=True) if k]


def _years(vehicle: Vehicle) -> tuple[int, ...]:
    return vehicle.model_years or (vehicle.model_year,)


def _span(years: list[int]) -> str:
    return f"{years[0]}-{years[-1]}" if years else "none"


__all__ = [
    "GENERIC_WORDS",
    "MAKE_ALIASES",
    "SearchResult",
    "filter_vehicles",
    "models_by_year",
    "search",
    "search_rows",
    "search_vehicles",
    "vehicle_row",
]
