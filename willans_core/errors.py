"""Error types of the core.

Every error the library raises on purpose is a ``WillansError``, so a caller can catch them all
with one clause. Each is also a built-in type, so callers may catch that instead: input errors
(bad cycles, parameters, ids, missing data) are ``ValueError``s. Every message names the bad
value and what is allowed; the UI shows it as text.

Public functions raise only these (or ``TypeError`` for an argument of the wrong kind);
``tests/test_fuzz_api.py`` holds them to that.
"""

from __future__ import annotations


class WillansError(Exception):
    """Base class of every error the Willans EV Lab library raises on purpose."""


class CycleDataError(WillansError, ValueError):
    """A drive cycle (built-in or uploaded) is malformed or implausible."""


class ParameterError(WillansError, ValueError):
    """A model parameter or vehicle input is outside its allowed range."""


class UnknownIdError(WillansError, ValueError):
    """A vehicle or cycle id is not one of the known ids."""


class MissingDataError(UnknownIdError):
    """A vehicle has no measured EPA energy for a cycle that the calculation needs.

    A subclass of UnknownIdError, which earlier versions raised for this case, so callers that
    catch that keep working.
    """


class AssetError(WillansError, RuntimeError):
    """A shipped asset file is missing or corrupt."""


class FitError(WillansError, RuntimeError):
    """A fit cannot be carried out with the given data and locks."""
