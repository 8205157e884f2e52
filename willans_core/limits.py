"""Every size and count limit on hostile or careless input, in one place (docs/LIMITS.md explains each).

The numbers here bound what one client can make the server hold or compute: uploads per session,
saved tunings per session, the length and nesting of JSON text, the shortest cycle that has an
energy per mile. Each limit is enforced where the input arrives (``ui.uploads``, ``ui.tunings``,
``ui.state``, ``ui.export``, ``willans_core.cycles``); the messages name the limit.

:func:`loads_json` is the only way user-supplied JSON is parsed: it checks size, nesting depth and
the length of numbers *before* ``json.loads`` runs, so deep nesting cannot blow the stack and a
5,000-digit integer cannot reach Python's int conversion.
"""

from __future__ import annotations

import json

from .errors import ParameterError

# ---- uploads (the Streamlit server's in-memory upload store, ui/uploads.py) -----------------------------------------

#: Largest single upload [MB]: ``server.maxUploadSize`` in .streamlit/config.toml (a 100,000-row cycle is ~2 MB;
#: a one-hour trip log at 10 Hz with 48 channels, as the TUM files are, ~6 MB).
MAX_UPLOAD_MB = 20
#: Files one session's uploads may keep in the server's memory; older ones are dropped first. A batch of trip
#: logs goes up at once, so this is the Real-world logs page's batch size (MAX_LOG_TRIPS).
MAX_UPLOAD_FILES_PER_SESSION = 60
#: Bytes one session's uploads may keep in the server's memory; older files are dropped first.
MAX_UPLOAD_BYTES_PER_SESSION = 64 * 2**20
#: Bytes all sessions' uploads may keep together; an upload beyond it is refused (HTTP 429) until some end.
MAX_UPLOAD_BYTES_TOTAL = 256 * 2**20

# ---- trip logs (the Real-world logs page, ui/logs_view.py) ---------------------------------------------------------

#: Trips one session may have loaded at once (47 shipped TUM trips fit; a fleet's logs go to the CLI or Dask).
MAX_LOG_TRIPS = MAX_UPLOAD_FILES_PER_SESSION
#: Bytes of trip logs one session may keep in its state (the page copies each file's bytes when it arrives).
MAX_LOG_BYTES_PER_SESSION = 64 * 2**20
#: Seconds between sweeps that drop the uploads of sessions that have ended.
UPLOAD_SWEEP_S = 5.0

# ---- saved tunings (ui/tunings.py) ----------------------------------------------------------------------------------

#: Tunings one browser session may save (a reload is a new session); a flood from one visitor stops here.
MAX_TUNINGS_PER_SESSION = 30
#: Live tunings the whole store may hold, for every vehicle (bounds the file on disk).
MAX_TUNINGS_TOTAL = 10_000
#: Tunings listed for a vehicle (the newest first); the page's cost does not grow with the rows stored.
MAX_TUNINGS_LISTED = 20
#: Tunings compared in the table (each is a model run).
MAX_TUNINGS_COMPARED = 8
#: Recently deleted tunings offered for restore (to anyone: deleting needs no account either).
MAX_DELETED_LISTED = 10

# ---- JSON text (links, parameter files, the Tune panel's value) ---------------------------------------------------

#: Longest ``custom=`` link value [characters].
MAX_LINK_JSON_CHARS = 4000
#: Largest parameter file [bytes].
MAX_PARAM_FILE_BYTES = 20_000
#: Deepest nesting of arrays and objects any accepted JSON has (the inputs are flat objects).
MAX_JSON_DEPTH = 8
#: Longest number literal in accepted JSON [characters] (17 significant digits, sign, point and exponent fit).
MAX_JSON_NUMBER_CHARS = 40
#: Longest identifier (the panel's ``seq``) and most locks the Tune panel's value may carry.
MAX_PANEL_SEQ_CHARS = 100
MAX_PANEL_LOCKS = 4

# ---- cycles (willans_core/cycles.py) ------------------------------------------------------------------------------

#: Largest cycle file the CLI reads by path [MB] (a wide log with extra columns; the samples are bounded apart).
MAX_CYCLE_FILE_MB = 50

#: Shortest distance a moving cycle must cover to have an energy per mile [m]: 10 cm. Shorter is a sensor's
#: creep, not a drive: 1e-300 mph for 100 s gave "9.16e+302 Wh/mi" and a 300-digit label.
MIN_CYCLE_DISTANCE_M = 0.1


def json_depth_and_longest_number(text: str) -> tuple[int, int]:
    """Deepest ``[``/``{`` nesting and the longest number literal of JSON text, strings skipped; linear time."""
    depth = deepest = longest = 0
    in_string = escaped = False
    run = 0
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
            continue
        if ch in "0123456789.eE+-":
            run += 1
            longest = max(longest, run)
            continue
        run = 0
        if ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest, longest


def loads_json(text: str, *, what: str, max_chars: int, max_depth: int = MAX_JSON_DEPTH):
    """``json.loads(text)`` within limits, or ParameterError naming the limit (never RecursionError).

    ``what`` names the input in the message ("the link's vehicle data", "the file").
    """
    if not isinstance(text, str):
        raise TypeError(f"JSON text must be a str, got {type(text).__name__}")
    if len(text) > max_chars:
        raise ParameterError(f"{what} is {len(text)} characters long; at most {max_chars} are allowed")
    depth, longest = json_depth_and_longest_number(text)
    if depth > max_depth:
        raise ParameterError(f"{what} nests {depth} levels deep; at most {max_depth} are allowed")
    if longest > MAX_JSON_NUMBER_CHARS:
        raise ParameterError(
            f"{what} holds a number {longest} characters long; at most {MAX_JSON_NUMBER_CHARS} are allowed"
        )
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ParameterError(f"{what} is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except (ValueError, RecursionError) as exc:  # defence in depth: the checks above should make these impossible
        raise ParameterError(f"{what} cannot be read as JSON ({type(exc).__name__})") from None


__all__ = [
    "MAX_CYCLE_FILE_MB",
    "MAX_DELETED_LISTED",
    "MAX_JSON_DEPTH",
    "MAX_JSON_NUMBER_CHARS",
    "MAX_LINK_JSON_CHARS",
    "MAX_PANEL_LOCKS",
    "MAX_PANEL_SEQ_CHARS",
    "MAX_PARAM_FILE_BYTES",
    "MAX_TUNINGS_COMPARED",
    "MAX_TUNINGS_LISTED",
    "MAX_TUNINGS_PER_SESSION",
    "MAX_TUNINGS_TOTAL",
    "MAX_UPLOAD_BYTES_PER_SESSION",
    "MAX_UPLOAD_BYTES_TOTAL",
    "MAX_UPLOAD_FILES_PER_SESSION",
    "MAX_UPLOAD_MB",
    "MIN_CYCLE_DISTANCE_M",
    "UPLOAD_SWEEP_S",
    "json_depth_and_longest_number",
    "loads_json",
]
